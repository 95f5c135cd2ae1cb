"""Defaults of the design spec: the machine table, derived defaults, and the normalised spec.

Static defaults (options, empty arrays, gravity, offsets) are declared in ``schema.py``; the
ones that depend on other fields (machine from the radius, segment lengths, pose tensions) are
computed here. The rules are documented in docs/spec.md.
"""

from __future__ import annotations

import copy
import math
from bisect import bisect_right
from itertools import pairwise
from typing import Any

from ..polyline import turning_angle
from .errors import SpecError
from .schema import CORNER_ANGLE_DEG, NO_DEFAULT, SPEC, Array, Map, Node, Object
from .validate import validate_spec

# The paper's values for a DI Wire Pro bending spring steel (method.md §5), in metres:
# wire radius -> template end-to-end length l, template height limit h_max, shortest straight.
_MACHINE_TABLE: tuple[tuple[float, dict[str, float]], ...] = (
    (0.0005, {"template_length": 0.020, "h_max": 0.040, "d_min": 0.007}),
    (0.001, {"template_length": 0.032, "h_max": 0.064, "d_min": 0.011}),
    (0.002, {"template_length": 0.072, "h_max": 0.144, "d_min": 0.025}),
)
ALPHA_MAX_DEG = 120.0
# At least this many edges per template length and per rod, so templates and bends resolve:
# a cantilever's tip deflection errs by -0.31 % with ten edges and -0.02 % with thirty; a beam
# clamped at both ends by up to -0.57 % with thirty (Model::place_halves).
SEGMENTS_PER_TEMPLATE = 10
SEGMENTS_PER_ROD = 30
# A curved stretch (a coil drawn as points) gets edges that turn at most this much: its chords
# stiffen it by about the square of the turn (a 3 mm coil radius at 2 mm edges, 38 degrees an
# edge, was 4.4 % too stiff; 10 degrees, about 0.3 %), but never below 1/8 of the rule above,
# so that jitter in a drawn curve cannot multiply the edges.
MAX_EDGE_TURN_RAD = math.radians(10.0)
MAX_CURVATURE_REFINEMENT = 8.0
# ... nor into more edges than this on one rod (a quarter of validate's MAX_EDGES): a long coil
# that the rule above gives a valid edge count stays valid.
MAX_REFINED_EDGES = 5000


def machine_defaults(radius_m: float) -> dict[str, float]:
    """Machine limits for a wire of radius ``radius_m``.

    Between the table's radii each length is interpolated linearly in r; below the smallest or
    above the largest radius the nearest row is scaled in proportion to r (a bender's geometry
    scales with the wire it bends). ``alpha_max_deg`` is 120 for every radius.
    """
    if isinstance(radius_m, bool) or not isinstance(radius_m, int | float):
        raise ValueError(f"radius must be a number, got {radius_m!r}")
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise ValueError(f"radius must be finite and > 0, got {radius_m!r}")
    radii = [radius for radius, _ in _MACHINE_TABLE]
    if radius_m <= radii[0] or radius_m >= radii[-1]:
        row_radius, row = _MACHINE_TABLE[0 if radius_m <= radii[0] else -1]
        lengths = {key: value * radius_m / row_radius for key, value in row.items()}
    else:
        k = bisect_right(radii, radius_m) - 1
        (r0, low), (r1, high) = _MACHINE_TABLE[k], _MACHINE_TABLE[k + 1]
        t = (radius_m - r0) / (r1 - r0)
        # (1 - t) * a + t * b is exact at both ends, so table radii give the table values.
        lengths = {key: (1 - t) * low[key] + t * high[key] for key in low}
    return {**lengths, "alpha_max_deg": ALPHA_MAX_DEG}


def default_segment_length(points: list[list[float]], template_length: float,
                           corner_angle_deg: float = CORNER_ANGLE_DEG) -> float:
    """min(l / 10, rod length / 30): ten edges per template and at least thirty per rod; shorter
    where the curve turns more than MAX_EDGE_TURN_RAD within such an edge (corners, which stay
    nodes, not counted), by at most MAX_CURVATURE_REFINEMENT and into at most MAX_REFINED_EDGES."""
    rod_length = sum(math.dist(a, b) for a, b in pairwise(points))
    segment = min(template_length / SEGMENTS_PER_TEMPLATE, rod_length / SEGMENTS_PER_ROD)
    return refined_for_curvature(points, segment, corner_angle_deg)


def refined_for_curvature(points: list[list[float]], segment: float,
                          corner_angle_deg: float = CORNER_ANGLE_DEG) -> float:
    """``segment``, shorter where the curve turns more than MAX_EDGE_TURN_RAD within one (by at
    most MAX_CURVATURE_REFINEMENT, into at most MAX_REFINED_EDGES)."""
    rod_length = sum(math.dist(a, b) for a, b in pairwise(points))
    turn = _largest_turn_within(points, segment, math.radians(corner_angle_deg))
    refined = segment / min(max(turn / MAX_EDGE_TURN_RAD, 1.0), MAX_CURVATURE_REFINEMENT)
    return max(refined, min(segment, rod_length / MAX_REFINED_EDGES))


def _largest_turn_within(points: list[list[float]], window: float, corner: float) -> float:
    """The most the polyline turns (vertices below the corner angle) over any stretch of arc
    length ``window``, half of each vertex's turn spread over each of its half edges."""
    lengths = [math.dist(a, b) for a, b in pairwise(points)]
    turns = [turning_angle(a, b, c) for a, b, c in zip(points, points[1:], points[2:], strict=False)]
    turns = [t if t < corner else 0.0 for t in turns]  # corners stay nodes: nothing to resolve
    knots, turned = [0.0], [0.0]  # at vertices and edge midpoints: arc length, turning so far
    for i, length in enumerate(lengths):
        before = turns[i - 1] / 2 if i > 0 else 0.0  # vertex i's second half
        after = turns[i] / 2 if i < len(turns) else 0.0  # vertex i + 1's first half
        arc, so_far = knots[-1], turned[-1]
        knots += [arc + length / 2, arc + length]
        turned += [so_far + before, so_far + before + after]
    # The turning is linear between knots, so the largest gain over a window has an end at one.
    return max(max(_at(knots, turned, k + window) - _at(knots, turned, k),
                   _at(knots, turned, k) - _at(knots, turned, k - window)) for k in knots)


def _at(knots: list[float], values: list[float], s: float) -> float:
    """``values`` interpolated linearly at arc length ``s`` (held beyond the ends)."""
    if s <= knots[0]:
        return values[0]
    if s >= knots[-1]:
        return values[-1]
    j = bisect_right(knots, s)
    a, b = knots[j - 1], knots[j]
    return values[j - 1] + (values[j] - values[j - 1]) * (s - a) / (b - a) if b > a else values[j]


def normalize_spec(spec: dict[str, Any]) -> dict[str, Any]:
    """A deep copy of ``spec`` with every default filled; raises SpecError if it is invalid."""
    problems = validate_spec(spec)
    if problems:
        raise SpecError(problems)
    result = _fill(SPEC, copy.deepcopy(spec))
    result["machine"] = {
        **machine_defaults(result["material"]["radius"]),
        **result.get("machine", {}),
    }
    template_length = result["machine"]["template_length"]
    for rod in result["rods"]:
        rod.setdefault("segment_length", default_segment_length(rod["points"], template_length,
                                                                rod["corner_angle_deg"]))
    # simulate needs a tension for every cable in every pose; an unlisted cable is slack.
    for pose in result["poses"]:
        for cable in result["cables"]:
            pose["tensions"].setdefault(cable["name"], 0.0)
    return result


def _fill(node: Node, value: Any) -> Any:
    """Fills the schema's static defaults into a valid ``value``, in place."""
    match node:
        case Object():
            for key, member in node.fields.items():
                if key not in value and member.default is not NO_DEFAULT:
                    value[key] = copy.deepcopy(member.default)
                if key in value:
                    value[key] = _fill(member.node, value[key])
        case Array():
            value[:] = [_fill(node.item, item) for item in value]
        case Map():
            for key in value:
                value[key] = _fill(node.value, value[key])
    return value
