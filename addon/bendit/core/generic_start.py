"""Stage 2's start: per slot, the generic sample that behaves most like Stage 1's soft wire.

Stage 1 says how soft the wire must be where a template goes. A straight start (h1 = h2 = 0)
is where the heights' gradient vanishes by symmetry, so Stage 2 would have to rediscover that
softness from a saddle. Instead each slot's stretch of wire, straight, of length l, with Stage
1's per-edge stiffness of one pose, is loaded exactly like a database sample (similarity.py);
the generic sample whose response is closest to it, on average over the poses, starts the slot.
"Closest" is measured only along the extra displacement Stage 1's softening causes in each load
case, cases weighted by how much they were softened: a planar template softens every direction
at once, while Stage 1 softens only what the poses need and leaves the rest at the round wire's
stiffness, which there means "no demand", not "must stay stiff". Stage 1 softens the two bending directions
apart (k_b^n bends the wire towards its material m1): the surrogate's frame is turned so that
its m1 makes the same angle with the template's height direction n0 (θ = 0) as the wire's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..fabrication.geometry import arc_lengths
from ..templates import similarity as sim
from .model_build import BuiltModel
from .rest_shape import plane_normal, reference_normal

if TYPE_CHECKING:
    from ..templates.database import Database

SOFTENING_FLOOR = 1e-3  # mean relative change below which a pose asks for no softening there
TIE = 1e-6  # relative: scores this close are equal up to the database's round-off


def slot_stiffness(built: BuiltModel, edge_stiffness: list[np.ndarray], rod: int, a: float,
                   length: float) -> np.ndarray:
    """(poses, SEGMENTS_PER_TEMPLATE, 4) Stage-1 stiffness ratios along [a, a + length] of a rod,
    sampled at the surrogate's edge midpoints."""
    edges = np.asarray(built.model.rod_edges(rod))
    cum = np.concatenate([[0.0], np.cumsum(built.model.rest_edge_length[edges])])
    n = sim.SEGMENTS_PER_TEMPLATE
    mid = a + (np.arange(n) + 0.5) * length / n
    index = edges[np.clip(np.searchsorted(cum, mid, side="right") - 1, 0, len(edges) - 1)]
    reference = built.model.default_stiffness()
    return np.stack([p[index] / reference[index] for p in edge_stiffness])


def frame_angle(built: BuiltModel, rod: int, a: float, length: float) -> float:
    """Angle about the slot's chord u from the template's n0 (θ = 0) to the wire's rest m1 at
    the slot's middle edge."""
    pts = built.rod_points[rod]
    arc = arc_lengths(pts)
    ends = [np.array([np.interp(x, arc, pts[:, k]) for k in range(3)]) for x in (a, a + length)]
    u = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
    n0 = reference_normal(u, plane_normal(pts))
    edges = np.asarray(built.model.rod_edges(rod))
    cum = np.concatenate([[0.0], np.cumsum(built.model.rest_edge_length[edges])])
    middle = edges[min(int(np.searchsorted(cum, a + 0.5 * length, side="right")) - 1, len(edges) - 1)]
    m1 = np.asarray(built.model.rest_state().ref_d1)[middle]
    return float(np.arctan2(m1.dot(np.cross(u, n0)), m1.dot(n0)))


def surrogate_response(ratio: np.ndarray, length: float, material: dict[str, Any], turn: float) -> np.ndarray:
    """(20, 3) response of a straight wire of length l with per-edge stiffness ratios (n, 4), its
    material m1 turned by ``turn`` from +y (the database's height direction) about x."""
    straight = np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]])
    mat = sim.rod_material(material)
    b, _ = sim.end_response(straight, length, mat, "B", stiffness_ratio=ratio, frame_turn=turn)
    a, _ = sim.end_response(straight, length, mat, "A", stiffness_ratio=ratio, frame_turn=turn)
    return np.vstack([b, a])


def softening(surrogate: np.ndarray, round_wire: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per case: the direction of the extra end displacement Stage 1's softening causes, and its
    size relative to the surrogate's displacement (the case's weight)."""
    change = surrogate - round_wire
    size = np.linalg.norm(change, axis=-1)
    direction = change / np.maximum(size, 1e-300)[:, None]
    return direction, size / np.maximum(np.linalg.norm(surrogate, axis=-1), 1e-300)


def weighted_scores(surrogate: np.ndarray, direction: np.ndarray, weights: np.ndarray,
                    generic: np.ndarray) -> np.ndarray:
    """(nG,) how far each generic response misses the surrogate along the softened directions
    (relative, RMS over cases weighted by how much each was softened)."""
    miss = np.einsum("gjk,jk->gj", generic - surrogate, direction) ** 2
    den = np.maximum(np.sum(surrogate**2, axis=-1), 1e-300)
    return np.sqrt((miss / den) @ weights / weights.sum())


def generic_starts(built: BuiltModel, edge_stiffness: list[np.ndarray], slots: list[tuple[int, float]],
                   db: Database) -> list[list[dict[str, float]]]:
    """Per slot (rod, arc start): the database's generic samples closest to the surrogates, all
    that tie with the best (empty where Stage 1 softened nothing measurable). Ties are real: a
    straight surrogate loaded alike at both ends cannot tell a template from its mirror image,
    and which of the two the round-off of the scores picks must not decide the design
    (template_stages._generic_start tells them apart in the wire)."""
    spec = built.spec
    length = spec["machine"]["template_length"]
    starts: list[list[dict[str, float]]] = []
    for rod, a in slots:
        ratios = slot_stiffness(built, edge_stiffness, rod, a, length)
        turn = frame_angle(built, rod, a, length)
        round_wire = surrogate_response(np.ones_like(ratios[0]), length, spec["material"], turn)
        scores, total = np.zeros(len(db.generic_params)), 0.0
        for r in np.unique(ratios, axis=0):  # shared Stage-1 stiffness: one surrogate for all poses
            surrogate = surrogate_response(r, length, spec["material"], turn)
            direction, w = softening(surrogate, round_wire)
            if w.sum() > SOFTENING_FLOOR * len(w):
                scores += weighted_scores(surrogate, direction, w, db.generic_response)
                total += 1
        tied = np.flatnonzero(scores <= scores.min() * (1 + TIE)) if total else []
        starts.append([dict(zip(db.generic_names, map(float, db.generic_params[i]), strict=True)) for i in tied])
    return starts
