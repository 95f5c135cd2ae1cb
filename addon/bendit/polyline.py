"""Arc-length geometry on polylines given as lists of 3-vectors (plain Python: the spec's
validation and the Blender layer use it without numpy)."""

from __future__ import annotations

import math
from collections.abc import Sequence

Point = Sequence[float]


def _dist(a: Point, b: Point) -> float:
    return math.dist(a, b)


def turning_angle(a: Point, b: Point, c: Point) -> float:
    """The angle (rad) the polyline a -> b -> c turns by at b, from the unit edge directions as
    native/rod/resample.cpp computes it; 0 beside an edge of no length."""
    ab, bc = _dist(a, b), _dist(b, c)
    if not (ab > 0 and bc > 0):
        return 0.0
    u = [(q - p) / ab for p, q in zip(a, b, strict=True)]
    v = [(q - p) / bc for p, q in zip(b, c, strict=True)]
    cross = math.hypot(u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    return math.atan2(cross, sum(x * y for x, y in zip(u, v, strict=True)))


def cumulative_lengths(points: Sequence[Point]) -> list[float]:
    lengths = [0.0]
    for a, b in zip(points, points[1:], strict=False):
        lengths.append(lengths[-1] + _dist(a, b))
    return lengths


def nearest_fraction(points: Sequence[Point], p: Point) -> tuple[float, float]:
    """``(s, distance)`` of the point of the polyline closest to ``p``."""
    lengths = cumulative_lengths(points)
    best = (0.0, math.inf)
    for i, (a, b) in enumerate(zip(points, points[1:], strict=False)):
        ab = [bj - aj for aj, bj in zip(a, b, strict=True)]
        seg2 = sum(c * c for c in ab)
        t = 0.0
        if seg2 > 0.0:
            dot = sum((pj - aj) * c for pj, aj, c in zip(p, a, ab, strict=True))
            t = min(1.0, max(0.0, dot / seg2))
        q = [aj + t * c for aj, c in zip(a, ab, strict=True)]
        d = _dist(p, q)
        if d < best[1]:
            best = ((lengths[i] + t * (lengths[i + 1] - lengths[i])) / lengths[-1], d)
    return best


def point_at_fraction(points: Sequence[Point], s: float) -> list[float]:
    """The point at arc-length fraction ``s`` (clamped to [0, 1]) of the polyline."""
    lengths = cumulative_lengths(points)
    target = min(max(s, 0.0), 1.0) * lengths[-1]
    k = 0
    while k < len(points) - 2 and lengths[k + 1] < target:
        k += 1
    span = lengths[k + 1] - lengths[k]
    t = min((target - lengths[k]) / span, 1.0) if span > 0.0 else 0.0
    return [aj + t * (bj - aj) for aj, bj in zip(points[k], points[k + 1], strict=True)]


def resample(points: Sequence[Point], n: int) -> list[list[float]]:
    """``n`` points equally spaced by arc length, including both ends."""
    lengths = cumulative_lengths(points)
    total = lengths[-1]
    out: list[list[float]] = []
    seg = 0
    for k in range(n):
        target = total * k / (n - 1) if n > 1 else 0.0
        while seg < len(points) - 2 and lengths[seg + 1] < target:
            seg += 1
        span = lengths[seg + 1] - lengths[seg]
        t = 0.0 if span == 0.0 else (target - lengths[seg]) / span
        a, b = points[seg], points[seg + 1]
        out.append([aj + t * (bj - aj) for aj, bj in zip(a, b, strict=True)])
    return out
