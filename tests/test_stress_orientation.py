"""Stress readings do not depend on the direction a joint is written in: a stencil that runs an
edge backwards sees its frame as (m1, -m2, -t), which a clamp's wall, extrapolating two
stencils' readings of one edge, must undo (a joint written (2, end) -> (1, start) had read the
wall of a clamp two nodes past it 14 % low)."""

from __future__ import annotations

import numpy as np
import pytest
from bendit import _native

MATERIAL = dict(youngs_modulus=209e9, shear_modulus=80e9, yield_strength=1.6e9, density=7850, radius=5e-4)
A = np.array([[0, 0, 0], [.004, 0, 0], [.008, 0, 0], [.008, .004, 0], [.008, .008, .002], [.004, .010, .004]])
B = np.array([[.004, .010, .004], [.000, .012, .001], [-.003, .012, .006]])


def third_piece(corner: bool) -> np.ndarray:
    """From B's end: turning at the joint (a corner) or running on straight from B."""
    if corner:
        return np.array([[-.003, .012, .006], [-.006, .010, .009], [-.008, .013, .010]])
    d = B[2] - B[1]
    return np.array([B[2], B[2] + d, B[2] + 2 * d + [0, 0.0005, 0]])


def stress_ratios(rods: list[np.ndarray], joints: list[tuple], supports: list[tuple]) -> tuple[object, np.ndarray]:
    model = _native.Model(MATERIAL, rods, joints, supports, [])
    params = model.default_params()
    forces = np.zeros((model.num_nodes, 3))
    forces[model.rod_nodes(1)[1]] = [0, 0, -0.5]
    forces[model.rod_nodes(0)[3]] = [0.2, 0, 0.3]
    params.node_forces = forces
    state = model.rest_state().copy()
    assert _native.StaticSolver(model).solve(params, state, 200, 1e-11).converged
    return model, _native.node_stress_ratio(model, state, params)


@pytest.mark.parametrize("corner", [False, True], ids=["straight", "corner"])
def test_a_clamps_wall_reads_the_same_whichever_way_a_joint_is_written(corner):
    c = third_piece(corner)
    walls = []
    for second_joint in [(1, True, 2, False), (2, False, 1, True)]:
        joints = [(0, True, 1, False), second_joint]
        model, ratio = stress_ratios([A, B, c], joints, [(0, 0, "clamp"), (2, 2, "clamp")])
        walls.append(ratio[model.rod_nodes(2)[2]])
    joined = np.vstack([B, c[1:]])
    model, ratio = stress_ratios([A, joined], [(0, True, 1, False)], [(0, 0, "clamp"), (1, 4, "clamp")])
    one_rod = ratio[model.rod_nodes(1)[4]]
    assert walls[0] == pytest.approx(one_rod, rel=1e-9)
    assert walls[1] == pytest.approx(one_rod, rel=1e-9)
