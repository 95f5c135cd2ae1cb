"""What the user picked: a context or explicit objects, checked with messages a user can act on."""

from __future__ import annotations

import math
from collections.abc import Iterable
from numbers import Real
from typing import Any

import bpy


def scene_or_context(scene: Any) -> Any:
    """``scene``, or the context's scene for None; a ValueError for anything else."""
    if scene is None:
        return bpy.context.scene
    if not isinstance(scene, bpy.types.Scene):
        raise ValueError(f"scene must be a bpy.types.Scene (or None for the context's), got {scene!r}")
    return scene


def require_object(ob: Any, kind: str, name: str) -> None:
    """Refuse an argument ``name`` that is not an object of type ``kind`` (``ARMATURE``, ...)."""
    if not isinstance(ob, bpy.types.Object) or ob.type != kind:
        raise ValueError(f"{name} must be an object of type {kind}, got {ob!r}")


def _scene_and_objects(context_or_objects: Any, scene: Any = None) -> tuple[Any, list[Any], bool]:
    """``(scene, objects, from a context)``: ``scene`` defaults to the context's scene."""
    if isinstance(context_or_objects, bpy.types.Context):
        chosen = scene_or_context(scene) if scene is not None else context_or_objects.scene
        return chosen, list(context_or_objects.selected_objects), True
    scene = scene_or_context(scene)
    if isinstance(context_or_objects, bpy.types.Object):
        return scene, [context_or_objects], False
    listed = list(context_or_objects) if isinstance(context_or_objects, Iterable) \
        and not isinstance(context_or_objects, str) else None
    if listed is None or not all(isinstance(ob, bpy.types.Object) for ob in listed):
        raise ValueError(f"objects must be a context, an object or a list of objects, got {context_or_objects!r}")
    return scene, list(dict.fromkeys(listed)), False  # an object listed twice counts once


def check_in_scene(scene: Any, objects: Iterable[Any]) -> None:
    """Refuse objects that are not in ``scene``: what is made from them goes into it."""
    outside = [ob.name for ob in objects if scene.objects.get(ob.name) != ob]
    if outside:
        raise ValueError(f"{', '.join(outside)} not in scene {scene.name!r}: "
                         "pass the scene it is in as scene=, or link it to this one")


def _rod_property(scene: Any, name: str) -> Any:
    """A rod property's definition: the supports and the shortest segment allowed come from it."""
    return scene.bendit.bl_rna.properties["rods"].fixed_type.properties[name]


def check_rod_options(scene: Any, segment_length_mm: float, support: str) -> None:
    """Refuse a rod option before the scene changes: Blender would clamp a short segment
    silently and refuse an unknown support only once the rod is added."""
    prop = _rod_property(scene, "segment_length_mm")
    shortest, longest = prop.hard_min, prop.hard_max
    if not (isinstance(segment_length_mm, Real) and not isinstance(segment_length_mm, bool)
            and math.isfinite(segment_length_mm) and shortest <= segment_length_mm <= longest):
        raise ValueError(f"segment_length_mm must be a number from {shortest:g} to {longest:g} (mm), "
                         f"got {segment_length_mm!r}")
    supports = _rod_property(scene, "support").enum_items.keys()
    if support not in supports:
        raise ValueError(f"support must be one of {', '.join(supports)}, got {support!r}")


def armatures(context_or_objects: Any, scene: Any = None) -> tuple[Any, list[Any], dict[str, list[str]]]:
    """``(scene, armatures, selected bone names per armature)``; raises ValueError if none, or
    if one is not in ``scene`` (default: the context's)."""
    scene, objects, from_context = _scene_and_objects(context_or_objects, scene)
    arms = [ob for ob in objects if ob.type == "ARMATURE"]
    if not arms:
        raise ValueError("Select an armature (its bone chains become wires)")
    check_in_scene(scene, arms)
    editing = [ob.name for ob in arms if ob.mode == "EDIT"]
    if editing:  # their bones are read from the armature data, which edit mode has not updated
        raise ValueError(f"{', '.join(editing)} in edit mode: leave edit mode first "
                         "(bones are read from the rest pose)")
    picked: dict[str, list[str]] = {}
    if from_context:
        if context_or_objects.mode == "POSE":
            for pb in context_or_objects.selected_pose_bones or ():
                picked.setdefault(pb.id_data.name, []).append(pb.name)
            if picked:  # bones picked in some armatures: the others give none
                picked.update({ob.name: [] for ob in arms if ob.name not in picked})
    return scene, arms, picked


def curves(context_or_objects: Any, scene: Any = None) -> tuple[Any, list[Any]]:
    """``(scene, curve objects)``; raises ValueError if none was given, or if one is not in
    ``scene`` (default: the context's)."""
    scene, objects, _ = _scene_and_objects(context_or_objects, scene)
    found = [ob for ob in objects if ob.type == "CURVE"]
    if not found:
        raise ValueError("Select a curve object (each spline becomes a wire)")
    check_in_scene(scene, found)
    return scene, found


def pick_rod_if_none(settings: Any, names: list[str]) -> list[str]:
    """Point the wires list at the first of ``names`` where it points at none (the last wire
    removed leaves it at -1, and Add Cable, Guide and Marker then asked to pick a wire though the
    list held one); ``names`` back."""
    if names and not 0 <= settings.rod_index < len(settings.rods):
        settings.rod_index = settings.rods.find(names[0])
    return names


def unique_name(base: str, taken: Iterable[Any]) -> str:
    """``base``, or ``base.001``… like Blender does, avoiding names already in ``taken``."""
    names = {item.name for item in taken}
    if base not in names:
        return base
    i = 1
    while f"{base}.{i:03d}" in names:
        i += 1
    return f"{base}.{i:03d}"
