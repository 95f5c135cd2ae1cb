"""Skipping the stability check changes nothing but the check (the template database's solves)."""

from __future__ import annotations

import numpy as np
import pytest
from bendit import _native
from test_solver_failures import tip_loaded_cantilever


def _solve(check_stability: bool):
    model, params = tip_loaded_cantilever(2.0)  # large deflection: several Newton iterations
    solver = _native.StaticSolver(model)
    state = model.rest_state()
    report = solver.solve(params, state, 100, 1e-10, convex_beyond_residual=0.0, turn_edges=True,
                          check_stability=check_stability)
    return solver, state, report, model


def test_without_the_check_the_equilibrium_is_the_same_to_the_bit():
    _, checked, report_checked, model = _solve(True)
    _, unchecked, report_unchecked, _ = _solve(False)
    assert report_checked.converged and report_unchecked.converged
    assert report_checked.iterations == report_unchecked.iterations > 2
    n = model.num_nodes
    np.testing.assert_array_equal(checked.positions(n), unchecked.positions(n))
    assert report_checked.stable and not report_unchecked.stable and not report_unchecked.neutral


def test_the_hessian_solve_refuses_after_a_solve_without_the_check():
    solver, _, _, model = _solve(False)
    with pytest.raises(RuntimeError, match="check_stability"):
        solver.solve_with_hessian(np.ones(model.num_dofs))
    params = tip_loaded_cantilever(2.0)[1]
    state = model.rest_state()
    assert solver.solve(params, state, 100, 1e-10).stable  # with the check it is usable again
    assert np.isfinite(solver.solve_with_hessian(np.ones(model.num_dofs))).all()
