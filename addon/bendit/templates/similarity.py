"""Similarity of a fabricable template instance to a generic one (method.md §5).

Each template instance is simulated as a short rod: one end clamped (the clamp holds the end
node and a stub edge of length l/20 along the wire axis, i.e. the neighbouring straight wire),
the other end loaded by a force; the 20 load cases are the 10 forces of ``LOAD_DIRECTIONS``
(magnitude ``load_magnitude``) applied at end B with end A clamped, then at end A with end B
clamped. The response of an instance is its (20, 3) array of loaded-end displacements, and

    s(p_G, p_I) = sqrt( (1/20) Σ_j ‖d_G,j − d_I,j‖² / ‖d_G,j‖² )

(``similarity_score``), asymmetric by design: the generic displacement normalises each case.

Force magnitude: F = LOAD_DEFLECTION · 3 E I / l², the force whose *linear* tip deflection on a
straight cantilever of length l is 15 % of l (geometrically nonlinear on compliant templates:
a tall generic spike deflects by several l). For r = 0.5 mm, l = 20 mm: F ≈ 11.5 N.

Symmetries used to save solves (exact for an isotropic round wire with a twist-free rest shape):
R (rotation by π about the wire axis) maps a shape's response to its rotated copy's
(θ = π samples and TG (w, −h1, −h2) come free); P (mirror x → l − x, ends swapped) gives end A
of a shape from end B of its mirror (TG's grid is closed under it); Z (mirror z → −z) halves the
out-of-plane cases of planar shapes. ``LOAD_DIRECTIONS`` is closed under all three.
"""

# ruff: noqa: E741  (l is the paper's template length, method.md §4)

from __future__ import annotations

import math
from typing import Any

import numpy as np

# Transverse forces at 36° steps around the wire axis: ±y in the template plane, the other eight
# out of it (closed under R, P and Z). Axial components are left out: on a near-straight generic
# instance they barely move the end, and the per-case normalisation would let them dominate.
_ANGLES = np.arange(10) * (2 * math.pi / 10)
LOAD_DIRECTIONS = np.round(np.c_[np.zeros(10), np.cos(_ANGLES), np.sin(_ANGLES)], 15) + 0.0
NUM_LOADS = 2 * len(LOAD_DIRECTIONS)  # |F| = 20
LOAD_DEFLECTION = 0.15
SEGMENTS_PER_TEMPLATE = 20  # rod resolution: edges of at most l/20
SOLVER_TOLERANCE = 1e-8
SOLVER_ITERATIONS = 200
# Cold solves under the full load: wherever the exact Hessian is indefinite (a threshold of 0 on
# the residual: always), step on its convex part, and turn the edges in the line search
# (SolveOptions). Same equilibria to 1e-8 as shifted, straight steps; together a third of the time.
CONVEX_BEYOND_RESIDUAL = 0.0
TURN_EDGES = True
# Only the displacement is read, so the stability check's extra factorisation is skipped.
CHECK_STABILITY = False

R_MAT = np.diag([1.0, -1.0, -1.0])
P_MAT = np.diag([-1.0, 1.0, 1.0])
Z_MAT = np.diag([1.0, 1.0, -1.0])


def _permutation(mat: np.ndarray) -> np.ndarray:
    mapped = LOAD_DIRECTIONS @ mat.T
    perm = np.array([int(np.argmin(np.linalg.norm(LOAD_DIRECTIONS - f, axis=1))) for f in mapped])
    assert np.allclose(LOAD_DIRECTIONS[perm], mapped), "load set must be closed under the symmetry"
    return perm


PERM_R, PERM_P, PERM_Z = _permutation(R_MAT), _permutation(P_MAT), _permutation(Z_MAT)
# Cases a planar shape needs solved; the others follow by Z.
PLANAR_SOLVED = np.array([j for j in range(len(LOAD_DIRECTIONS)) if PERM_Z[j] >= j])


def rod_material(material: dict[str, Any]) -> dict[str, float]:
    """The material as the native Model takes it, with the spec's defaults."""
    return {"youngs_modulus": float(material["youngs_modulus"]), "shear_modulus": float(material["shear_modulus"]),
            "yield_strength": float(material.get("yield_strength", 1.6e9)),
            "density": float(material.get("density", 7850.0)), "radius": float(material["radius"])}


def load_magnitude(material: dict[str, float], l: float) -> float:
    r = float(material["radius"])
    ei = float(material["youngs_modulus"]) * math.pi * r**4 / 4
    return LOAD_DEFLECTION * 3 * ei / l**2


def rod_points(polyline: np.ndarray, l: float) -> np.ndarray:
    """Subdivide every segment into equal edges of at most l/SEGMENTS_PER_TEMPLATE, keeping the
    vertices exactly (zero-length segments dropped)."""
    h = l / SEGMENTS_PER_TEMPLATE
    pts = [polyline[0]]
    for a, b in zip(polyline[:-1], polyline[1:], strict=True):
        length = float(np.linalg.norm(b - a))
        if length < 1e-12 * l:
            continue
        k = max(1, math.ceil(length / h - 1e-9))
        pts.extend(a + (b - a) * (j / k) for j in range(1, k + 1))
    return np.array(pts)


def apply(mat: np.ndarray, perm: np.ndarray, response: np.ndarray) -> np.ndarray:
    """Response of the transformed shape, d'(f_j) = M d(M f_j), for (…, 10, 3) or (…, 20, 3)."""
    r = np.asarray(response)
    if r.shape[-2] == NUM_LOADS:
        half = len(LOAD_DIRECTIONS)
        return np.concatenate([apply(mat, perm, r[..., :half, :]), apply(mat, perm, r[..., half:, :])], axis=-2)
    return r[..., perm, :] @ mat.T


def end_response(polyline: np.ndarray, l: float, material: dict[str, Any], end: str,
                 planar: bool | None = None, stiffness_ratio: np.ndarray | None = None,
                 frame_turn: float = 0.0) -> tuple[np.ndarray, int]:
    """(10, 3) displacements of the loaded end and the number of unconverged solves.

    ``end`` "B": clamp at (0, 0, 0) (stub towards −x), load at the last point; "A": clamp at the
    last point (stub towards +x), load at the first. ``polyline`` is the simulation polyline.
    ``stiffness_ratio``: optional (edges of rod_points(polyline), 4) factors on the round wire's
    [k_s, k_b, k_b, k_t], in polyline order (the stub keeps the round wire's).
    ``frame_turn``: the response of the rod with its material frame turned by this angle about
    the x axis (exact for a straight rod, whose geometry that turn leaves alone): loads turned
    back, displacements forward.
    """
    from .. import _native

    pts = rod_points(np.asarray(polyline, float), l)
    if end == "A":
        pts = pts[::-1]
    axis = np.array([-1.0, 0.0, 0.0]) if end == "B" else np.array([1.0, 0.0, 0.0])
    stub = pts[0] + axis * (l / SEGMENTS_PER_TEMPLATE)
    rod = np.vstack([stub, pts])
    model = _native.Model(material, [rod], [], [(0, 0, "clamp")], [])
    solver = _native.StaticSolver(model)
    n = model.num_nodes
    if planar is None:
        planar = bool(np.abs(np.asarray(polyline)[:, 2]).max() < 1e-12 * l)
    planar = planar and frame_turn == 0.0  # a turned frame breaks the mirror z -> -z
    cases = PLANAR_SOLVED if planar else np.arange(len(LOAD_DIRECTIONS))
    out = np.full((len(LOAD_DIRECTIONS), 3), np.nan)
    failures = 0
    magnitude = load_magnitude(material, l)
    stiffness = model.default_stiffness()
    if stiffness_ratio is not None:
        ratio = np.asarray(stiffness_ratio, float)
        if ratio.shape != (len(pts) - 1, 4):
            raise ValueError(f"stiffness_ratio: expected {(len(pts) - 1, 4)}, got {ratio.shape}")
        stiffness[1:] *= ratio[::-1] if end == "A" else ratio
    cos_t, sin_t = math.cos(frame_turn), math.sin(frame_turn)
    turn = np.array([[1.0, 0.0, 0.0], [0.0, cos_t, -sin_t], [0.0, sin_t, cos_t]])
    for j in cases:
        params = model.default_params()
        params.edge_stiffness = stiffness
        forces = np.zeros((n, 3))
        forces[-1] = magnitude * (turn.T @ LOAD_DIRECTIONS[j])
        params.node_forces = forces
        state = model.rest_state()
        report = solver.solve(params, state, SOLVER_ITERATIONS, SOLVER_TOLERANCE,
                              convex_beyond_residual=CONVEX_BEYOND_RESIDUAL, turn_edges=TURN_EDGES,
                              check_stability=CHECK_STABILITY)
        failures += not report.converged
        out[j] = turn @ (state.positions(n)[-1] - rod[-1])
    if planar:
        for j in range(len(LOAD_DIRECTIONS)):
            if PERM_Z[j] < j:
                out[j] = Z_MAT @ out[PERM_Z[j]]
    return out, failures


def template_response(polyline: np.ndarray, l: float, material: dict[str, Any]) -> np.ndarray:
    """(20, 3): cases 0–9 clamp A and load B, cases 10–19 clamp B and load A."""
    b, _ = end_response(polyline, l, material, "B")
    a, _ = end_response(polyline, l, material, "A")
    return np.vstack([b, a])


def similarity_score(generic_response: np.ndarray, fabricable_response: np.ndarray) -> np.ndarray | float:
    """s(p_G, p_I) for (…, 20, 3) responses (broadcasting); 0 means identical behaviour."""
    g = np.asarray(generic_response, float)
    f = np.asarray(fabricable_response, float)
    num = np.sum((g - f) ** 2, axis=-1)
    den = np.maximum(np.sum(g**2, axis=-1), 1e-300)
    return np.sqrt(np.mean(num / den, axis=-1))


def score_matrix(generic: np.ndarray, fabricable: np.ndarray) -> np.ndarray:
    """All pairwise scores: (nG, 20, 3) × (nI, 20, 3) -> (nG, nI) float32.

    Expanded as ‖d_G − d_I‖² = ‖d_G‖² − 2 d_G·d_I + ‖d_I‖² per case, so the sums over cases
    are two matrix products (absolute round-off ~1e-8 on a score, below float32's resolution).
    """
    g = np.asarray(generic, np.float64)
    f = np.asarray(fabricable, np.float64)
    inv = 1.0 / np.maximum(np.sum(g**2, axis=-1), 1e-300)  # (nG, cases)
    cases = g.shape[1]
    mean_sq = (np.sum(g**2, axis=-1) * inv).sum(axis=1)[:, None]
    cross = (g * inv[..., None]).reshape(len(g), -1) @ f.reshape(len(f), -1).T
    f_sq = inv @ np.sum(f**2, axis=-1).T
    return np.sqrt(np.maximum(mean_sq - 2 * cross + f_sq, 0.0) / cases).astype(np.float32)
