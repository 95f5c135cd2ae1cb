"""Retrieval of fabricable matches for a generic template instance (method.md §5).

The generic instance's (w, h1, h2) (θ set to 0) is compared with the database's generic
samples by Euclidean distance in parameters normalised to [0, 1] by TG's bounds; with the K
nearest at distances d_k, s(p_G, p_I) ≈ Σ_k w_k s(p_G^k, p_I), w_k = (Σ_j d_j − d_k) /
((K − 1) Σ_j d_j). The fabricable samples are sorted by this estimate (ascending) and the L
best returned, each with the generic's optimised θ added to its own rotation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .database import Database

K_NEAREST = 2
L_BEST = 6


@dataclass(frozen=True)
class Match:
    type: str
    values: dict[str, float]
    theta: float  # radians, in (−π, π]
    score: float  # estimated s(p_G, p_I), a fraction (0.025 = 2.5 %)


def interpolation_weights(distances: np.ndarray) -> np.ndarray:
    """w_k = (Σ d − d_k) / ((K − 1) Σ d); they sum to 1. An exact hit (a zero distance) takes all
    the weight; K = 1 gives weight 1."""
    d = np.asarray(distances, float)
    if len(d) == 1:
        return np.ones(1)
    total = d.sum()
    if total <= 0 or np.any(d == 0):
        w = (d == 0).astype(float)
        return w / w.sum()
    return (total - d) / ((len(d) - 1) * total)


def normalised_generic(db: Database, values: dict[str, float]) -> np.ndarray:
    lo = np.array([db.generic_bounds[n][0] for n in db.generic_names])
    hi = np.array([db.generic_bounds[n][1] for n in db.generic_names])
    x = np.array([float(values[n]) for n in db.generic_names])
    return (x - lo) / np.where(hi > lo, hi - lo, 1.0)


def estimated_scores(db: Database, generic_values: dict[str, float], K: int = K_NEAREST,
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(estimated score per fabricable sample, indices of the K nearest generic samples, weights)."""
    x = normalised_generic(db, generic_values)
    lo = np.array([db.generic_bounds[n][0] for n in db.generic_names])
    hi = np.array([db.generic_bounds[n][1] for n in db.generic_names])
    samples = (db.generic_params - lo) / np.where(hi > lo, hi - lo, 1.0)
    d = np.linalg.norm(samples - x, axis=1)
    nearest = np.argsort(d, kind="stable")[:K]
    w = interpolation_weights(d[nearest])
    est = (w[:, None] * db.scores[nearest].astype(np.float64)).sum(axis=0)
    return est, nearest, w


def wrap_angle(theta: float) -> float:
    """Into (−π, π]."""
    t = math.remainder(theta, 2 * math.pi)
    return math.pi if t == -math.pi else t


def best_matches(db: Database, generic_values: dict[str, float], L: int = L_BEST, K: int = K_NEAREST,
                 types: list[str] | None = None, distinct_types: bool = False) -> list[Match]:
    """The L best fabricable matches, sorted ascending by estimated score.

    ``generic_values`` holds w, h1, h2 and optionally theta (the optimised rotation, added to
    each match's sample rotation). ``types`` restricts the candidates (e.g. a slot the spec pins
    to a type); ``distinct_types`` keeps only the best instance of each type.
    """
    est, _, _ = estimated_scores(db, generic_values, K)
    theta_g = float(generic_values.get("theta", 0.0))
    out: list[Match] = []
    seen: set[str] = set()
    for i in np.argsort(est, kind="stable"):
        name, values, theta = db.fabricable[i]
        if types is not None and name not in types:
            continue
        if distinct_types and name in seen:
            continue
        seen.add(name)
        rotation = wrap_angle(theta + theta_g) if values else 0.0  # T0 (no parameters) has no rotation
        out.append(Match(name, dict(values), rotation, float(est[i])))
        if len(out) == L:
            break
    return out
