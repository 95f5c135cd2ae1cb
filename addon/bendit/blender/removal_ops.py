"""The lists' remove buttons: each removes the active item through removal.py."""

from __future__ import annotations

from typing import Any

import bpy

from . import removal
from .reporting import guarded


def _active(collection: Any, index: int, what: str) -> Any:
    if not 0 <= index < len(collection):
        raise ValueError(f"Pick a {what} in the list first")
    return collection[index]


class BENDIT_OT_remove_rod(bpy.types.Operator):
    """Remove the active wire with its markers and joints (not the rig or curve it was read from)"""

    bl_idname = "bendit.remove_rod"
    bl_label = "Remove Wire"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            settings = context.scene.bendit
            name = _active(settings.rods, settings.rod_index, "wire").name
            removal.remove_rod(context.scene, name)
            return f"Removed {name}"
        return guarded(self, work)


class BENDIT_OT_remove_marker(bpy.types.Operator):
    """Remove the active marker and its targets"""

    bl_idname = "bendit.remove_marker"
    bl_label = "Remove Marker"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            settings = context.scene.bendit
            name = _active(settings.markers, settings.marker_index, "marker").name
            removal.remove_marker(context.scene, name)
            return f"Removed {name}"
        return guarded(self, work)


class BENDIT_OT_remove_pose(bpy.types.Operator):
    """Remove the active pose"""

    bl_idname = "bendit.remove_pose"
    bl_label = "Remove Pose"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: Any) -> set[str]:
        def work() -> str:
            settings = context.scene.bendit
            name = _active(settings.poses, settings.pose_index, "pose").name
            removal.remove_pose(context.scene, name)
            return f"Removed {name}"
        return guarded(self, work)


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
