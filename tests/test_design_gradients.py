"""Adjoint gradients of the design objective and the yield constraint against central
finite differences, for every kind of design variable (stiffness, tensions, anchors)."""

from __future__ import annotations

import numpy as np
import pytest
from bendit import _native
from bendit.core.design_setup import design_poses, design_settings
from bendit.core.model_build import build_model
from bendit.spec import normalize_spec
from design_cases import central_difference, variant


def problem_for(spec, stiffness: bool, shared: bool | None = None):
    built = build_model(normalize_spec(spec))
    settings = design_settings(built, stiffness)
    settings.set_solver(200, 1e-13)
    if shared is not None:
        settings.shared_stiffness = shared
    return _native.DesignProblem(built.model, design_poses(built), settings)


def interior_point(problem, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    z = problem.initial_point()
    # Away from the bounds, with a softened random stiffness pattern.
    return np.clip(z + rng.uniform(-0.25, 0.05, z.size), 0.2, 0.9)


CASES = [
    pytest.param(dict(), id="cable"),
    pytest.param(dict(gravity=True), id="cable+gravity"),
    pytest.param(dict(joint=True), id="cable+joint"),
    pytest.param(dict(joint=True, junction=True), id="cable+junction"),
    pytest.param(dict(cables=False, gravity=True), id="no-cable+gravity"),
]


@pytest.mark.parametrize("options", CASES)
@pytest.mark.parametrize("shared", [True, False], ids=["shared", "per-pose"])
def test_adjoint_gradients_match_finite_differences(options, shared):
    problem = problem_for(variant(**options), stiffness=True, shared=shared)
    z = interior_point(problem, 3)
    base = problem.evaluate(z)
    assert base.ok
    rng = np.random.default_rng(1)
    n = problem.num_variables
    # Every tension and anchor variable, and a sample of stiffness variables.
    picks = sorted(set(range(n - 10, n)) | set(rng.choice(n - 10, 12, replace=False).tolist()))
    checked = 0
    for i in picks:
        # The equilibria's round-off (~1e-13 relative) puts noise of ~1e-8/h in the differences;
        # at h = 1e-4 it stays below the truncation error (relative ~1e-7 here).
        h = 1e-4
        fd_obj, fd_con = central_difference(problem, z, i, h)
        g = base.objective_gradient[i]
        # Newton stops within ~1e-11 of the objective (its round-off stall test), which the
        # difference quotient turns into noise of 1e-11 |f| / h.
        noise = max(1e-9 * np.abs(base.objective_gradient).max(), 1e-11 * abs(base.objective) / h)
        if abs(g) > 1e-8 * np.abs(base.objective_gradient).max():
            assert abs(fd_obj - g) <= 1e-5 * abs(g) + noise, (i, fd_obj, g)
            checked += 1
        gc = base.constraint_gradients[:, i]
        scale = np.abs(base.constraint_gradients).max()
        # Entries below 1e-6 of the largest are at the finite differences' noise floor.
        np.testing.assert_allclose(fd_con, gc, rtol=1e-5, atol=1e-6 * scale)
    assert checked >= 8


def test_shared_stiffness_is_one_block_for_every_pose():
    per_pose = problem_for(variant(), stiffness=True, shared=False)
    shared = problem_for(variant(), stiffness=True, shared=True)
    z = interior_point(shared, 5)
    params = shared.pose_params(z)
    assert len(params) == 2
    np.testing.assert_array_equal(params[0].edge_stiffness, params[1].edge_stiffness)
    assert per_pose.num_variables - shared.num_variables == 4 * (len(params[0].edge_stiffness))


def test_a_marker_on_a_chord_has_the_blended_position_and_an_adjoint_gradient():
    # Each marker as a blend of its node and the node 3 back (as a marker inside a template is
    # of the template's end nodes): the objective uses the blend, its gradient agrees.
    built = build_model(normalize_spec(variant()))
    settings = design_settings(built, True)
    settings.set_solver(200, 1e-13)
    poses = design_poses(built)
    for pose in poses:
        pose.marker_partners = [n - 3 for n in pose.marker_nodes]
        pose.marker_weights = [0.3] * len(pose.marker_nodes)
    problem = _native.DesignProblem(built.model, poses, settings)
    z = interior_point(problem, 5)
    base = problem.evaluate(z)
    assert base.ok
    positions = base.states[0].positions(built.model.num_nodes)
    blend = 0.7 * positions[poses[0].marker_nodes] + 0.3 * positions[poses[0].marker_partners]
    target = 0.5 * np.sum((blend - poses[0].targets) ** 2)
    alone = 0.5 * np.sum((positions[poses[0].marker_nodes] - poses[0].targets) ** 2)
    assert np.max(np.linalg.norm(blend - poses[0].targets, axis=1)) == pytest.approx(base.error_max[0], rel=1e-9)
    assert abs(target - alone) > 1e-3 * alone  # the blend is not the node alone
    n = problem.num_variables
    for i in range(n - 5, n):  # tensions and anchors
        fd_obj, _ = central_difference(problem, z, i, 1e-4)
        g = base.objective_gradient[i]
        assert abs(fd_obj - g) <= 1e-5 * abs(g) + 1e-9 * np.abs(base.objective_gradient).max(), (i, fd_obj, g)


def test_marker_partners_must_match_the_markers():
    built = build_model(normalize_spec(variant()))
    poses = design_poses(built)
    poses[0].marker_partners = [1]
    poses[0].marker_weights = [0.5]
    with pytest.raises(ValueError, match="marker_partners and marker_weights need one entry per marker"):
        _native.DesignProblem(built.model, poses, design_settings(built, False))
