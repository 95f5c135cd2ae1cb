"""Polyline to bends (method.md §6): merge collinear points, round corners, check limits.

A bend sits at every interior vertex of the polyline; its angle is the turning angle
θₖ = atan2(|uₖ₋₁×uₖ|, uₖ₋₁·uₖ) between the adjacent edge directions, and the straight
before bend k is the edge length ℓₖ₋₁ (sharp-corner model: the vertices are the
intersection points of the straights). Bends are numbered from 1 along the wire.
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

from .clearance import close_passes
from .errors import FabricationError
from .geometry import Points, edge_lengths, turning_angle
from .pin_radius import setback

# Points closer than this to the chord between their kept neighbours are merged away.
COLLINEAR_TOLERANCE = 1e-5  # m
# Slack on the limit checks, so a shape optimised exactly onto a limit passes.
LENGTH_SLACK = 1e-6  # m
ANGLE_SLACK = 1e-6  # rad
# Below this a vertex counts as straight (no bend, no plane): merging leaves such vertices only
# where a coil starts or ends.
STRAIGHT_ANGLE = 1e-4  # rad


def _distances_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each row of ``p`` to the segment from ``a`` to ``b``."""
    ab = b - a
    denominator = float(ab @ ab)
    t = np.zeros(len(p)) if denominator == 0.0 else np.clip((p - a) @ ab / denominator, 0, 1)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _drop_repeated(points: Points, tolerance: float, keep: Collection[int]) -> list[int]:
    """Indices left after dropping points within ``tolerance`` of the previous kept one (the
    ends and ``keep`` vertices win over the points they repeat)."""
    kept = [0]
    for j in range(1, len(points)):
        if np.linalg.norm(points[j] - points[kept[-1]]) > tolerance:
            kept.append(j)
        elif (j == len(points) - 1 or j in keep) and len(kept) > 1 and kept[-1] not in keep:
            kept[-1] = j
    if kept[-1] != len(points) - 1:
        kept.append(len(points) - 1)
    return kept


def merge_collinear(
    points: Points, tolerance: float = COLLINEAR_TOLERANCE, keep: Collection[int] = ()
) -> tuple[Points, list[int]]:
    """Drop repeated points and points lying on the chord of their neighbours.

    Greedy: from each kept point, reach as far along the polyline as every skipped point stays
    within ``tolerance`` of the chord (so noise does not accumulate into a lost bend). Vertices
    in ``keep`` are never dropped. Returns the new points and the kept original indices.
    """
    candidates = _drop_repeated(points, tolerance, keep)
    kept = [0]
    while kept[-1] < len(candidates) - 1:
        start = kept[-1]
        reach = start + 1
        for candidate in range(start + 2, len(candidates)):
            if candidates[reach] in keep:
                break
            between = points[candidates[start + 1 : candidate]]
            a, b = points[candidates[start]], points[candidates[candidate]]
            if _distances_to_segment(between, a, b).max() <= tolerance:
                reach = candidate
            else:
                break
        kept.append(reach)
    indices = [candidates[k] for k in kept]
    return points[indices], indices


def _corner_chain(
    previous: np.ndarray, corner: np.ndarray, following: np.ndarray,
    alpha_max: float, d_min: float,
) -> tuple[list[np.ndarray], float]:
    """Points replacing one corner sharper than ``alpha_max``, and how far it cuts each edge.

    k = ⌈θ/α_max⌉ bends of θ/k each, joined by k−1 straights of length d_min, in the corner's
    plane and symmetric about its bisector, so the chain starts and ends on the original edges
    at the same distance a from the corner (the legs keep their lines).
    """
    u_in = (corner - previous) / np.linalg.norm(corner - previous)
    u_out = (following - corner) / np.linalg.norm(following - corner)
    theta = turning_angle(u_in, u_out)
    axis = np.cross(u_in, u_out)
    bisector = u_in + u_out
    if np.linalg.norm(axis) < 1e-9 or np.linalg.norm(bisector) < 1e-9:
        raise ValueError("a fold-back corner (180°) has no bend plane and cannot be rounded")
    axis /= np.linalg.norm(axis)
    count = math.ceil(theta / alpha_max - 1e-12)
    step = theta / count
    directions = [
        u_in * math.cos(j * step) + np.cross(axis, u_in) * math.sin(j * step)
        for j in range(1, count)
    ]
    span = d_min * np.sum(directions, axis=0)
    cut = float(span @ bisector / (bisector @ bisector))
    chain = [corner - cut * u_in]
    for direction in directions:
        chain.append(chain[-1] + d_min * direction)
    return chain, cut


def round_corners(
    points: Points, alpha_max: float, d_min: float
) -> tuple[Points, list[int]]:
    """Replace every corner sharper than ``alpha_max`` by a chain of bends ≤ α_max joined by
    straights of d_min (method.md §6). Returns the new points and, per input vertex, the index
    of the output vertex where its outgoing edge begins.

    Raises FabricationError when two roundings would overlap on one edge or a corner folds back.
    """
    chains: dict[int, tuple[list[np.ndarray], float]] = {}
    numbers = [None, *bend_numbers(bend_angles(points)), None]
    for i in range(1, len(points) - 1):
        u_in = points[i] - points[i - 1]
        u_out = points[i + 1] - points[i]
        if turning_angle(u_in, u_out) > alpha_max + ANGLE_SLACK:
            try:
                chains[i] = _corner_chain(points[i - 1], points[i], points[i + 1],
                                          alpha_max, d_min)
            except ValueError as exc:
                raise FabricationError(f"bend {numbers[i]}: {exc}") from None
    lengths = edge_lengths(points)
    for e, length in enumerate(lengths):
        used = chains.get(e, ([], 0.0))[1] + chains.get(e + 1, ([], 0.0))[1]
        # A chain that ends within round-off of the edge's other end leaves no straight there: a
        # zero-length edge, whose bends read as phantoms (the merged corner) and whose clearance is NaN.
        if used > length - LENGTH_SLACK and used > 0:
            corner = e if e in chains else e + 1
            need = (f"{used * 1e3:.2f} mm of a straight that is only {length * 1e3:.2f} mm long"
                    if used > length + LENGTH_SLACK else
                    f"all {length * 1e3:.2f} mm of the straight beside it, leaving none before the next vertex")
            raise FabricationError(f"bend {numbers[corner]}: rounding needs {need}")
    rounded: list[np.ndarray] = []
    outgoing: list[int] = []
    for i, point in enumerate(points):
        if i in chains:
            rounded.extend(chains[i][0])
        else:
            rounded.append(point)
        outgoing.append(len(rounded) - 1)
    return np.array(rounded), outgoing


def bend_angles(points: Points) -> list[float]:
    """Turning angle (rad) at each interior vertex: bend k is element k − 1."""
    edges = np.diff(points, axis=0)
    return [turning_angle(edges[k - 1], edges[k]) for k in range(1, len(edges))]


def bend_numbers(angles: list[float]) -> list[int | None]:
    """Number of each vertex's bend along the wire (from 1), None for a straight vertex."""
    numbers: list[int | None] = []
    count = 0
    for angle in angles:
        count += angle >= STRAIGHT_ANGLE
        numbers.append(count if angle >= STRAIGHT_ANGLE else None)
    return numbers


def check_fabricable(
    points: Points, alpha_max: float, d_min: float, pin_radius: float = 0.0, clearance: float = 0.0
) -> None:
    """Raise FabricationError naming the first bend that breaks a limit (fabrication_problems)."""
    problems = fabrication_problems(points, alpha_max, d_min, pin_radius, clearance)
    if problems:
        raise FabricationError(problems[0][1])


def fabrication_problems(
    points: Points, alpha_max: float, d_min: float, pin_radius: float = 0.0, clearance: float = 0.0
) -> list[tuple[list[int], str]]:
    """Every broken limit: the vertices of the bends involved and a message naming the bend.

    Every bend ≤ α_max; every straight between two bends ≥ d_min (the sharp-corner length, as
    the optimiser constrains it; straight vertices such as a coil's ends are not bends); the
    end straights are not limited. With a pin radius R the straight left between the two arcs,
    ℓ − R·tan(θ₁/2) − R·tan(θ₂/2), must stay ≥ 0. With a ``clearance`` (the wire's diameter)
    no two stretches may pass closer than it (clearance.close_passes): one problem naming the
    closest pass, with the vertices of every close one.
    """
    angles = bend_angles(points)
    numbers = bend_numbers(angles)
    problems = [([k], f"bend {number}: angle {math.degrees(angle):.1f}° exceeds alpha_max "
                      f"{math.degrees(alpha_max):.1f}°")
                for k, (angle, number) in enumerate(zip(angles, numbers, strict=True), start=1)
                if angle > alpha_max + ANGLE_SLACK]
    lengths = edge_lengths(points)
    bends = [k for k, number in enumerate(numbers, start=1) if number is not None]
    for first, second in zip(bends, bends[1:], strict=False):
        length = float(lengths[first:second].sum())
        number = numbers[second - 1]
        arcs = setback(pin_radius, angles[first - 1]) + setback(pin_radius, angles[second - 1])
        if length < d_min - LENGTH_SLACK:
            problems.append(([first, second], f"bend {number}: the straight before it is {length * 1e3:.2f} mm, "
                                              f"shorter than d_min {d_min * 1e3:.2f} mm"))
        elif length - arcs < -LENGTH_SLACK:
            problems.append(([first, second], f"bend {number}: the straight before it is {length * 1e3:.2f} mm, "
                                              f"too short for the arcs of pin radius {pin_radius * 1e3:.2f} mm "
                                              f"({(length - arcs) * 1e3:.2f} mm left)"))
    return problems + _crossing_problems(points, clearance)


def _crossing_problems(points: Points, clearance: float) -> list[tuple[list[int], str]]:
    passes = close_passes(points, clearance)
    if not passes:
        return []
    _, _, distance, at_i, at_j = min(passes, key=lambda p: p[2])
    vertices = sorted({v for i, j, *_ in passes for v in (i, i + 1, j, j + 1)})
    more = f" (and {len(passes) - 1} more close pairs of edges)" if len(passes) > 1 else ""
    return [(vertices, f"the wire passes {distance * 1e3:.2f} mm from itself, {at_i * 1e3:.1f} and "
                       f"{at_j * 1e3:.1f} mm along it, closer than its diameter {clearance * 1e3:.2f} mm{more}")]
