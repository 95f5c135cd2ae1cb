"""Where a bent wire comes closer to itself than its diameter: two stretches through one
another cannot be bent (a template's own check sees only itself, with straight wire either
side: an arch's twin trapezoid and polygon in series had crossed, "fabricable")."""

from __future__ import annotations

import numpy as np

from .geometry import Points, edge_lengths

# Stretches closer than this many clearances along the wire are one bend's two sides, not a
# crossing (a gentle curve's edges two apart are about their length from each other).
NEIGHBOURHOOD = 2.0


def close_passes(points: Points, clearance: float) -> list[tuple[int, int, float, float, float]]:
    """(edge i, edge j, distance, arc at i, arc at j) for each pair of edges closer than
    ``clearance`` whose closest points lie more than NEIGHBOURHOOD clearances apart along it."""
    p = np.asarray(points, float)
    if clearance <= 0 or len(p) < 4:
        return []
    starts, steps = p[:-1], np.diff(p, axis=0)
    arcs = np.concatenate([[0.0], np.cumsum(edge_lengths(p))])
    found = []
    for i in range(len(steps) - 2):
        rest = slice(i + 2, len(steps))
        s, t, distance = _closest(starts[i], steps[i], starts[rest], steps[rest])
        at_i = arcs[i] + s * (arcs[i + 1] - arcs[i])
        at_j = arcs[rest] + t * np.diff(arcs)[rest]
        close = (distance < clearance) & (at_j - at_i > NEIGHBOURHOOD * clearance)
        found += [(i, i + 2 + int(k), float(distance[k]), float(at_i[k]), float(at_j[k]))
                  for k in np.flatnonzero(close)]
    return found


def _closest(a: np.ndarray, u: np.ndarray, b: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
    """Closest points of segment a + s u against each b + t v (s, t in [0, 1]; Ericson,
    Real-Time Collision Detection 5.1.9): s, t and the distance, per row of b."""
    r = a - b
    uu, vv = float(u @ u), np.maximum(np.einsum("ij,ij->i", v, v), 1e-300)
    uv, ur, vr = v @ u, r @ u, np.einsum("ij,ij->i", v, r)
    denominator = uu * vv - uv**2
    parallel = denominator <= 1e-12 * uu * vv
    s = np.where(parallel, 0.0, np.clip((uv * vr - ur * vv) / np.where(parallel, 1.0, denominator), 0, 1))
    t = (uv * s + vr) / vv
    s = np.where(t < 0, np.clip(-ur / uu, 0, 1), np.where(t > 1, np.clip((uv - ur) / uu, 0, 1), s))
    t = np.clip(t, 0, 1)
    gap = (a + s[:, None] * u) - (b + t[:, None] * v)
    return s, t, np.linalg.norm(gap, axis=1)
