"""The design optimiser's stop when equilibria keep failing: it returns the best point so far
instead of paying a failed Newton solve (with load stepping) for every remaining evaluation."""

from __future__ import annotations

from bendit import _native
from bendit.core.design_setup import design_poses, design_settings, optimizer_options
from bendit.core.model_build import build_model
from bendit.spec import normalize_spec
from design_cases import variant


def test_evaluations_without_equilibrium_in_a_row_stop_the_optimiser():
    built = build_model(normalize_spec(variant()))
    poses = design_poses(built)
    solver = _native.StaticSolver(built.model)
    states = []
    for pose in poses:
        state = built.model.rest_state()
        assert solver.solve(pose.base, state, 200, 1e-12).converged
        states.append(state)
    settings = design_settings(built, False)
    # One Newton step and no load stepping: only the warm-started initial point converges.
    settings.set_solver(1, 1e-10, max_load_steps=1)
    problem = _native.DesignProblem(built.model, poses, settings)
    problem.set_warm_states(states)
    options = optimizer_options(built, "input", 1)
    options.stall_evaluations = 0
    options.max_failed_in_a_row = 7
    result = _native.optimize_design(problem, problem.initial_point(), options)
    assert result.z.size and "7 steps in a row had no equilibrium" in result.message
    assert result.iterations == 8  # the converged start, then seven failures
