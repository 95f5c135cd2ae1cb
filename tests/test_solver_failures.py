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


def test_a_pose_that_gives_way_partway_says_how_far_its_loads_got():
    # A 4 mm standoff cable curling a 10 cm wire at 100 N winds it past itself: the load steps
    # find equilibria up to part of the tension, then none. The note had said the markers were
    # "the last iterate"; a failed solve keeps its start, the rest shape.
    from bendit.pipeline import simulate_spec

    palmar = [0, 0, -0.004]
    spec = {"bendit_spec": 1,
            "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8e10, "yield_strength": 1.6e9,
                         "radius": 0.0005, "density": 7850},
            "rods": [{"name": "w", "points": [[0, 0, 0], [0.1, 0, 0]], "segment_length": 0.005}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "cables": [{"name": "c", "attach": {"rod": "w", "s": 1.0, "offset": palmar},
                        "guides": [{"rod": "w", "s": 0.5, "offset": palmar}], "anchor": [-0.01, 0, -0.004]}],
            "markers": [{"name": "tip", "rod": "w", "s": 1.0}],
            "poses": [{"name": "gentle", "tensions": {"c": 5.0}}, {"name": "hard", "tensions": {"c": 100.0}}]}
    gentle, hard = simulate_spec(spec, threads=1)["poses"]
    assert gentle["converged"] and gentle["load_reached"] == 1.0
    assert not hard["converged"] and 0.0 < hard["load_reached"] < 1.0
    assert np.allclose(hard["markers"]["tip"], [0.1, 0, 0], atol=1e-12)
    note = next(n for n in simulate_spec(spec, threads=1)["notes"] if "'hard'" in n)
    assert f"up to {100 * hard['load_reached']:.3g} % of its loads" in note and "rest shape's" in note


def test_load_reached_is_what_the_load_steps_reached():
    model, params = tip_loaded_cantilever(0.5)
    converged = _native.StaticSolver(model).solve(params, model.rest_state(), 100, 1e-9, max_load_steps=8)
    assert converged.converged and converged.load_reached == 1.0
    # Five Newton iterations a step and six steps: the first step, a quarter of the load, fails,
    # and smaller ones succeed; the state is left as it was given.
    state = model.rest_state()
    starved = _native.StaticSolver(model).solve(params, state, 5, 1e-9, max_load_steps=6)
    assert not starved.converged and 0.0 < starved.load_reached < 0.25
    assert np.abs(np.subtract(state.q, model.rest_state().q)).max() == 0
    # Loads beyond double range never start: nothing reached.
    params.node_forces = np.full((model.num_nodes, 3), np.inf)
    assert _native.StaticSolver(model).solve(params, model.rest_state(), 5, 1e-9).load_reached == 0.0
