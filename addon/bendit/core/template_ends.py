"""Where a template meets the wire at a bend (method.md §6, on curved rods).

A template runs along its slot's chord; on a curved rod the wire beyond the slot (or the next
template's chord) meets that chord at a junction bend of angle φ. The template's end straight
is then a straight of its own between two bends: shorter than d_min it is only buildable if
the repair after refining (close_bends.merge_close_bends) can join the template's end bend
with the junction, which it does only within α_max. So an end with φ > 0 needs its straight ≥
d_min, or end bend + φ ≤ α_max (the joined 3D angle is at most the sum). On a 46° junction
next to a 103° end bend this is what decides whether the design can be built at all.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..templates.definition import bends_and_straights
from .model_build import BuiltModel
from .rest_shape import Slot, TemplatedShape

JUNCTION_TOL = 1e-4  # rad: below this an end continues straight (polyline_bends.STRAIGHT_ANGLE)


def junction_angles(built0: BuiltModel, spans: list[tuple[int, float]], length: float,
                    clearance: float) -> list[tuple[float, float]]:
    """Per slot (rod index, arc start), sorted like TemplatedShape's slots: the junction angles φ at
    its start and end with straight templates in every slot (0 at a rod's end)."""
    from ..templates import get_template

    straight = get_template("T0").simulation_polyline
    slots = [Slot(rod=rod, a=a, length=length, template="T0", vertices=straight, names=[],
                  held={"theta": 0.0}) for rod, a in spans]
    segment = min(r["segment_length"] for r in built0.spec["rods"])
    shape = TemplatedShape(built0.rod_points, slots, segment, np.zeros(0), clearance=clearance)
    rods = shape.rods(np.zeros(0))
    out = []
    for i, slot in enumerate(shape.slots):
        pts = rods[slot.rod]
        out.append(tuple(_turn(pts, node) for node in shape.slot_nodes(i)))
    return out


def _turn(pts: np.ndarray, node: int) -> float:
    if node <= 0 or node >= len(pts) - 1:
        return 0.0
    u, v = pts[node] - pts[node - 1], pts[node + 1] - pts[node]
    return float(np.arctan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v)))


def end_problems(template: Any, values: dict[str, float], machine: dict[str, Any],
                 junctions: tuple[float, float]) -> list[str]:
    """Why this instance cannot meet its slot's junction bends (empty: it can)."""
    if max(junctions) <= JUNCTION_TOL:
        return []
    polyline = np.asarray(template.vertices(values, machine["template_length"]))
    _, angles, straights = bends_and_straights(polyline[:, :2])
    if not len(angles):
        return []
    d_min, alpha_max = machine["d_min"], math.radians(machine["alpha_max_deg"])
    problems = []
    for where, phi, straight, bend in (("start", junctions[0], straights[0], angles[0]),
                                       ("end", junctions[1], straights[-1], angles[-1])):
        if phi > JUNCTION_TOL and straight < d_min * (1 - 1e-9) and bend + phi > alpha_max + 1e-9:
            problems.append(f"junction: the {math.degrees(phi):.1f}° bend where the wire meets the template's "
                            f"{where} is {straight * 1e3:.2f} mm from its {math.degrees(bend):.1f}° bend "
                            f"(< d_min) and cannot join it within α_max")
    return problems
