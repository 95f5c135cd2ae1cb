"""Helical-spring templates (T9–T11, and user templates with a ``coil``): coiled by hand after
bending (method.md §5).

The machine leaves the coil's stretch of wire straight: its chord (the template's end points,
s_start to s_end on the rest polyline: the straight leads and the helix's axial run) plus the
extra wire the helix needs beyond its axial run. After bending, that straight is wound on a
mandrel of the template's radius with its turns and pitch, the leads left straight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..spec.schema import COIL_TYPES, MAX_COORDINATE_M, TEMPLATE_TYPES
from .errors import FabricationError
from .geometry import Points, arc_fractions, point_at_fraction

COIL_PARAMS = ("radius", "turns", "pitch")  # m, count, m per turn
# Beyond these a coil's wire overflows (a 1e300 radius had left a coil row of no extra wire).
COIL_LIMITS = {"radius": MAX_COORDINATE_M, "turns": 1e6, "pitch": MAX_COORDINATE_M}
_BUILTIN_TYPES = frozenset((*TEMPLATE_TYPES, "TG"))


def is_coil_entry(template: dict[str, Any]) -> bool:
    """Whether a result's template entry (rods[*].templates[*], or a spec's rods[*].coils[*])
    is a coil: a built-in coil (T9–T11), or a user template's (no built-in name) whose params
    carry radius, turns and pitch. Export reads the result alone, with no user template
    registered, so the entry's own fields are what tell: every coil's entry carries them
    (template_entry, rods[*].coils), and validation refuses a user template without a coil whose
    parameters are named so (docs/templates.md)."""
    kind = template.get("type")
    if kind in COIL_TYPES:
        return True  # its params are checked in rod_coils: a T10 without them is an error, not a bend
    params = template.get("params")
    return (isinstance(kind, str) and kind not in _BUILTIN_TYPES and isinstance(params, dict)
            and all(name in params for name in COIL_PARAMS))


@dataclass(frozen=True)
class Coil:
    template: str
    s_start: float
    s_end: float
    radius: float  # m, helix (mandrel centreline) radius
    turns: float
    pitch: float  # m per turn

    def wire_length(self) -> float:
        """Wire in the helix (m): turns · √((2πR)² + pitch²)."""
        return self.turns * math.hypot(2.0 * math.pi * self.radius, self.pitch)

    def axial_length(self) -> float:
        """Length of the helix along its axis, the chord (m): turns · pitch."""
        return self.turns * self.pitch


def rod_coils(rod: dict[str, Any], rod_index: int) -> list[Coil]:
    """The coil templates of ``rods[rod_index]`` of a result, ordered along the rod."""
    coils = []
    for j, template in enumerate(rod.get("templates", [])):
        if not is_coil_entry(template):
            continue
        path = f"rods[{rod_index}].templates[{j}]"
        params = template.get("params", {})
        values = []
        for name in COIL_PARAMS:
            value = params.get(name)
            limit = COIL_LIMITS[name]
            if not isinstance(value, int | float) or isinstance(value, bool) or not 0 < value <= limit:
                raise FabricationError(f"{path}.params.{name}: missing or not a number in (0, {limit:g}]")
            values.append(float(value))
        s_start, s_end = float(template["s_start"]), float(template["s_end"])
        if not 0.0 <= s_start < s_end <= 1.0:
            raise FabricationError(f"{path}: needs 0 <= s_start < s_end <= 1")
        coils.append(Coil(template["type"], s_start, s_end, *values))
    coils.sort(key=lambda coil: coil.s_start)
    for first, second in zip(coils, coils[1:], strict=False):
        if second.s_start < first.s_end:
            raise FabricationError(f"rods[{rod_index}].templates: coil templates overlap")
    return coils


# Order of entries at one s: a kept original vertex, then a coil's end, then the next coil's
# start, so back-to-back coils each keep their own chord and a start is found by its rank.
_ORIGINAL, _COIL_END, _COIL_START = 0, 1, 2


def collapse_coils(points: Points, coils: list[Coil]) -> tuple[Points, list[int]]:
    """Replace each coil's stretch of the polyline by its chord.

    Returns the new points and, per coil, the index of the chord's first vertex.
    """
    fractions = arc_fractions(points)
    entries: list[tuple[float, int, np.ndarray]] = []  # (s, rank, point)
    for s, point in zip(fractions, points, strict=True):
        if not any(coil.s_start < s < coil.s_end for coil in coils):
            entries.append((float(s), _ORIGINAL, point))
    for coil in coils:
        entries.append((coil.s_start, _COIL_START, point_at_fraction(points, coil.s_start)))
        entries.append((coil.s_end, _COIL_END, point_at_fraction(points, coil.s_end)))
    entries.sort(key=lambda entry: (entry[0], entry[1]))
    collapsed = np.array([entry[2] for entry in entries])
    starts = [next(i for i, (s, rank, _) in enumerate(entries) if rank == _COIL_START and s == coil.s_start)
              for coil in coils]
    return collapsed, starts
