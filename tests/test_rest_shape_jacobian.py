"""The templated rest shape's Jacobian (vertex blends, θ in closed form) against central
differences of the rest polylines themselves, for a planar generic slot and a 3D coil slot."""

from __future__ import annotations

import numpy as np
from bendit.core.rest_shape import Slot, TemplatedShape
from bendit.templates import get_template

MACHINE = {"template_length": 0.02, "h_max": 0.04, "d_min": 0.007, "alpha_max_deg": 120.0,
           "wire_radius": 0.0005}


def _shape() -> tuple[TemplatedShape, np.ndarray]:
    t = np.linspace(0.0, 1.0, 41)
    rod = np.c_[0.1 * t, 0.01 * np.sin(2 * t), np.zeros_like(t)]  # curved, planar
    tg, coil = get_template("TG"), get_template("T10")
    length = MACHINE["template_length"]
    box = {**tg.bounds(MACHINE), "theta": (-np.pi, np.pi)}
    names = [*tg.param_names, "theta"]
    coil_values = coil.initial_values(MACHINE)
    coil_bounds = coil.tunable_bounds(MACHINE, coil_values)
    slots = [
        Slot(rod=0, a=0.01, length=length, template="TG", vertices=tg.vertices, names=names,
             bounds=[box[n] for n in names]),
        Slot(rod=0, a=0.05, length=length, template="T10", vertices=coil.simulation_polyline,
             names=["p", "theta"], held={k: v for k, v in coil_values.items() if k != "p"},
             bounds=[coil_bounds["p"], (-np.pi, np.pi)]),
    ]
    initial = np.array([0.004, 0.006, -0.003, 0.4, coil_values["p"] * 1.3, -0.7])
    return TemplatedShape([rod], slots, 0.0025, initial, clearance=0.002), initial


def test_jacobian_matches_central_differences_of_the_rest_points():
    shape, x = _shape()
    jac = shape.jacobian(x)[0]
    assert jac.shape == (3 * len(shape.rods(x)[0]), len(x))
    for j in range(len(x)):
        h = 1e-6 * max(abs(x[j]), 1e-3)
        plus, minus = x.copy(), x.copy()
        plus[j] += h
        minus[j] -= h
        fd = (shape.rods(plus)[0] - shape.rods(minus)[0]).reshape(-1) / (2 * h)
        assert np.abs(fd).max() > 1e-3, f"parameter {j} moves nothing"
        np.testing.assert_allclose(jac[:, j], fd, atol=1e-6 * np.abs(fd).max())
