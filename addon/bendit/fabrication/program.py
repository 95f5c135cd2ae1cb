"""A rod's bend program: the sequence of feed–rotate–bend steps that makes its rest shape.

Signs follow the reconstruction rule of spec-v1 ("Bend program"): keep a tangent u and a
bend-plane normal n; each step advances by ``length`` along u, turns n about u by ``rotation``
(right hand), then turns u about n by ``angle``. Angles are ≥ 0; the bend direction lives in n.
For a planar piece n stays ± the plane normal, so rotations are exactly 0 or π (a bend the
other way, done by ducking the pin on a two-axis bender); a spatial piece gets signed
rotations in (−π, π]. ``coil`` steps are manual: their length is extra wire to leave for a
hand-wound coil, and they take no part in the reconstruction.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .coils import Coil, collapse_coils, rod_coils
from .errors import FabricationError
from .geometry import Points, as_points, is_planar, plane_basis
from .machine import Machine
from .polyline_bends import (
    STRAIGHT_ANGLE,
    bend_angles,
    fabrication_problems,
    merge_collinear,
    round_corners,
)


@dataclass(frozen=True)
class Step:
    length: float  # m, straight fed before rotating and bending
    rotation: float  # rad, about the wire axis, right hand
    angle: float  # rad, >= 0
    kind: str  # "bend", "coil" or "end"
    coil: Coil | None = None


@dataclass(frozen=True)
class BendProgram:
    rod: str
    points: Points  # the polyline the steps make (coils as chords, corners rounded)
    planar: bool
    steps: tuple[Step, ...]
    rounded_corners: int

    def bends(self) -> list[Step]:
        return [step for step in self.steps if step.kind == "bend"]


def _normals(points: Points, planar: bool, angles: list[float]) -> list[np.ndarray]:
    """Bend-plane normal per bend; a straight vertex carries the previous normal on."""
    edges = np.diff(points, axis=0)
    plane_normal = plane_basis(points)[1]
    normals: list[np.ndarray | None] = []
    for k, angle in enumerate(angles, start=1):
        if angle < STRAIGHT_ANGLE:
            normals.append(None)
            continue
        binormal = np.cross(edges[k - 1], edges[k])
        if planar:
            normals.append(plane_normal if binormal @ plane_normal >= 0 else -plane_normal)
        else:
            normals.append(binormal / np.linalg.norm(binormal))
    first = next((n for n in normals if n is not None), plane_normal)
    filled: list[np.ndarray] = []
    for normal in normals:
        filled.append(normal if normal is not None else (filled[-1] if filled else first))
    return [first, *filled]


def _steps(points: Points, planar: bool) -> list[Step]:
    edges = np.diff(points, axis=0)
    lengths = np.linalg.norm(edges, axis=1)
    angles = bend_angles(points)
    normals = _normals(points, planar, angles)
    steps = []
    for k, angle in enumerate(angles, start=1):
        if angle < STRAIGHT_ANGLE:
            steps.append(Step(float(lengths[k - 1]), 0.0, 0.0, "bend"))
            continue
        before, after, axis = normals[k - 1], normals[k], edges[k - 1] / lengths[k - 1]
        rotation = math.atan2(float(np.cross(before, after) @ axis), float(before @ after))
        if planar:
            rotation = 0.0 if abs(rotation) < math.pi / 2 else math.pi
        elif rotation <= -math.pi + 1e-12:
            rotation = math.pi
        steps.append(Step(float(lengths[k - 1]), rotation, angle, "bend"))
    steps.append(Step(float(lengths[-1]), 0.0, 0.0, "end"))
    return steps


def bend_program(rod: dict[str, Any], rod_index: int, machine: Machine) -> BendProgram:
    """Program for ``rods[rod_index]`` of a result, from its ``rest_points`` and templates.

    Coils become chords, collinear points merge, corners sharper than alpha_max are rounded,
    and the limits are checked (FabricationError names the rod's JSON path, the rod and the bend).
    """
    name = str(rod.get("name", f"rod{rod_index}"))
    where = f"rods[{rod_index}].rest_points: rod {name!r}"  # the JSON path, and the rod as the user knows it
    try:
        points = as_points(rod.get("rest_points"))
    except ValueError as exc:
        raise FabricationError(f"rods[{rod_index}].rest_points: {exc}") from None
    coils = rod_coils(rod, rod_index)
    points, coil_starts = collapse_coils(points, coils)
    keep = {index for start in coil_starts for index in (start, start + 1)}
    points, kept = merge_collinear(points, keep=keep)
    coil_starts = [bisect.bisect_right(kept, start) - 1 for start in coil_starts]
    angles_before = bend_angles(points)
    try:
        points, outgoing = round_corners(points, machine.alpha_max, machine.d_min)
    except FabricationError as exc:
        raise FabricationError(f"{where}: {exc}") from None
    problems = fabrication_problems(points, machine.alpha_max, machine.d_min, machine.pin_radius,
                                    2 * machine.wire_radius)
    if problems:  # one line each, as the CLI reports invalid input
        raise FabricationError("\n".join(f"{where}: {message}" for _, message in problems))
    steps = _steps(points, is_planar(points))
    for coil, start in sorted(zip(coils, coil_starts, strict=True), key=lambda c: -c[1]):
        edge = outgoing[start]
        # The fed chord holds the coil's leads and its axial run: the helix needs its own wire
        # beyond that run, not beyond the whole chord (that left out the leads).
        extra = max(0.0, coil.wire_length() - coil.axial_length())
        steps.insert(edge, Step(extra, 0.0, 0.0, "coil", coil))
    rounded = sum(angle > machine.alpha_max + 1e-6 for angle in angles_before)
    return BendProgram(name, points, is_planar(points), tuple(steps), rounded)
