"""A solve that cannot succeed must end, with a report, rather than spin."""

from __future__ import annotations

import threading

import numpy as np
from bendit import _native


def tip_loaded_cantilever(force_n: float):
    """A clamped 10 cm steel wire, r = 0.5 mm, 20 edges, with a transverse tip force."""
    rod = np.c_[np.linspace(0.0, 0.1, 21), np.zeros(21), np.zeros(21)]
    material = {"youngs_modulus": 2.09e11, "shear_modulus": 8e10, "yield_strength": 1.6e9,
                "density": 7850.0, "radius": 0.0005}
    model = _native.Model(material, [rod], [], [(0, 0, "clamp")], [])
    params = model.default_params()
    forces = np.zeros((model.num_nodes, 3))
    forces[-1] = [0.0, -force_n, 0.0]
    params.node_forces = forces
    return model, params


def test_a_hessian_without_scale_ends_as_not_converged():
    model, params = tip_loaded_cantilever(1.0)
    params.edge_stiffness = np.zeros_like(model.default_stiffness())  # a zero Hessian: no scale to shift by
    reports = []

    def solve() -> None:
        state = model.rest_state()
        reports.append(_native.StaticSolver(model).solve(params, state, 50, 1e-9, max_load_steps=4))

    worker = threading.Thread(target=solve, daemon=True)  # the shift search used to loop forever
    worker.start()
    worker.join(timeout=30)
    assert reports, "the solve did not end"
    assert not reports[0].converged and reports[0].message


def test_loads_beyond_double_range_fail_instead_of_converging_at_rest():
    # A weight of 1e300 m/s^2 overflows the force scale to inf, which scaled the residual to 0:
    # every pose came back "converged" in 0 iterations, at rest.
    from bendit.pipeline import simulate_spec

    spec = {"bendit_spec": 1, "gravity": [0, 0, -1e300],
            "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8e10, "yield_strength": 1.6e9,
                         "radius": 0.0005, "density": 7850},
            "rods": [{"name": "w", "points": [[0, 0, 0], [0.1, 0, 0]]}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "markers": [{"name": "tip", "rod": "w", "s": 1.0}],
            "poses": [{"name": "p"}]}
    result = simulate_spec(spec)
    assert result["status"] == "failed"
    assert not result["poses"][0]["converged"]
    assert any("not finite" in note for note in result["notes"]), result["notes"]


def test_a_line_search_without_backtracks_left_fails_the_solve():
    # max_backtracks bounds the step halvings of each Newton iteration; with none allowed no
    # step is ever tried and the solve fails instead of returning its start.
    model, params = tip_loaded_cantilever(0.5)  # a large deflection: Newton needs many steps from rest
    solved, starved = model.rest_state(), model.rest_state()
    assert _native.StaticSolver(model).solve(params, solved, 100, 1e-9, max_load_steps=2).converged
    report = _native.StaticSolver(model).solve(params, starved, 100, 1e-9, max_load_steps=2, max_backtracks=0)
    assert not report.converged
    assert np.abs(np.subtract(starved.q, model.rest_state().q)).max() == 0  # left as it was
