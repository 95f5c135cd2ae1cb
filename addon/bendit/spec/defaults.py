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

from .errors import SpecError
from .schema import NO_DEFAULT, SPEC, Array, Map, Node, Object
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
# a cantilever's tip deflection errs by about 235 % / n^2 with n edges (-2.35 % with ten,
# -0.26 % with thirty).
SEGMENTS_PER_TEMPLATE = 10
SEGMENTS_PER_ROD = 30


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


def default_segment_length(points: list[list[float]], template_length: float) -> float:
    """min(l / 10, rod length / 30): ten edges per template and at least thirty per rod."""
    rod_length = sum(math.dist(a, b) for a, b in pairwise(points))
    return min(template_length / SEGMENTS_PER_TEMPLATE, rod_length / SEGMENTS_PER_ROD)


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
        rod.setdefault("segment_length", default_segment_length(rod["points"], template_length))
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
