"""An ideal bender: rebuilds a polyline from LRA rows by the spec-v1 reconstruction rule."""

from __future__ import annotations

import csv
import io
import math

import numpy as np


def _rotate(vector: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Right-hand rotation of ``vector`` about unit ``axis`` (Rodrigues)."""
    return (vector * math.cos(angle) + np.cross(axis, vector) * math.sin(angle)
            + axis * (axis @ vector) * (1 - math.cos(angle)))


def read_rows(text: str, length: str = "length_mm", rotation: str = "rotation_deg",
              angle: str = "angle_deg") -> list[tuple[float, float, float, str]]:
    return [(float(r[length]), float(r[rotation]), float(r[angle]), r["kind"])
            for r in csv.DictReader(io.StringIO(text))]


def rebuild(rows: list[tuple[float, float, float, str]]) -> np.ndarray:
    """Polyline (m) of the rows; ``coil`` rows (extra wire wound by hand) are skipped."""
    u = np.array([1.0, 0.0, 0.0])
    n = np.array([0.0, 0.0, 1.0])
    points = [np.zeros(3)]
    for length_mm, rotation_deg, angle_deg, kind in rows:
        if kind == "coil":
            continue
        points.append(points[-1] + length_mm * 1e-3 * u)
        n = _rotate(n, u, math.radians(rotation_deg))
        u = _rotate(u, n, math.radians(angle_deg))
    return np.array(points)


def kabsch_rms_max(a: np.ndarray, b: np.ndarray) -> float:
    """Largest point distance between ``a`` and ``b`` after the best rigid alignment."""
    ca, cb = a - a.mean(axis=0), b - b.mean(axis=0)
    u, _, vt = np.linalg.svd(ca.T @ cb)
    d = np.sign(np.linalg.det(u @ vt))
    rotation = u @ np.diag([1.0, 1.0, d]) @ vt
    return float(np.linalg.norm(ca @ rotation - cb, axis=1).max())
