"""The lists' remove buttons: each removes the active item through removal.py."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import bpy

from . import removal
from .reporting import guarded


def _active(collection: Any, index: int, what: str) -> Any:
    if not 0 <= index < len(collection):
        raise ValueError(f"Pick a {what} in the list first")
    return collection[index]


class _RemoveActive:
    """Removes the active item of ``settings.<items>`` (its index ``settings.<index>``)."""

    bl_options: ClassVar[set[str]] = {"REGISTER", "UNDO"}
    items: ClassVar[str] = ""
    index: ClassVar[str] = ""
    what: ClassVar[str] = ""
    remover: ClassVar[Callable[[Any, str], None]]

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            settings = context.scene.bendit
            name = _active(getattr(settings, self.items), getattr(settings, self.index), self.what).name
            type(self).remover(context.scene, name)
            return f"Removed {name}"
        return guarded(self, work)


class BENDIT_OT_remove_rod(_RemoveActive, bpy.types.Operator):
    """Remove the active wire with its markers and joints (not the rig or curve it was read from)"""

    bl_idname = "bendit.remove_rod"
    bl_label = "Remove Wire"
    items, index, what = "rods", "rod_index", "wire"
    remover = staticmethod(removal.remove_rod)


class BENDIT_OT_remove_marker(_RemoveActive, bpy.types.Operator):
    """Remove the active marker and its targets"""

    bl_idname = "bendit.remove_marker"
    bl_label = "Remove Marker"
    items, index, what = "markers", "marker_index", "marker"
    remover = staticmethod(removal.remove_marker)


class BENDIT_OT_remove_pose(_RemoveActive, bpy.types.Operator):
    """Remove the active pose"""

    bl_idname = "bendit.remove_pose"
    bl_label = "Remove Pose"
    items, index, what = "poses", "pose_index", "pose"
    remover = staticmethod(removal.remove_pose)


class BENDIT_OT_remove_guide(bpy.types.Operator):
    """Remove the active cable's active guide"""

    bl_idname = "bendit.remove_guide"
    bl_label = "Remove Guide"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            settings = context.scene.bendit
            cable = _active(settings.cables, settings.cable_index, "cable")
            _active(cable.guides, cable.guide_index, "guide")
            removal.remove_guide(context.scene, cable.name, cable.guide_index)
            return f"Removed a guide of {cable.name}"
        return guarded(self, work)


CLASSES = (BENDIT_OT_remove_rod, BENDIT_OT_remove_marker, BENDIT_OT_remove_pose, BENDIT_OT_remove_guide)
