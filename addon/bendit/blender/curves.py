"""Curve splines: rest polylines for rods, and sampled paths for trajectories."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import bpy
from mathutils import Vector, geometry

from .. import polyline
from ..spec.validate import DUPLICATE_POINT_TOLERANCE_M
from . import cables, joints, selection, units
from .evaluation import evaluated
from .rest_frame import rest_frame


def spline_points(curve: bpy.types.Object, index: int = 0) -> list[Vector]:
    """World-space polyline of one spline, in scene units.

    POLY splines give their points exactly; BEZIER segments are sampled at the spline's
    ``resolution_u`` (what the viewport draws); a cyclic spline ends where it starts. The points
    are the spline's own: shape keys and modifiers are not applied. NURBS are refused: convert
    them first.
    """
    splines = curve.data.splines
    if index >= len(splines):
        raise ValueError(f"{curve.name} has no spline {index}")
    spline, mw = splines[index], curve.matrix_world
    if spline.type == "POLY":
        local = [Vector(p.co[:3]) for p in spline.points]
        if spline.use_cyclic_u and len(local) > 2:  # the closing segment, as the viewport draws it
            local.append(local[0].copy())
    elif spline.type == "BEZIER":
        local = _bezier_points(spline)
    else:
        raise ValueError(f"{curve.name}: convert the {spline.type} spline to Poly or Bezier")
    if len(local) < 2:
        raise ValueError(f"{curve.name}: spline {index} needs at least 2 points")
    return [mw @ p for p in local]


def _bezier_points(spline: Any) -> list[Vector]:
    pts = list(spline.bezier_points)
    if spline.use_cyclic_u:
        pts.append(pts[0])
    out: list[Vector] = [pts[0].co.copy()]
    for a, b in zip(pts, pts[1:], strict=False):
        seg = geometry.interpolate_bezier(a.co, a.handle_right, b.handle_left, b.co,
                                          spline.resolution_u + 1)
        out.extend(seg[1:])
    return out


def rod_spline_points(curve: bpy.types.Object, index: int, scene: Any) -> list[Vector]:
    """:func:`spline_points` of a spline that can be a rod: a cyclic one is refused, as reading
    it open would drop its closing segment (POLY) or leave its ends apart but unjoined. Points
    that repeat the one before (a doubled vertex, a Bezier segment of zero length) are dropped:
    a zero-length segment has no shape, and the spec refuses it."""
    points = spline_points(curve, index)
    if curve.data.splines[index].use_cyclic_u:
        raise ValueError(f"{curve.name}: spline {index} is cyclic; open it (Curve > Toggle Cyclic) "
                         "to make a wire of it")
    tolerance = DUPLICATE_POINT_TOLERANCE_M / units.metres_per_unit(scene)
    kept = points[:1]
    for p in points[1:]:
        if (p - kept[-1]).length > tolerance:
            kept.append(p)
    if len(kept) < 2:
        raise ValueError(f"{curve.name}: spline {index} has zero length")
    return kept


def wire_from_curves(context_or_objects: Any, segment_length_mm: float = 2.0,
                     support: str = "CLAMP", scene: Any = None) -> list[str]:
    """Add one rod per spline of the given curve objects (or the selected ones); return names.

    The rod's rest shape is the spline as drawn (at the start frame where the curve is
    animated, like bone chains); its first point gets ``support``. Splines whose ends meet there
    (within 5e-7 m, any curve rod's) are joined like bone chains: a spline starting where another
    ends, or where another starts, hangs on that joint (joints.connect). Every spline of every curve
    is checked first, so an unsupported one (NURBS, cyclic, one point) adds nothing. Run again
    on a curve, it refreshes the rods it made from it (segment length, support) and adds no
    twins: their markers and the cables on them stay; the rods of splines deleted since go
    (refused while a cable, guide or marker is on one). ``scene`` defaults to the context's; a
    curve not in it is refused, and every argument is checked before the scene changes.
    """
    scene, objects = selection.curves(context_or_objects, scene)
    selection.check_rod_options(scene, segment_length_mm, support)
    rods = scene.bendit.rods
    with rest_frame(scene, objects):  # keys as scene_to_spec sees them: a spline's points may be keyed
        for ob in objects:
            if not ob.data.splines:
                raise ValueError(f"{ob.name} has no splines: draw one to make a wire of it")
            for index in range(len(ob.data.splines)):
                rod_spline_points(ob, index, scene)
        follow = {name: index for ob in objects for name, index in _follow_splines(rods, ob).items()}
        keys = {ob.name: [spline_key(ob, i) for i in range(len(ob.data.splines))] for ob in objects}
    gone = [name for name, index in follow.items() if index is None]
    _check_gone(scene.bendit, gone)
    for name in gone:
        rods.remove(rods.find(name))
    for name, index in follow.items():
        if index is not None:
            rods[name].spline_index = index
    names: list[str] = []
    for ob in objects:
        for index in range(len(ob.data.splines)):
            rod = _rod_of(rods, ob, index)
            if rod is None:
                rod = rods.add()
                base = ob.name if len(ob.data.splines) == 1 else f"{ob.name}.{index}"
                rod.name = selection.unique_name(base, rods)
                rod.source, rod.curve, rod.spline_index = "CURVE", ob, index
            rod.segment_length_mm, rod.support = segment_length_mm, support
            rod.spline_key, rod.spline_count = keys[ob.name][index], len(ob.data.splines)
            names.append(rod.name)
    curve_rods = [r for r in rods if r.source == "CURVE" and r.curve is not None and evaluated(scene, r.curve)]
    with rest_frame(scene, {r.curve.name: r.curve for r in curve_rods}.values()):
        ends = _ends(scene, curve_rods)
    # Every curve rod's ends, not only this call's: one hanging on a curve outside it stays hung.
    joints.connect(scene.bendit, ends, {r.name for r in curve_rods}, set(gone))  # any spline may hang
    return selection.pick_rod_if_none(scene.bendit, names)


def _ends(scene: Any, rods: list[Any]) -> list[tuple[str, str, list[float]]]:
    """``(rod, "START"|"END", SI point)`` of the rods whose splines can be read (joints.connect)."""
    out = []
    for rod in rods:
        try:
            points = rod_spline_points(rod.curve, rod.spline_index, scene)
        except (ValueError, IndexError):  # its spline gone or unreadable: scene_to_spec says so
            continue
        out += [(rod.name, "START", units.to_si(scene, points[0])),
                (rod.name, "END", units.to_si(scene, points[-1]))]
    return out


def spline_key(curve: bpy.types.Object, index: int) -> str:
    """A spline as Wire from Curves saw it: type, point count, first point (object space)."""
    spline = curve.data.splines[index]
    points = spline.bezier_points if spline.type == "BEZIER" else spline.points
    x, y, z = points[0].co[:3]
    return f"{spline.type}:{len(points)}:{x:.6g},{y:.6g},{z:.6g}"


def _follow_splines(rods: Any, curve: bpy.types.Object) -> dict[str, int | None]:
    """The spline index of each of the curve's rods now (None: its spline is gone).

    Blender renumbers the splines after a deleted one, and a spline drawn since can take a gone
    one's number, so a rod whose spline no longer looks as it last saw it (type, point count,
    first point: :func:`spline_key`) takes the one other spline that does. A rod found nowhere
    was edited in place if no spline was deleted since and no other rod holds its number; else
    its spline is gone. Raises ValueError where that cannot tell the splines apart.
    """
    n = len(curve.data.splines)
    keys = [spline_key(curve, i) for i in range(n)]
    mine = [r for r in rods if r.source == "CURVE" and r.curve == curve]
    out: dict[str, int | None] = {r.name: r.spline_index for r in mine
                                  if r.spline_index < n and keys[r.spline_index] == r.spline_key}
    lost = [r for r in mine if r.name not in out]
    held = set(out.values())
    found = {r.name: [i for i, key in enumerate(keys) if key == r.spline_key and i not in held] for r in lost}
    picked = [hits[0] for hits in found.values() if hits]
    alike = bool(lost) and any(keys.count(r.spline_key) > 1 for r in mine)  # which one moved cannot be known
    if alike or len(picked) != len(set(picked)):
        raise ValueError(f"{curve.name}'s splines changed since Wire from Curves, and its rods cannot be "
                         "told apart from what is left: remove the rods of the deleted splines first")
    out.update({name: hits[0] for name, hits in found.items() if hits})
    held = set(out.values())
    for r in lost:
        if r.name not in out:
            edited = r.spline_index < n and r.spline_index not in held and n >= r.spline_count
            out[r.name] = r.spline_index if edited else None
    return out


def curve_rod_points(scene: Any, rod: Any) -> list[Vector]:
    """:func:`rod_spline_points` of a curve rod's spline, found as :func:`_follow_splines` does
    (its ``spline_index`` is stale after a deletion until Wire from Curves runs again)."""
    index = _follow_splines(scene.bendit.rods, rod.curve)[rod.name]
    if index is None:
        raise ValueError(f"Rod {rod.name}: its spline of {rod.curve.name} was deleted since Wire from Curves: "
                         f"run Wire from Curves on {rod.curve.name} again, or remove the wire")
    return rod_spline_points(rod.curve, index, scene)


def _check_gone(settings: Any, gone: list[str]) -> None:
    """Refuse to drop the rod of a deleted spline while something sits on it."""
    for rod in gone:
        users = cables.cables_on(settings, rod)
        users += [m.name for m in settings.markers if m.rod == rod]
        if users:
            raise ValueError(f"Rod {rod}'s spline was deleted, so the rod goes: first remove or move "
                             f"{', '.join(users)} on it")


def _rod_of(rods: Any, curve: bpy.types.Object, index: int) -> Any:
    """The rod an earlier Wire from Curves made from this spline, if any."""
    return next((r for r in rods if r.source == "CURVE" and r.curve == curve
                 and r.spline_index == index), None)


def sample_path(curve: bpy.types.Object, n: int) -> list[Sequence[float]]:
    """``n`` world points equally spaced by arc length along the curve's first spline."""
    points = [tuple(p) for p in spline_points(curve, 0)]
    return polyline.resample(points, n)
