"""Cables: attachment, guides and an anchor empty whose cube display is the anchor's box."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from itertools import product
from typing import Any

import bpy
from mathutils import Vector

from . import arguments, selection, units

Guide = tuple[str, float, Sequence[float]]
ANCHOR_HALF_WIDTH_M = 0.005  # default half-width of the box the optimiser may move an anchor in


def add_cable(scene: Any, rod: str, s: float = 1.0, guides: Iterable[Guide] = (),
              anchor_location: Sequence[float] = (0.0, 0.0, 0.0), anchor_size: float | None = None,
              max_tension: float = 10.0, name: str = "cable",
              offset: Sequence[float] = (0.0, 0.0, 0.0)) -> str:
    """Add a cable pulled from an anchor through ``guides`` to ``s`` on ``rod``; return its name.

    ``guides`` are ``(rod, s, offset)`` (or ``(rod, s)``: on the centreline) in route order from
    the anchor (the cable runs anchor, guides[0], guides[1], ..., attachment); lengths and
    locations are in scene units. Every argument is checked (ValueError) before the scene changes. The anchor
    is a new cube empty at ``anchor_location``: the optimiser may move the anchor anywhere
    inside that cube (its display size is the half-width, in scene units; None: 5 mm; scale it to
    reshape the box).
    """
    scene = selection.scene_or_context(scene)
    settings = scene.bendit
    name = arguments.name("name", name)
    guides = [_guide(i, g) for i, g in enumerate(guides)]
    _check_cable_arguments(settings, rod, s, guides, max_tension)
    offset = arguments.vector3("offset", offset)
    anchor_location = arguments.vector3("anchor_location", anchor_location)
    if anchor_size is not None and not 0.0 < arguments.number("anchor_size", anchor_size) < math.inf:
        raise ValueError(f"anchor_size must be a finite number > 0, got {anchor_size}")
    used = {c.servo_channel for c in settings.cables}
    cable = settings.cables.add()
    cable.name = selection.unique_name(name, settings.cables)
    cable.servo_channel = min(set(range(len(settings.cables))) - used)  # one controller output each
    cable.rod, cable.s, cable.offset, cable.max_tension = rod, s, offset, max_tension
    for g_rod, g_s, g_offset in guides:
        guide = cable.guides.add()
        guide.rod, guide.s, guide.offset = g_rod, g_s, g_offset
    anchor = bpy.data.objects.new(f"{cable.name}.anchor", None)
    size = ANCHOR_HALF_WIDTH_M / units.metres_per_unit(scene) if anchor_size is None else anchor_size
    anchor.empty_display_type, anchor.empty_display_size = "CUBE", size
    anchor.location = anchor_location
    scene.collection.objects.link(anchor)
    cable.anchor = anchor
    for pose in settings.poses:
        tension = pose.tensions.add()
        tension.name, tension.value = cable.name, cable.initial_tension
    return cable.name


def _guide(i: int, guide: Sequence[Any]) -> Guide:
    """A guide as ``(rod, s, offset)``; ``(rod, s)`` is on the centreline."""
    if isinstance(guide, str) or not hasattr(guide, "__len__") or len(guide) not in (2, 3):
        raise ValueError(f"guides[{i}]: needs (rod, s) or (rod, s, offset), got {guide!r}")
    offset = guide[2] if len(guide) == 3 else (0.0, 0.0, 0.0)
    return str(guide[0]), guide[1], arguments.vector3(f"guides[{i}].offset", offset)


def _check_cable_arguments(settings: Any, rod: str, s: float, guides: list[Guide], max_tension: float) -> None:
    """Refuse what the properties would silently clamp (s = 1.5 became 1), before any change."""
    for where, (rod_name, fraction) in [("s", (rod, s)),
                                        *((f"guides[{i}].s", (g[0], g[1])) for i, g in enumerate(guides))]:
        if rod_name not in settings.rods:
            raise ValueError(f"No rod named {rod_name}")
        arguments.fraction(where, fraction)
    if not 0.0 <= arguments.number("max_tension", max_tension) < math.inf:
        raise ValueError(f"max_tension must be a finite number >= 0, got {max_tension}")


def cables_on(settings: Any, rod: str) -> list[str]:
    """The cables attached to, or guided along, ``rod``."""
    return [c.name for c in settings.cables if c.rod == rod or any(g.rod == rod for g in c.guides)]


def remove_cable(scene: Any, name: str) -> None:
    """Remove a cable, its tensions in every pose, and its anchor if no other cable uses it."""
    settings = scene.bendit
    index = settings.cables.find(name)
    if index < 0:
        raise ValueError(f"No cable named {name}")
    anchor = settings.cables[index].anchor
    settings.cables.remove(index)
    settings.cable_index = min(settings.cable_index, len(settings.cables) - 1)
    for pose in settings.poses:
        if (i := pose.tensions.find(name)) >= 0:
            pose.tensions.remove(i)
    if anchor is not None and all(c.anchor != anchor for c in settings.cables):
        bpy.data.objects.remove(anchor)


def anchor_box(scene: Any, anchor: bpy.types.Object) -> list[list[float]]:
    """SI world bounding box ``[min, max]`` of the anchor empty's displayed cube."""
    d = anchor.empty_display_size
    corners = [anchor.matrix_world @ Vector(c) for c in product((-d, d), repeat=3)]
    lo = [min(c[i] for c in corners) for i in range(3)]
    hi = [max(c[i] for c in corners) for i in range(3)]
    return [units.to_si(scene, lo), units.to_si(scene, hi)]


def _point(scene: Any, rod: str, s: float, offset: Sequence[float]) -> dict[str, Any]:
    point: dict[str, Any] = {"rod": rod, "s": s}
    if any(offset):
        point["offset"] = units.to_si(scene, offset)
    return point


def cable_spec(scene: Any, cable: Any) -> dict[str, Any]:
    """The spec-v1 ``cables[]`` entry of one cable."""
    if cable.anchor is None:
        raise ValueError(f"Cable {cable.name} has no anchor empty")
    return {
        "name": cable.name,
        "attach": _point(scene, cable.rod, cable.s, cable.offset),
        "guides": [_point(scene, g.rod, g.s, g.offset) for g in cable.guides],
        "anchor": units.to_si(scene, cable.anchor.matrix_world.translation),
        "anchor_box": anchor_box(scene, cable.anchor),
        "max_tension": cable.max_tension,
    }


def servo_spec(cable: Any) -> dict[str, Any]:
    """The spec's ``servos`` entry of one cable (a standard 1000–2000 µs hobby servo)."""
    return {"channel": cable.servo_channel, "spool_radius": cable.spool_radius_mm * 1e-3,
            "neutral_us": 1500, "us_per_rad": 636.6, "min_us": 1000, "max_us": 2000,
            "direction": 1}
