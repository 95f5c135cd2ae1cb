"""Read the scene's Bend-It settings into a spec-v1 dict (SI units, world space)."""

from __future__ import annotations

from typing import Any

from .. import polyline
from ..spec.defaults import refined_for_curvature
from . import bones, cables, curves, masses, selection, targets, units
from .rest_frame import hung_from_bones, rest_frame, rest_pose

_REMOVE = " (remove the wire: the button beside the wires list, or bendit.blender.remove_rod)"


class SpecError(ValueError):
    """The scene cannot be turned into a valid spec; the message says what to fix."""


def rod_points(scene: Any, rod: Any) -> list[list[float]]:
    """SI world-space rest polyline of one rod."""
    if rod.source == "BONES":
        if rod.armature is None:
            raise SpecError(f"Rod {rod.name}: its armature is gone{_REMOVE}")
        if rod.armature.mode == "EDIT":  # its bones reach the armature data only when edit mode ends
            raise SpecError(f"Rod {rod.name}: {rod.armature.name} is in edit mode; leave edit mode first")
        chain = bones.decode_chain(rod.bones)
        missing = [b for b in chain if b not in rod.armature.data.bones]
        if missing:
            raise SpecError(f"Rod {rod.name}: {rod.armature.name} has no bone {', '.join(map(repr, missing))} "
                            "(renamed or deleted since Wire from Bones? make the wire again)")
        points = bones.rest_points(rod.armature, chain, rod.bridge_from)
    else:
        if rod.curve is None:
            raise SpecError(f"Rod {rod.name}: its curve is gone{_REMOVE}")
        points = curves.curve_rod_points(scene, rod)
    return [units.to_si(scene, p) for p in points]


def _material(settings: Any) -> dict[str, float]:
    return {"youngs_modulus": settings.youngs_modulus_gpa * 1e9,
            "shear_modulus": settings.shear_modulus_gpa * 1e9,
            "yield_strength": settings.yield_strength_gpa * 1e9,
            "density": settings.density, "radius": settings.radius_mm * 1e-3}


def _machine(settings: Any) -> dict[str, float]:
    return {"template_length": settings.template_length_mm * 1e-3,
            "h_max": settings.h_max_mm * 1e-3, "d_min": settings.d_min_mm * 1e-3,
            "alpha_max_deg": settings.alpha_max_deg}


def _masses(scene: Any, objects: list[Any], rods: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for ob in objects:
        where = units.to_si(scene, ob.matrix_world.translation)
        rod, (s, _) = min(((r["name"], polyline.nearest_fraction(r["points"], where))
                           for r in rods), key=lambda item: item[1][1])
        out.append({"rod": rod, "s": s, "mass": units.as_typed(ob.bendit.mass)})
    return out


def _dangling(what: str, kind: str, name: str, known: Any, remedy: str) -> None:
    """Refuse a reference to no item (one renamed in a file from before renames followed, see
    renaming) rather than leave it out of the spec."""
    if name not in known:
        raise SpecError(f"{what} names {name}, but no {kind} is named so (renamed? name the {kind} {name} "
                        f"again, or {remedy})")


def _poses(scene: Any) -> list[dict[str, Any]]:
    settings = scene.bendit
    for pose in settings.poses:
        retake = "take the pose's targets again"
        for target in pose.targets:
            _dangling(f"Pose {pose.name}", "marker", target.name, settings.markers, retake)
        for tension in pose.tensions:
            _dangling(f"Pose {pose.name}", "cable", tension.name, settings.cables, retake)
    return [{"name": p.name, "targets": targets.pose_targets(scene, p),
             "tensions": {t.name: t.value for t in p.tensions}} for p in settings.poses]


def _joints(settings: Any) -> list[dict[str, Any]]:
    for joint in settings.joints:
        for rod in (joint.rod_a, joint.rod_b):
            _dangling(f"Joint {joint.name}", "rod", rod, settings.rods, "remove the other rod of the joint")
    return [{"a": {"rod": j.rod_a, "end": j.end_a.lower()}, "b": {"rod": j.rod_b, "end": j.end_b.lower()}}
            for j in settings.joints]


def _options(settings: Any) -> dict[str, Any]:
    stages = [name for name in ("material", "generic", "fabricable")
              if getattr(settings, f"stage_{name}")]
    options = {"max_iterations": settings.max_iterations, "tolerance": settings.tolerance,
               "cable_weight": settings.cable_weight, "stages": stages,
               "template_choice": settings.template_choice.lower()}
    rods = {r.name for r in settings.rods}
    pins = [{"rod": p.rod, "slot": p.slot, "type": p.type} for p in settings.template_pins
            if p.rod in rods]
    if pins:
        options["template_pins"] = pins
    if settings.user_templates_file:
        options["user_templates"] = _user_templates(settings.user_templates_file)
    return options


def _user_templates(path: str) -> list[dict[str, Any]]:
    """The definitions of a user template file (a '//' path is relative to the .blend)."""
    import bpy

    from ..templates import TemplateError, load_template_file

    where = bpy.path.abspath(path)
    try:
        return [t.definition for t in load_template_file(where)]
    except OSError as exc:
        raise SpecError(f"User templates: cannot read {where} ({exc.strerror or exc})") from None
    except (TemplateError, ValueError) as exc:  # json.JSONDecodeError is a ValueError
        raise SpecError(f"User templates: {where}: {exc}") from None


def _rod(scene: Any, rod: Any) -> dict[str, Any]:
    """A rod's spec entry. A curve's Segment (mm) is its longest edge: along a tight curve (a coil
    drawn as a spline) edges turn at most 10° (the spec's default rule), else its chords stiffen it."""
    points = rod_points(scene, rod)
    segment = rod.segment_length_mm * 1e-3
    if rod.source == "CURVE":
        segment = refined_for_curvature(points, segment)
    return {"name": rod.name, "points": points, "segment_length": segment}


def scene_to_spec(scene: Any, validate: bool = True) -> dict[str, Any]:
    """The design spec of ``scene``; raises :class:`SpecError` naming what is missing or wrong.

    With ``validate`` the spec validator's problems are raised too, so a returned spec is one
    the core accepts; ``validate=False`` reads an unfinished scene (e.g. no poses yet).
    """
    scene = selection.scene_or_context(scene)
    settings = scene.bendit
    if not settings.rods:
        raise SpecError("No wire yet: use Wire from Bones or Wire from Curves")
    mass_objects = masses.mass_objects(scene)
    readers = [*(r.armature if r.source == "BONES" else r.curve for r in settings.rods),
               *mass_objects, *(c.anchor for c in settings.cables)]
    try:
        hung = hung_from_bones([*mass_objects, *(c.anchor for c in settings.cables)])
        rigs = [r.armature for r in settings.rods if r.source == "BONES"]
        rigs = [rig for rig in rigs if rig is not None and rig.name in hung]  # others need no change
        with rest_frame(scene, readers), rest_pose(scene, rigs):  # masses, anchors: on the rig too
            rods = [_rod(scene, r) for r in settings.rods]
            markers = [bones.marker_spec(settings, m) for m in settings.markers]  # on the rig as it is now
            found_masses = _masses(scene, mass_objects, rods)
            found_cables = [cables.cable_spec(scene, c) for c in settings.cables]
    except SpecError:
        raise
    except ValueError as exc:  # what the scene's objects cannot give (an anchor gone, a spline deleted)
        raise SpecError(str(exc)) from exc
    spec: dict[str, Any] = {
        "bendit_spec": 1,
        "material": _material(settings),
        "machine": _machine(settings),
        "rods": rods,
        "joints": _joints(settings),
        "supports": [{"rod": r.name, "s": 0.0, "type": r.support.lower()}
                     for r in settings.rods if r.support != "NONE"],
        "masses": found_masses,
        "cables": found_cables,
        "markers": markers,
        "poses": _poses(scene),
        "options": _options(settings),
    }
    if settings.use_gravity:
        spec["gravity"] = units.acceleration_to_si(scene, scene.gravity)
    if settings.cables:
        spec["servos"] = {c.name: cables.servo_spec(c) for c in settings.cables}
    problems = _validate(spec) if validate else []
    if problems:
        raise SpecError("; ".join(problems))
    return spec


def _validate(spec: dict[str, Any]) -> list[str]:
    try:
        from ..spec import validate_spec
    except ImportError:  # the validator ships with the core; without it the core checks later
        return []
    return list(validate_spec(spec))
