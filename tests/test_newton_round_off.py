"""Newton's round-off stop (SolveOptions.round_off_factor): a tolerance below the residual
round-off leaves is met within a few times that floor, at the precise equilibrium.

On a 10 cm wire of r = 0.5 mm in 2 mm edges the floor is ~1e-9 of the force scale: every
position carries eps |q|, which an edge's axial stiffness k_s / l = 8e7 N/m turns into
force. Chasing a 1e-13 tolerance below it costs Newton steps that only move noise."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from bendit import _native
from bendit.core.equilibrium import NEWTON
from bendit.core.model_build import build_model
from bendit.spec import normalize_spec

FINGER = json.loads((Path(__file__).parent / "data" / "finger.json").read_text())


def solve(tolerance: float, round_off_factor: float):
    built = build_model(normalize_spec(FINGER))
    params = built.pose_params(built.spec["poses"][-1], {"flexor": 3.0})
    state = built.model.rest_state()
    solver = _native.StaticSolver(built.model)
    report = solver.solve(params, state, 200, tolerance, **NEWTON, round_off_factor=round_off_factor)
    return report, state.positions(built.model.num_nodes)


def test_a_tolerance_below_round_off_stops_at_the_floor_at_the_same_equilibrium():
    chased, x_chased = solve(1e-13, 0.0)
    stopped, x_stopped = solve(1e-13, 4.0)
    assert chased.converged and stopped.converged
    assert stopped.iterations < chased.iterations
    assert 1e-13 < stopped.residual < 1e-8  # above the tolerance, within a few floors
    assert np.abs(x_stopped - x_chased).max() < 1e-10  # m, on a 10 cm wire


def test_a_tolerance_above_round_off_is_untouched():
    plain, x_plain = solve(1e-6, 0.0)
    floored, x_floored = solve(1e-6, 4.0)
    assert plain.iterations == floored.iterations
    assert np.array_equal(x_plain, x_floored)
