"""Every problem of a design spec, one ``"<json path>: <message>"`` line each (docs/spec.md).

Two passes: a walk over the declarative schema (types, required and unknown fields, bounds,
names and references), then checks that relate fields to each other (geometry, joints, anchor
boxes, orderings). Neither raises on any input: garbage gives problems, not exceptions.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable
from itertools import pairwise
from typing import Any

from ..polyline import point_at_fraction, turning_angle
from .errors import ROOT, index_path, key_path
from .json_values import is_finite, is_integer
from .locations import ZONE_EDGES, located, rod_zones
from .schema import (
    COIL_TYPES,
    CORNER_ANGLE_DEG,
    MAX_WIRE_RADIUS_M,
    MIN_WIRE_RADIUS_M,
    NO_DEFAULT,
    ROD_ENDS,
    SERVO,
    SPEC,
    STAGES,
    TEMPLATE_TYPES,
)
from .schema_walk import SchemaWalk

# Edges over all rods after resampling (a 1 m wire at 0.01 mm): each costs every solve.
# (20,000: a 10 m wire at 0.5 mm; a 25,000-edge solve had taken minutes.)
MAX_EDGES = 20_000
# Consecutive rest points closer than this leave an edge without a tangent.
DUPLICATE_POINT_TOLERANCE_M = 1e-9
ROUTE_POINT_TOLERANCE_M = 1e-6  # a micrometre: far below any pulley, far above round-off
# Joined ends must meet: the joint transfers force and torque at one shared node.
JOINT_TOLERANCE_M = 1e-6
JOINT_APART_DEG = 1.0  # two ends at one joint leave it at least this far apart
COLLINEAR_RAD = 1e-9  # native/rod/resample.cpp: a vertex turning less is on a straight

Report = Callable[[str, str], None]


class JsonObject(dict[str, object]):
    """A parsed JSON object that remembers the keys it saw more than once (only the last counts)."""

    duplicate_keys: tuple[str, ...] = ()


def validate_spec(spec: object) -> list[str]:
    """All problems of ``spec``; an empty list means it is valid."""
    walk = SchemaWalk()
    walk.node(SPEC, spec, ROOT)
    walk.check_references()
    if isinstance(spec, dict):
        _check_relations(spec, walk.report)
    return walk.problems


def validate_field(name: str, value: object, path: str) -> list[str]:
    """Problems of one top-level spec field on its own (e.g. a result's ``spec.machine``)."""
    walk = SchemaWalk()
    walk.node(SPEC.fields[name].node, value, path)
    return walk.problems


def _check_relations(spec: dict[str, object], report: Report) -> None:
    polylines = _check_rods(spec, report)
    _check_material(spec, report)
    _check_edge_count(spec, report)
    _check_joints(spec, polylines, report)
    _check_held(spec, report)
    _check_cables(spec, report)
    _check_cable_routes(spec, polylines, report)
    _check_tension_limits(spec, report)
    _check_servos(spec, report)
    _check_options(spec, report)


def _check_rods(spec: dict[str, object], report: Report) -> dict[str, list[tuple[float, ...]]]:
    """Zero-length edges and segment lengths; returns the well-formed rest polylines by name."""
    polylines: dict[str, list[tuple[float, ...]]] = {}
    coil_types = _coil_types(spec)
    for i, rod in _objects(spec, "rods"):
        raw = rod.get("points")
        points = [_vector(p) for p in raw] if isinstance(raw, list) and len(raw) >= 2 else []
        if not points or any(p is None for p in points):
            continue
        usable = [p for p in points if p is not None]
        path = index_path("rods", i)
        for j, (before, after) in enumerate(pairwise(usable), start=1):
            if math.dist(before, after) <= DUPLICATE_POINT_TOLERANCE_M:
                report(
                    index_path(key_path(path, "points"), j),
                    f"duplicate of point {j - 1} (zero-length segment)",
                )
        for j in range(1, len(usable) - 1):
            if _folds_back(_direction(usable[j], usable[j - 1]), _direction(usable[j], usable[j + 1])):
                report(index_path(key_path(path, "points"), j),
                       "the wire turns back on itself here (a 180° turn no rest frame can follow)")
        half_length = sum(math.dist(a, b) for a, b in pairwise(usable)) / 2
        segment = rod.get("segment_length")
        # A rod of one edge has no interior node, so it can neither bend nor twist.
        if is_finite(segment) and segment > half_length:
            report(
                key_path(path, "segment_length"),
                f"must be <= half the rod length ({half_length:.6g} m) so the rod can bend",
            )
        _check_coils(rod.get("coils"), key_path(path, "coils"), coil_types, report)
        name = rod.get("name")
        if isinstance(name, str):
            polylines.setdefault(name, usable)
    return polylines


def _coil_types(spec: dict[str, object]) -> tuple[str, ...]:
    """The types a coil of rods[*].coils may have: the built-in coils and the spec's own user
    templates with a coil (a design result's spec lists those it placed)."""
    options = spec.get("options")
    users = [d.get("name") for _, d in _objects(options, "user_templates") if d.get("coil") is not None]
    return (*COIL_TYPES, *(name for name in users if isinstance(name, str) and name not in TEMPLATE_TYPES))


def _check_coils(coils: object, path: str, coil_types: tuple[str, ...], report: Report) -> None:
    """Each coil of a coil template's type, a stretch s_start < s_end, and no two overlapping."""
    if not isinstance(coils, list):
        return
    spans = []
    for j, coil in enumerate(coils):
        kind = coil.get("type") if isinstance(coil, dict) else None
        if isinstance(kind, str) and kind and kind not in coil_types:  # not a string: the schema says so
            known = ", ".join(map(json.dumps, coil_types))
            report(key_path(index_path(path, j), "type"),
                   f"must be one of {known} (the built-in coils and options.user_templates with a coil)")
        if not (isinstance(coil, dict) and is_finite(coil.get("s_start")) and is_finite(coil.get("s_end"))):
            continue
        if coil["s_start"] >= coil["s_end"]:  # type: ignore[operator]
            report(index_path(path, j), "s_start must be < s_end")
        else:
            spans.append((float(coil["s_start"]), float(coil["s_end"]), j))  # type: ignore[arg-type]
    spans.sort()
    for (_, end, i), (start, _, j) in pairwise(spans):
        if start < end:
            report(index_path(path, j), f"overlaps coil {i}")


# What a wire's material can be (Pa, kg/m^3): rubber to diamond. Beyond, a stress ratio or a
# stiffness leaves double range (a yield strength of 1e-300 Pa gave infinite ratios, and no
# result could be written).
MATERIAL_RANGES = {"youngs_modulus": (1e3, 1e13), "shear_modulus": (1e3, 1e13),
                   "yield_strength": (1.0, 1e11), "density": (0.0, 1e5)}


def _check_material(spec: dict[str, object], report: Report) -> None:
    """Beyond the schema's signs: a wire's radius and material (zero and negative values the
    schema refuses already)."""
    material = spec.get("material")
    if not isinstance(material, dict):
        return
    radius = material.get("radius")
    if is_finite(radius) and 0 < radius < MIN_WIRE_RADIUS_M:
        report("material.radius", f"must be >= {MIN_WIRE_RADIUS_M:g} m (the machine defaults and the edges "
                                  "scale with it)")
    elif is_finite(radius) and radius > MAX_WIRE_RADIUS_M:
        report("material.radius", f"must be <= {MAX_WIRE_RADIUS_M:g} m (a wire; the machine defaults scale "
                                  "with it)")
    for key, (low, high) in MATERIAL_RANGES.items():
        value = material.get(key)
        if is_finite(value) and value > 0 and not low <= value <= high:
            report(f"material.{key}", f"must be from {low:g} to {high:g} (a wire's material)")


def _template_length(spec: dict[str, object]) -> float | None:
    """The machine's template length l (given, or the radius's default), None if unknowable."""
    from .defaults import machine_defaults  # defaults validates with this module

    machine, material = spec.get("machine"), spec.get("material")
    if isinstance(machine, dict) and is_finite(machine.get("template_length")):
        return float(machine["template_length"])
    radius = material.get("radius") if isinstance(material, dict) else None
    if not (is_finite(radius) and MIN_WIRE_RADIUS_M <= radius <= MAX_WIRE_RADIUS_M):
        return None
    return machine_defaults(float(radius))["template_length"]


def _check_edge_count(spec: dict[str, object], report: Report) -> None:
    """The resampled wire's edges over all rods, at most MAX_EDGES: each costs memory and time
    in every solve, and a segment a millionth of the rod would exhaust both."""
    from .defaults import default_segment_length

    length = _template_length(spec)
    counts: list[tuple[float, int, bool]] = []  # (edges, rod index, segment_length given)
    for i, rod in _objects(spec, "rods"):
        raw = rod.get("points")
        points = [_vector(p) for p in raw] if isinstance(raw, list) else []
        if len(points) < 2 or any(p is None for p in points):
            continue
        segment, given = rod.get("segment_length"), "segment_length" in rod
        corner = rod.get("corner_angle_deg", CORNER_ANGLE_DEG)
        if not given and length is not None and length > 0 and is_finite(corner):
            segment = default_segment_length(points, length, corner)
        if is_finite(segment) and segment > 0 and is_finite(corner):
            # Each location kept splits a piece: one edge more at most; a zone by a clamp: its own.
            zones = rod_zones(spec, rod.get("name"), points, segment)
            extra = _located_on(spec, rod.get("name")) + ZONE_EDGES * len(zones)
            counts.append((_resampled_edges(points, segment, corner) + extra, i, given))
    total = sum(edges for edges, _, _ in counts)
    if total <= MAX_EDGES * (1 + 1e-9):  # 0.1 / 5e-6 is 20000.000000000004
        return
    _, i, given = max(counts, key=lambda c: c[0])  # the first of the longest
    where = key_path(index_path("rods", i), "segment_length") if given else index_path("rods", i)
    what = "its segment_length" if given else "the default segment length (from the machine's template_length)"
    report(where, f"{what} gives {total:.3g} edges over all rods; at most {MAX_EDGES} (a node at each "
                  "location counted; choose a longer segment_length, or a larger corner_angle_deg where "
                  "every vertex is kept, or fewer markers and cable points)")


def _located_on(spec: dict[str, object], rod: object) -> int:
    """How many locations lie inside ``rod`` (the ends are nodes already)."""
    return sum(p.get("rod") == rod and is_finite(s := p.get("s")) and 0 < s < 1 for _, p in located(spec))


def _resampled_edges(points: list[tuple[float, ...]], segment: float, corner_deg: float) -> int:
    """The edges resampling makes (native/rod/resample.cpp's rule): each piece between the
    vertices it keeps gets max(1, round(length / segment)). Counting the length alone let a
    curve of 30,000 kept vertices through."""
    lengths = [math.dist(a, b) for a, b in pairwise(points)]
    corner = math.radians(corner_deg)
    edges, piece = 0, 0.0
    for k, length in enumerate(lengths):
        piece += length
        if k + 1 < len(lengths) and _kept(points[k:k + 3], lengths[k:k + 2], segment, corner):
            edges, piece = edges + _piece_edges(piece, segment), 0.0
    return edges + _piece_edges(piece, segment)


def _piece_edges(length: float, segment: float) -> int:
    return max(1, math.floor(length / segment + 0.5))


def _kept(three: list[tuple[float, ...]], lengths: list[float], segment: float, corner: float) -> bool:
    """Whether resampling keeps the middle vertex: it turns by ``corner`` (rad) or more, or is
    a bend (beyond 1e-9 rad) between two edges of a segment or more."""
    if min(lengths) <= 0:  # a zero-length segment: refused on its own (_check_rods)
        return False
    turn = turning_angle(*three)
    return turn >= corner or (turn > COLLINEAR_RAD and min(lengths) >= segment)


def _check_joints(
    spec: dict[str, object], polylines: dict[str, list[tuple[float, ...]]], report: Report
) -> None:
    for i, joint in _objects(spec, "joints"):
        path = index_path("joints", i)
        a, b = _rod_end(joint.get("a")), _rod_end(joint.get("b"))
        if a is None or b is None:
            continue
        if a == b:
            report(path, f"joins the {a[1]} of rod {a[0]!r} to itself")
            continue
        if a[0] not in polylines or b[0] not in polylines:
            continue
        gap = math.dist(_end_point(polylines[a[0]], a[1]), _end_point(polylines[b[0]], b[1]))
        if gap > JOINT_TOLERANCE_M:
            report(
                path,
                f"the {a[1]} of rod {a[0]!r} and the {b[1]} of rod {b[0]!r} are "
                f"{gap:.3g} m apart (must coincide within {JOINT_TOLERANCE_M:g} m)",
            )
    _check_joint_directions(spec, polylines, report)


def _check_joint_directions(spec: dict[str, object], polylines: dict[str, list[tuple[float, ...]]],
                            report: Report) -> None:
    """Every two ends joined at one node (through any joints: the model pairs them all) must
    leave it in directions JOINT_APART_DEG apart, else their wires lie on each other; said at
    the joint that names them, or the first of their node's."""
    first: dict[tuple[str, str], int] = {}
    parent: dict[tuple[str, str], tuple[str, str]] = {}

    def root(end: tuple[str, str]) -> tuple[str, str]:
        while parent[end] != end:
            end = parent[end]
        return end

    named: dict[frozenset[tuple[str, str]], int] = {}
    for i, joint in _objects(spec, "joints"):
        a, b = _rod_end(joint.get("a")), _rod_end(joint.get("b"))
        if a is None or b is None or a == b or a[0] not in polylines or b[0] not in polylines:
            continue
        for end in (a, b):
            first.setdefault(end, i)
            parent.setdefault(end, end)
        parent[root(a)] = root(b)
        named.setdefault(frozenset((a, b)), i)
    nodes: dict[tuple[str, str], list[tuple[str, str]]] = {}
    for end in first:
        nodes.setdefault(root(end), []).append(end)
    for ends in nodes.values():
        for a, b in itertools.combinations(ends, 2):
            if _same_way(_leaving(polylines[a[0]], a[1]), _leaving(polylines[b[0]], b[1])):
                where = named.get(frozenset((a, b)), min(first[a], first[b]))
                report(index_path("joints", where),
                       f"rods {a[0]!r} and {b[0]!r} leave the joint in the same direction (within "
                       f"{JOINT_APART_DEG:g}°: the wire turns back on itself there, or two wires lie on "
                       "each other)")


def _check_held(spec: dict[str, object], report: Report) -> None:
    """Every rod needs a support on it or on a rod joined to it, or its equilibrium is singular."""
    supports = spec.get("supports", [])
    if not isinstance(supports, list):
        return
    if not supports:
        report(ROOT, "no supports: the wire has no equilibrium")
        return
    rods = [(i, r["name"]) for i, r in _objects(spec, "rods") if isinstance(r.get("name"), str)]
    group = {name: name for _, name in rods}

    def root(name: str) -> str:
        while group[name] != name:
            name = group[name]
        return name

    for _, joint in _objects(spec, "joints"):
        a, b = _rod_end(joint.get("a")), _rod_end(joint.get("b"))
        if a is not None and b is not None and a[0] in group and b[0] in group:
            group[root(a[0])] = root(b[0])
    held = {
        root(rod)
        for _, s in _objects(spec, "supports")
        if isinstance(rod := s.get("rod"), str) and rod in group
    }
    for i, name in rods:
        if root(name) not in held:
            report(
                index_path("rods", i),
                f"rod {name!r} is not held: no support on it or on a rod joined to it",
            )


def _check_cables(spec: dict[str, object], report: Report) -> None:
    for i, cable in _objects(spec, "cables"):
        path = index_path("cables", i)
        box = cable.get("anchor_box")
        if not isinstance(box, list) or len(box) != 2:
            continue
        lo, hi = _vector(box[0]), _vector(box[1])
        if lo is None or hi is None:
            continue
        inverted = [axis for axis, low, high in zip("xyz", lo, hi, strict=True) if low > high]
        if inverted:
            report(key_path(path, "anchor_box"), f"lo must be <= hi (axis {', '.join(inverted)})")
            continue
        anchor = _vector(cable.get("anchor"))
        if anchor is not None and not all(
            low <= x <= high for low, x, high in zip(lo, anchor, hi, strict=True)
        ):
            report(key_path(path, "anchor"), "outside anchor_box")


def _check_cable_routes(spec: dict[str, object], polylines: dict[str, list[tuple[float, ...]]],
                        report: Report) -> None:
    """Consecutive route points (anchor, guides, attachment) must be apart: a cable segment of
    no length has no direction to pull in. Points are taken on the rest polyline at ``s``; the
    model puts each on the nearest node, which can bring two closer still."""
    for i, cable in _objects(spec, "cables"):
        path = index_path("cables", i)
        guides = cable.get("guides", [])
        guides = guides if isinstance(guides, list) else []
        route = [("anchor", _vector(cable.get("anchor")))]
        route += [(f"guides[{j}]", _cable_point(g, polylines)) for j, g in enumerate(guides)]
        route.append(("attach", _cable_point(cable.get("attach"), polylines)))
        for (before, a), (after, b) in pairwise(route):
            if a is not None and b is not None and math.dist(a, b) <= ROUTE_POINT_TOLERANCE_M:
                report(f"{path}.{after}", f"at the same point as {before}: the cable between "
                       "them has no length, so no direction to pull in")


def _cable_point(point: object, polylines: dict[str, list[tuple[float, ...]]]) -> tuple[float, ...] | None:
    """Where a cable point (rod, s, offset) sits in the rest shape, or None if it is malformed."""
    if not isinstance(point, dict) or not is_finite(point.get("s")) or not isinstance(point.get("rod"), str):
        return None
    rod = polylines.get(point["rod"])
    offset = _vector(point.get("offset", [0.0, 0.0, 0.0]))
    if rod is None or offset is None:
        return None
    at = point_at_fraction(rod, float(point["s"]))  # type: ignore[arg-type]
    return tuple(x + o for x, o in zip(at, offset, strict=True))


def _check_tension_limits(spec: dict[str, object], report: Report) -> None:
    limits = {
        cable["name"]: cable["max_tension"]
        for _, cable in _objects(spec, "cables")
        if isinstance(cable.get("name"), str) and is_finite(cable.get("max_tension"))
    }
    for i, pose in _objects(spec, "poses"):
        tensions = pose.get("tensions")
        if not isinstance(tensions, dict):
            continue
        for name, tension in tensions.items():
            limit = limits.get(name)
            if limit is not None and is_finite(tension) and tension > limit:
                report(
                    key_path(key_path(index_path("poses", i), "tensions"), name),
                    f"exceeds the cable's max_tension ({limit:g} N)",
                )


def _check_servos(spec: dict[str, object], report: Report) -> None:
    servos = spec.get("servos")
    if not isinstance(servos, dict):
        return
    _check_servo_channels(servos, report)
    for name, servo in servos.items():
        if not isinstance(servo, dict):
            continue
        path = key_path("servos", name)
        low, high, neutral = (_or_default(servo, k) for k in ("min_us", "max_us", "neutral_us"))
        if not (is_finite(low) and is_finite(high)):
            continue
        if low >= high:
            report(key_path(path, "max_us"), f"must be > min_us ({low:g})")
        elif is_finite(neutral) and not low <= neutral <= high:
            report(
                key_path(path, "neutral_us"), f"must be in [min_us, max_us] ([{low:g}, {high:g}])"
            )


def _check_servo_channels(servos: dict[str, object], report: Report) -> None:
    """One controller output drives one servo: a second servo on a channel is named (``servo``
    had refused it, and ``validate`` let it pass)."""
    owner: dict[int, str] = {}
    for name, servo in servos.items():
        channel = servo.get("channel") if isinstance(servo, dict) else None
        if not isinstance(channel, int) or isinstance(channel, bool):
            continue
        first = owner.setdefault(channel, name)
        if first != name:
            report(key_path(key_path("servos", name), "channel"),
                   f"channel {channel} is already used by {key_path('servos', first)}")


def _check_user_template_names(options: dict[str, object], report: Report) -> list[str]:
    """The user templates' names; a built-in's name or one given twice is a problem."""
    names: list[str] = []
    for i, definition in _objects(options, "user_templates"):
        name = definition.get("name")
        if not isinstance(name, str):
            continue
        where = key_path(index_path("options.user_templates", i), "name")
        if name in (*TEMPLATE_TYPES, "TG"):
            report(where, f"{name!r} is a built-in template's name; give the user template another")
        elif name in names:
            report(where, f"duplicate user template name {name!r}")
        else:
            names.append(name)
    return names


def _check_coil_lookalikes(options: dict[str, object], report: Report) -> None:
    """A user template without a coil may not name its parameters radius, turns and pitch all:
    its result entry would carry them, which is how export tells a user coil (fabrication/coils.py)."""
    for i, definition in _objects(options, "user_templates"):
        params = definition.get("params")
        names = {p.get("name") for p in params if isinstance(p, dict)} if isinstance(params, list) else set()
        if definition.get("coil") is None and {"radius", "turns", "pitch"} <= names:
            report(key_path(index_path("options.user_templates", i), "params"),
                   "parameters named radius, turns and pitch are a coil's (its result entry would read as "
                   "one); rename one, or give the template a coil")


def _check_options(spec: dict[str, object], report: Report) -> None:
    options = spec.get("options")
    if not isinstance(options, dict):
        return
    stages = options.get("stages")
    if isinstance(stages, list) and all(s in STAGES for s in stages if isinstance(s, str)):
        known = [s for s in stages if isinstance(s, str)]
        if known != sorted(set(known), key=STAGES.index):
            report(
                "options.stages",
                "must name each stage at most once, in the order " + ", ".join(STAGES),
            )
        elif known and known[0] != STAGES[0]:  # templates go where Stage 1 softens the wire
            report("options.stages", f"{known[0]} needs {STAGES[0]} before it (its templates go where "
                   "Stage 1 softens the wire)")
    user = _check_user_template_names(options, report)
    _check_coil_lookalikes(options, report)
    first_pin: dict[tuple[str, int], int] = {}
    for i, pin in _objects(options, "template_pins"):
        kind = pin.get("type")
        if isinstance(kind, str) and kind and kind not in (*TEMPLATE_TYPES, *user):
            report(key_path(index_path("options.template_pins", i), "type"),
                   "must be one of " + ", ".join(json.dumps(c) for c in (*TEMPLATE_TYPES, *user))
                   + " (the built-ins and options.user_templates)")
        rod, slot = pin.get("rod"), pin.get("slot")
        if not (isinstance(rod, str) and is_integer(slot)):
            continue
        if (rod, slot) in first_pin:
            report(
                index_path("options.template_pins", i),
                f"pins the same slot as template_pins[{first_pin[rod, slot]}]",
            )
        else:
            first_pin[rod, slot] = i
    _check_template_boxes(spec, options, report)


def _spec_machine(spec: dict[str, object]) -> dict[str, float] | None:
    """The machine a design would use (defaults from the radius, the spec's fields over them),
    or None where a field is unusable (reported on its own)."""
    from .defaults import machine_defaults  # defaults validates with this module

    material, given = spec.get("material"), spec.get("machine")
    radius = material.get("radius") if isinstance(material, dict) else None
    if not (is_finite(radius) and MIN_WIRE_RADIUS_M <= radius <= MAX_WIRE_RADIUS_M):
        return None
    machine = {**machine_defaults(float(radius)), **(given if isinstance(given, dict) else {})}
    fields = ("template_length", "h_max", "d_min", "alpha_max_deg")
    if not all(is_finite(machine.get(k)) and machine[k] > 0 for k in fields) or machine["alpha_max_deg"] > 180:
        return None
    return {**{k: float(machine[k]) for k in fields}, "wire_radius": float(radius)}


def _empty_box(machine: dict[str, float], template: Any) -> str | None:
    """Why a template (a TemplateDef) has no shapes on this machine (its parameter box empty
    there), or None: a design with it would stop only when its database is built."""
    from ..templates import TemplateError

    try:
        template.bounds(machine)
    except TemplateError as exc:
        return str(exc)
    return None


def _check_template_boxes(spec: dict[str, object], options: dict[str, object], report: Report) -> None:
    """Pinned built-ins and every user template against the spec's own machine."""
    pins = [(i, pin["type"]) for i, pin in _objects(options, "template_pins") if pin.get("type") in TEMPLATE_TYPES]
    users = _objects(options, "user_templates")
    machine = _spec_machine(spec) if pins or users else None
    if machine is None:
        return
    try:  # the templates need numpy, which validating a spec does not (Blender's own Python)
        from ..templates import TemplateError, get_template
        from ..templates.definition import TemplateDef
    except ImportError:
        return  # the design that would use them says what is missing

    for i, kind in pins:
        if (empty := _empty_box(machine, get_template(kind))) is not None:
            report(key_path(index_path("options.template_pins", i), "type"),
                   f"{kind} cannot be made on this machine: {empty}")
    for i, definition in users:
        try:
            template = TemplateDef(definition)
        except TemplateError:
            continue  # reported where the definition is checked
        if template.generic:  # registering it would refuse it only once a design starts
            report(key_path(index_path("options.user_templates", i), "generic"), "only the built-in TG is generic")
        elif (empty := _empty_box(machine, template)) is not None:
            report(index_path("options.user_templates", i), f"has no shapes on this machine: {empty}")


def _objects(container: object, key: str) -> list[tuple[int, dict[str, object]]]:
    """The (index, item) pairs of the array ``container[key]`` whose items are objects."""
    items = container.get(key) if isinstance(container, dict) else None
    if not isinstance(items, list):
        return []
    return [(i, item) for i, item in enumerate(items) if isinstance(item, dict)]


def _rod_end(value: object) -> tuple[str, str] | None:
    if not isinstance(value, dict):
        return None
    rod, end = value.get("rod"), value.get("end")
    return (rod, end) if isinstance(rod, str) and isinstance(end, str) and end in ROD_ENDS else None


def _end_point(points: list[tuple[float, ...]], end: str) -> tuple[float, ...]:
    return points[0] if end == "start" else points[-1]


def _direction(origin: tuple[float, ...], towards: tuple[float, ...]) -> tuple[float, ...] | None:
    """Unit vector from ``origin`` to ``towards``; None where they coincide (reported elsewhere)."""
    d = math.dist(origin, towards)
    if d <= DUPLICATE_POINT_TOLERANCE_M:
        return None
    return tuple((t - o) / d for o, t in zip(origin, towards, strict=True))


def _leaving(points: list[tuple[float, ...]], end: str) -> tuple[float, ...] | None:
    """The direction in which a rod leaves its ``end``."""
    return _direction(points[0], points[1]) if end == "start" else _direction(points[-1], points[-2])


def _folds_back(u: tuple[float, ...] | None, v: tuple[float, ...] | None) -> bool:
    """Whether two directions leaving one point coincide: the wire turns by 180° there, where
    the model's rest frames cannot be carried across (as its check, to 1e-12)."""
    return u is not None and v is not None and sum(a * b for a, b in zip(u, v, strict=True)) > 1 - 1e-12


def _same_way(u: tuple[float, ...] | None, v: tuple[float, ...] | None) -> bool:
    """Whether two directions leaving one point are within JOINT_APART_DEG: a joint's pair of
    them turns by nearly 180°, where the model's bending stencil breaks down (a load closing a
    1° fork buckles it at 1 % of yield, and its Newton solve fails at 15 %)."""
    return (u is not None and v is not None
            and sum(a * b for a, b in zip(u, v, strict=True)) > math.cos(math.radians(JOINT_APART_DEG)))


def _or_default(servo: dict[str, object], key: str) -> object:
    default = SERVO.fields[key].default
    return servo.get(key, None if default is NO_DEFAULT else default)


def _vector(value: object) -> tuple[float, ...] | None:
    """``value`` as three floats, or None if it is not a well-formed vector."""
    if isinstance(value, list) and len(value) == 3 and all(is_finite(x) for x in value):
        return tuple(float(x) for x in value)
    return None


