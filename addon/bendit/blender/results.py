"""Write a design result back into the scene: wires, pose shape keys, markers, templates."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import bpy

from . import units

COLLECTION = "Bend-It Results"


def _actions_of(ob: Any) -> list[Any]:
    """The actions keying a result object: its own (empties) and its wire's shape keys."""
    owners = [ob, getattr(ob.data, "shape_keys", None)]
    return [o.animation_data.action for o in owners
            if o is not None and o.animation_data is not None and o.animation_data.action]


def _clear_previous(scene: Any) -> None:
    """Remove the earlier result objects with their curves and actions (no 0-user leftovers
    piling up in the file on every re-apply)."""
    actions: list[Any] = []
    for ob in [ob for ob in scene.objects if ob.bendit.result_of]:
        data = ob.data
        actions += _actions_of(ob)
        bpy.data.objects.remove(ob)
        if data is not None and data.users == 0:
            bpy.data.curves.remove(data)
    for action in {a.name: a for a in actions}.values():
        if action.users == 0:
            bpy.data.actions.remove(action)


def _collection(scene: Any) -> bpy.types.Collection:
    coll = bpy.data.collections.get(COLLECTION) or bpy.data.collections.new(COLLECTION)
    if coll.name not in scene.collection.children:
        scene.collection.children.link(coll)
    return coll


def _link(coll: Any, ob: Any, rod: str) -> Any:
    ob.bendit.result_of = rod
    coll.objects.link(ob)
    return ob


def _wire(scene: Any, coll: Any, rod: dict[str, Any], radius_m: float) -> bpy.types.Object:
    curve = bpy.data.curves.new(f"{rod['name']}.wire", "CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = radius_m / units.metres_per_unit(scene)
    curve.bevel_resolution, curve.use_fill_caps = 4, True
    spline = curve.splines.new("POLY")
    spline.points.add(len(rod["rest_points"]) - 1)
    for point, p in zip(spline.points, rod["rest_points"], strict=True):
        point.co = (*units.from_si(scene, p), 1.0)
    return _link(coll, bpy.data.objects.new(curve.name, curve), rod["name"])


def _pose_keys(scene: Any, wire: Any, rod: str, poses: Sequence[dict[str, Any]],
               frames: dict[str, int]) -> None:
    """One shape key per pose, keyed to 1 at its frame and 0 at the other poses' frames.

    Where poses share a frame, only the first listed is shown there: two keys at 1 would add
    their deformations into a shape no pose has.
    """
    wire.shape_key_add(name="rest")
    keyed = [(p, frames[p["name"]]) for p in poses
             if rod in p.get("points", {}) and p["name"] in frames]
    shown: dict[int, str] = {}
    for pose, frame in keyed:
        shown.setdefault(frame, pose["name"])
        key = wire.shape_key_add(name=pose["name"], from_mix=False)
        for item, p in zip(key.data, pose["points"][rod], strict=True):
            item.co = units.from_si(scene, p)
    for pose, _ in keyed:
        key = wire.data.shape_keys.key_blocks[pose["name"]]
        for frame, name in shown.items():
            key.value = 1.0 if name == pose["name"] else 0.0
            key.keyframe_insert("value", frame=frame)


def _marker_empties(scene: Any, coll: Any, poses: Sequence[dict[str, Any]],
                    frames: dict[str, int]) -> None:
    """Per marker a target (axes) and an achieved (sphere) empty, keyed at each pose frame."""
    settings = scene.bendit
    for marker in settings.markers:
        for kind, shape in (("target", "PLAIN_AXES"), ("achieved", "SPHERE")):
            ob = _link(coll, bpy.data.objects.new(f"{marker.name}.{kind}", None), marker.rod)
            ob.empty_display_type = shape
            ob.empty_display_size = 2.0 * settings.radius_mm * 1e-3 / units.metres_per_unit(scene)
            for pose in poses:
                stored = settings.poses.get(pose["name"])
                target = stored.targets.get(marker.name) if stored else None
                where = target.position if kind == "target" and target else None
                if kind == "achieved":
                    where = pose.get("markers", {}).get(marker.name)
                if where is not None and pose["name"] in frames:
                    ob.location = units.from_si(scene, where)
                    ob.keyframe_insert("location", frame=frames[pose["name"]])


def _pose_errors(settings: Any, poses: Sequence[dict[str, Any]]) -> None:
    for pose in poses:
        stored = settings.poses.get(pose["name"])
        if stored is None:
            continue
        stored.converged = bool(pose.get("converged", False))
        errors = pose.get("error", {})
        stored.error_max = max(errors.values(), default=-1.0)
        for target in stored.targets:
            target.error = errors.get(target.name, -1.0)
            target.achieved = pose.get("markers", {}).get(target.name, (0.0, 0.0, 0.0))


def _templates(settings: Any, rods: Sequence[dict[str, Any]]) -> None:
    settings.templates.clear()
    for rod in rods:
        for t in rod.get("templates", []):
            item = settings.templates.add()
            item.name = f"{rod['name']} {t['type']} {t['s_start']:.2f}–{t['s_end']:.2f}"
            item.rod, item.type, item.score = rod["name"], t["type"], t.get("score", 0.0)
            item.s_start, item.s_end = t["s_start"], t["s_end"]
            item.params_json = json.dumps(t.get("params", {}))
            for alt in t.get("alternatives", []):
                a = item.alternatives.add()
                a.name = a.type = alt["type"]
                a.score, a.params_json = alt.get("score", 0.0), json.dumps(alt.get("params", {}))


def apply_result(scene: Any, result: dict[str, Any]) -> dict[str, bpy.types.Object]:
    """Replace earlier results with this one; return the wire object of each rod by rod name.

    The result is also kept as JSON in ``scene.bendit.result_json`` for the exports.
    """
    settings = scene.bendit
    _clear_previous(scene)
    coll = _collection(scene)
    frames = {p.name: p.frame for p in settings.poses}
    radius = result.get("spec", {}).get("material", {}).get("radius", settings.radius_mm * 1e-3)
    poses = result.get("poses", [])
    wires = {}
    for rod in result.get("rods", []):
        wires[rod["name"]] = _wire(scene, coll, rod, radius)
        _pose_keys(scene, wires[rod["name"]], rod["name"], poses, frames)
    _marker_empties(scene, coll, poses, frames)
    _pose_errors(settings, poses)
    _templates(settings, result.get("rods", []))
    settings.result_json = json.dumps(result)
    return wires
