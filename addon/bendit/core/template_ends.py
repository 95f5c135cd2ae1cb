"""Where a template meets the wire at a bend (method.md §6, on curved rods).

A template runs along its slot's chord; on a curved rod the wire beyond the slot (or the next
template's chord) meets that chord at a junction bend of angle φ. The template's end straight
is then a straight of its own between two bends: shorter than d_min it is only buildable if
the repair after refining (polyline_bends.merge_close_bends) can join the template's end bend
with the junction, which it does only within α_max. So an end with φ > 0 needs its straight ≥
d_min, or end bend + φ ≤ α_max (the joined 3D angle is at most the sum). On a 46° junction
next to a 103° end bend this is what decides whether the design can be built at all.

The wire's next bend may also lie a gap g beyond the template's end (a corner of a bone
chain a few millimetres on, where the region ended short of it): the straight between the two
bends is then the template's end straight plus g, held to the same rule. On random bone
chains such templates had ended 4–6 mm from a joint's corner, unbuildable.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..templates.definition import bends_and_straights
from .model_build import BuiltModel
from .rest_shape import Slot, TemplatedShape

JUNCTION_TOL = 1e-4  # rad: below this an end continues straight (polyline_bends.STRAIGHT_ANGLE)


class Junction(NamedTuple):
    angle: float  # φ of the wire's first bend beyond a template's end (0: none within d_min)
    gap: float = 0.0  # m from the template's end to that bend


STRAIGHT_ON = (Junction(0.0), Junction(0.0))


def junction_bends(built0: BuiltModel, spans: list[tuple[int, float]], length: float,
                   clearance: float, d_min: float) -> list[tuple[Junction, Junction]]:
    """Per slot (rod index, arc start), sorted like TemplatedShape's slots: the wire's first bend
    within d_min beyond its start and its end, with straight templates in every slot."""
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
        first, last = shape.slot_nodes(i)
        out.append((_next_bend(pts, first, -1, d_min), _next_bend(pts, last, 1, d_min)))
    return out


def _next_bend(pts: np.ndarray, node: int, step: int, d_min: float) -> Junction:
    """The first bend at or beyond ``node`` walking by ``step``, within d_min."""
    gap = 0.0
    while 0 < node < len(pts) - 1 and gap < d_min:
        turn = _turn(pts, node)
        if turn > JUNCTION_TOL:
            return Junction(turn, gap)
        gap += float(np.linalg.norm(pts[node + step] - pts[node]))
        node += step
    return Junction(0.0)


def _turn(pts: np.ndarray, node: int) -> float:
    if node <= 0 or node >= len(pts) - 1:
        return 0.0
    u, v = pts[node] - pts[node - 1], pts[node + 1] - pts[node]
    return float(np.arctan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v)))


def end_problems(template: Any, values: dict[str, float], machine: dict[str, Any],
                 ends: tuple[Junction, Junction]) -> list[str]:
    """Why this instance cannot meet its slot's junction bends (empty: it can)."""
    if all(end.angle <= JUNCTION_TOL for end in ends):
        return []
    polyline = np.asarray(template.vertices(values, machine["template_length"]))
    _, angles, straights = bends_and_straights(polyline[:, :2])
    if not len(angles):
        return []
    d_min, alpha_max = machine["d_min"], math.radians(machine["alpha_max_deg"])
    problems = []
    for where, (phi, gap), own, bend in (("start", ends[0], straights[0], angles[0]),
                                         ("end", ends[1], straights[-1], angles[-1])):
        straight = own + gap
        if phi > JUNCTION_TOL and straight < d_min * (1 - 1e-9) and bend + phi > alpha_max + 1e-9:
            at = f"where the wire meets the template's {where}" if gap == 0 else (
                f"{gap * 1e3:.2f} mm beyond the template's {where}")
            problems.append(f"junction: the wire's {math.degrees(phi):.1f}° bend {at} is {straight * 1e3:.2f} mm "
                            f"from the template's {math.degrees(bend):.1f}° bend (< d_min) and cannot join it "
                            f"within α_max")
    return problems
