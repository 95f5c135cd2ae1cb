"""The one place that knows which Blender version is running (3.4 to 5.x).

Everything else calls these helpers instead of testing ``bpy.app.version``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import bpy

VERSION: tuple[int, int, int] = tuple(bpy.app.version)  # type: ignore[assignment]

# 4.4 introduced slotted actions; 5.0 removed the legacy ``Action.fcurves`` proxy.
HAS_SLOTTED_ACTIONS = VERSION >= (4, 4, 0)
HAS_LAYOUT_PROGRESS = "progress" in {f.identifier for f in bpy.types.UILayout.bl_rna.functions}
# Options of a file path property that takes "//" paths (relative to the .blend): newer
# Blenders warn when such a path is set without the option; older ones (4.2) lack it.
RELATIVE_PATH_OPTIONS: set[str] = ({"PATH_SUPPORTS_BLEND_RELATIVE"}
                                   if "is_path_supports_blend_relative" in bpy.types.Property.bl_rna.properties
                                   else set())


def fcurves_of(id_data: Any) -> Iterable[Any]:
    """F-curves animating ``id_data`` through its assigned action (and slot, on 4.4+)."""
    anim = getattr(id_data, "animation_data", None)
    if anim is None:
        return ()
    return _action_fcurves(anim.action, getattr(anim, "action_slot", None))


def strip_fcurves(strip: Any) -> Iterable[Any]:
    """F-curves an NLA strip plays (its action, and its slot on 4.4+)."""
    return _action_fcurves(strip.action, getattr(strip, "action_slot", None))


def _action_fcurves(action: Any, slot: Any) -> Iterable[Any]:
    if action is None:
        return ()
    if not HAS_SLOTTED_ACTIONS:
        return action.fcurves
    from bpy_extras import anim_utils

    if slot is None:
        return ()
    channelbag = anim_utils.action_get_channelbag_for_slot(action, slot)
    return () if channelbag is None else channelbag.fcurves


def draw_progress(layout: Any, factor: float, text: str) -> None:
    """A progress bar where the UI has one (4.0+), a text percentage otherwise."""
    if HAS_LAYOUT_PROGRESS:
        layout.progress(factor=factor, type="BAR", text=text)
    else:
        layout.label(text=f"{text} ({factor:.0%})")


def set_bone_selected(armature: Any, bone: str, state: bool) -> None:
    """Select a bone for pose-mode tools: 5.0 moved the flag from Bone to PoseBone."""
    if VERSION >= (5, 0, 0):
        armature.pose.bones[bone].select = state
    else:
        armature.data.bones[bone].select = state
