"""Small polyline helpers shared by the fabrication modules (points are (n, 3) arrays in m)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..spec.schema import MAX_COORDINATE_M

Points = NDArray[np.float64]

# A piece counts as planar when every point lies within this distance of its best-fit plane.
PLANAR_TOLERANCE = 1e-5  # m


def as_points(points: object) -> Points:
    if isinstance(points, list):  # name the point numpy would only call inhomogeneous
        for i, point in enumerate(points):
            numbers = isinstance(point, list) and all(
                isinstance(c, int | float) and not isinstance(c, bool) for c in point)
            if not (numbers and len(point) == 3):
                raise ValueError(f"point {i} is not 3 numbers ({point!r})")
            if any(isinstance(c, int) and abs(c) > MAX_COORDINATE_M for c in point):
                raise ValueError(f"point {i} is beyond ±{MAX_COORDINATE_M:g} m of the origin")
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or len(array) < 2:
        raise ValueError("a polyline needs at least 2 points of 3 coordinates")
    bad = np.flatnonzero(~np.isfinite(array).all(axis=1))
    if bad.size:
        raise ValueError(f"point {bad[0]} is not finite ({array[bad[0]].tolist()})")
    far = np.flatnonzero(np.abs(array).max(axis=1) > MAX_COORDINATE_M)
    if far.size:  # as a spec's: lengths of points beyond it overflow
        raise ValueError(f"point {far[0]} is beyond ±{MAX_COORDINATE_M:g} m of the origin")
    return array


def edge_lengths(points: Points) -> NDArray[np.float64]:
    return np.linalg.norm(np.diff(points, axis=0), axis=1)


def arc_lengths(points: Points) -> NDArray[np.float64]:
    """Arc length from the first point to each point."""
    return np.concatenate([[0.0], np.cumsum(edge_lengths(points))])


def turning_angle(u: NDArray[np.float64], v: NDArray[np.float64]) -> float:
    """Angle between two directions, atan2 form: accurate near 0 and near pi."""
    return float(np.arctan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v)))


def point_at_fraction(points: Points, s: float) -> NDArray[np.float64]:
    """The point at arc-length fraction ``s`` (0 first point, 1 last) of the polyline."""
    cumulative = arc_lengths(points)
    target = np.clip(s, 0.0, 1.0) * cumulative[-1]
    return np.array([np.interp(target, cumulative, points[:, k]) for k in range(3)])


def arc_fractions(points: Points) -> NDArray[np.float64]:
    cumulative = arc_lengths(points)
    return cumulative / cumulative[-1]


def plane_basis(points: Points) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Best-fit plane: (in-plane axes e1, e2 as a (2, 3) array, unit normal, max distance).

    e1 follows the largest spread of the points; a straight piece gets an arbitrary normal.
    """
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=True)
    normal = vt[2]
    deviation = float(np.abs(centred @ normal).max())
    return vt[:2], normal, deviation


def is_planar(points: Points, tolerance: float = PLANAR_TOLERANCE) -> bool:
    return plane_basis(points)[2] <= tolerance
