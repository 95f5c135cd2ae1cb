"""Hand-built result documents (spec-v1 shape) for the fabrication tests."""

from __future__ import annotations

import math

import numpy as np


def sampled(corners: list[list[float]], spacing: float = 0.002) -> list[list[float]]:
    """The corner polyline resampled every ``spacing`` m, as the simulator's nodes would be."""
    corners_array = np.asarray(corners, dtype=float)
    points = [corners_array[0]]
    for a, b in zip(corners_array[:-1], corners_array[1:], strict=True):
        count = max(1, math.ceil(np.linalg.norm(b - a) / spacing))
        points += [a + (b - a) * k / count for k in range(1, count + 1)]
    return np.array(points).tolist()


def result_with(rods: list[dict], machine: dict | None = None, radius: float = 0.0005) -> dict:
    spec = {"bendit_spec": 1,
            "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8.0e10,
                         "yield_strength": 1.6e9, "density": 7850, "radius": radius},
            "machine": machine or {"d_min": 0.007, "alpha_max_deg": 120.0},
            "rods": [{"name": rod["name"], "points": rod["rest_points"]} for rod in rods]}
    return {"bendit_result": 1, "status": "converged", "rods": rods, "spec": spec}


ZIGZAG = [[0, 0, 0], [0.02, 0, 0], [0.03, 0.015, 0], [0.045, -0.01, 0], [0.07, 0, 0]]
SPATIAL = [[0, 0, 0], [0.02, 0, 0], [0.03, 0.012, 0.004], [0.03, 0.02, 0.02],
           [0.045, 0.03, 0.015], [0.05, 0.05, 0.02]]
