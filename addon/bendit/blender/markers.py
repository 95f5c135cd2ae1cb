"""Markers: named points on a rod (arc-length fraction) whose targets the design matches."""

from __future__ import annotations

from typing import Any

import bpy

from . import arguments, selection


def add_marker(scene: Any, rod: str, s: float = 1.0, name: str | None = None,
               armature: bpy.types.Object | None = None, bone: str = "") -> str:
    """Add a marker at ``s`` on ``rod``; with ``armature`` and ``bone`` it follows the bone's tail.

    On a bone rod of ``armature`` the bone must be one of the rod's chain (bones.check_marker_bone).
    Returns the marker's name (``name`` made unique, or ``<rod>.marker``).
    """
    from . import bones  # not at the top: bones imports drop_marker from here

    scene = selection.scene_or_context(scene)
    settings = scene.bendit
    if rod not in settings.rods:
        raise ValueError(f"No rod named {rod}")
    s = arguments.fraction("s", s)
    if name is not None:
        arguments.name("name", name)
    if armature is not None:
        selection.require_object(armature, "ARMATURE", "armature")
    if bone and (armature is None or bone not in armature.data.bones):
        raise ValueError(f"No bone {bone} in {getattr(armature, 'name', 'no armature')}")
    bones.check_marker_bone(settings, rod, armature, bone)
    marker = settings.markers.add()
    marker.name = selection.unique_name(name or f"{rod}.marker", settings.markers)
    marker.rod, marker.s, marker.bone = rod, s, bone
    marker.armature = armature
    return marker.name


def drop_marker(settings: Any, index: int) -> None:
    """Remove marker ``index`` with its target in every pose (scene_to_spec refuses a target of no marker)."""
    name = settings.markers[index].name
    for pose in settings.poses:
        if (i := pose.targets.find(name)) >= 0:
            pose.targets.remove(i)
    settings.markers.remove(index)
