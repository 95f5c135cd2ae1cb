"""Adjoint gradients with respect to rest-shape parameters (Stages 2 and 3) against central
finite differences of the full design functions (each side re-solves every equilibrium)."""

from __future__ import annotations

import numpy as np
import pytest
from bendit import _native
from bendit.core.design_setup import design_poses, design_settings
from bendit.core.model_build import build_model
from bendit.spec import normalize_spec
from design_cases import central_difference, variant


def bumped_rods(base: np.ndarray):
    """Two shape parameters: a sideways and a downward bump of the rod's middle third."""
    s = np.linspace(0.0, 1.0, len(base))
    bump = np.clip(np.sin(3 * np.pi * (s - 1 / 3)), 0, None) * ((s > 1 / 3) & (s < 2 / 3))

    def rods(values):
        pts = base.copy()
        pts[:, 1] += values[0] * bump
        pts[:, 2] += values[1] * bump
        return [pts]

    return rods


def shape_settings(built, lo, hi, initial, exact: bool = True):
    """Design settings for a stage over shape parameters only, with Newton to round-off
    (``exact``) so that the finite differences are clean."""
    settings = design_settings(built, False)
    if exact:
        settings.set_solver(200, 1e-13)
    settings.shape_lo, settings.shape_hi = np.asarray(lo, float), np.asarray(hi, float)
    settings.shape_initial = np.asarray(initial, float)
    return settings


def assert_bump_gradients(problem) -> None:
    """The last two (shape) variables' objective and constraint gradients against central
    differences of the full design functions."""
    z = problem.initial_point()
    base = problem.evaluate(z)
    assert base.ok
    n = problem.num_variables
    for i in (n - 2, n - 1):
        fd, fd_c = central_difference(problem, z, i)
        g = base.objective_gradient[i]
        assert abs(g) > 1e-4
        assert abs(fd - g) <= 1e-5 * abs(g), (i, fd, g)
        np.testing.assert_allclose(fd_c, base.constraint_gradients[:, i], rtol=1e-5,
                                   atol=1e-6 * np.abs(base.constraint_gradients).max())


def assert_template_gradients(problem, n_shape: int) -> None:
    """The same for the last ``n_shape`` variables, relative to the largest shape gradient."""
    z = problem.initial_point()
    base = problem.evaluate(z)
    assert base.ok
    n = problem.num_variables
    scale = np.abs(base.objective_gradient[n - n_shape:]).max()
    for i in range(n - n_shape, n):
        fd, fd_c = central_difference(problem, z, i)
        g = base.objective_gradient[i]
        assert abs(fd - g) <= 1e-5 * abs(g) + 1e-6 * scale, (i, fd, g)
        np.testing.assert_allclose(fd_c, base.constraint_gradients[:, i], rtol=1e-4,
                                   atol=1e-6 * np.abs(base.constraint_gradients).max())


def test_shape_gradients_match_finite_differences():
    built = build_model(normalize_spec(variant(gravity=True)))
    settings = shape_settings(built, [-0.01, -0.01], [0.01, 0.01], [0.002, -0.003])
    settings.shape_rods = bumped_rods(built.rod_points[0])
    assert_bump_gradients(_native.DesignProblem(built.model, design_poses(built), settings))


@pytest.mark.parametrize("rod", [1, 2], ids=["the-tip", "the-branch"])
def test_shape_gradients_at_a_junction_of_three_ends(rod):
    # A bump on a rod that meets two others at one joint moves the junction pairs' frame
    # offsets, so their strains at the state are each model's own: differenced with model_'s
    # alone, they had given 10 to 3,700 times the objective's slope (diff review).
    built = build_model(normalize_spec(variant(joint=True, junction=True, gravity=True)))
    points = [np.asarray(p, float) for p in built.rod_points]
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points[rod], axis=0), axis=1))]
    s = arc / arc[-1]

    def rods(values):
        out = [p.copy() for p in points]
        out[rod][:, 2] += values[0] * s * (1 - s)
        out[rod][:, 1] += values[1] * s * (1 - s)
        return out

    settings = shape_settings(built, [-0.005, -0.005], [0.005, 0.005], [0.001, -0.001])
    settings.shape_rods = rods
    problem = _native.DesignProblem(built.model, design_poses(built), settings)
    z = problem.initial_point()
    base = problem.evaluate(z)
    n = problem.num_variables
    for i in (n - 2, n - 1):
        fd, fd_c = central_difference(problem, z, i)
        assert base.objective_gradient[i] == pytest.approx(fd, rel=1e-4)
        np.testing.assert_allclose(fd_c, base.constraint_gradients[:, i], rtol=1e-4,
                                   atol=1e-6 * np.abs(base.constraint_gradients).max())


def generic_template_problem(spec: dict, starts: tuple[float, ...], initial: np.ndarray):
    """A design problem over T_G slots at arc positions ``starts`` of the first rod, from
    ``initial`` (w, h1, h2, θ per slot), with the rest-point Jacobian from the templated shape."""
    from bendit.core.rest_shape import Slot, TemplatedShape
    from bendit.templates import get_template

    spec = normalize_spec(spec)
    built = build_model(spec)
    tg = get_template("TG")
    machine = spec["machine"]
    length = machine["template_length"]
    names = [*tg.param_names, "theta"]
    box = {**tg.bounds(machine), "theta": (-np.pi, np.pi)}
    slots = [Slot(rod=0, a=a, length=length, template="TG", vertices=tg.vertices, names=names,
                  bounds=[box[n] for n in names]) for a in starts]
    shape = TemplatedShape(built.rod_points, slots, 0.005, initial)
    built = build_model(spec, polylines=shape.rods(initial), locate=shape.locate)
    bounds = np.array([b for s in slots for b in s.bounds])
    settings = shape_settings(built, bounds[:, 0], bounds[:, 1], initial)
    settings.shape_rods = shape.rods
    settings.shape_jacobian = shape.jacobian
    return _native.DesignProblem(built.model, design_poses(built), settings)


def test_generic_template_gradients_with_the_shape_jacobian():
    """The Stage-2 path: T_G in two slots, rest-point Jacobian from the templated shape."""
    length = normalize_spec(variant())["machine"]["template_length"]
    initial = np.array([0.004, 0.006, -0.003, 0.3, 0.003, -0.004, 0.002, -0.2])
    problem = generic_template_problem(variant(gravity=True), (0.0, length), initial)
    z = problem.initial_point()
    base = problem.evaluate(z)
    assert base.ok
    n = problem.num_variables
    checked = 0
    for i in range(n - len(initial), n):
        fd, _ = central_difference(problem, z, i)
        g = base.objective_gradient[i]
        scale = np.abs(base.objective_gradient[n - len(initial):]).max()
        assert abs(fd - g) <= 1e-5 * abs(g) + 1e-6 * scale, (i, fd, g)
        checked += abs(g) > 1e-3 * scale
    assert checked >= 6


def test_an_empty_shape_bound_is_refused_by_name():
    # lo == hi made the normalised variable 0/0: NaN rest shapes, reported as "no equilibrium".
    import pytest

    built = build_model(normalize_spec(variant(gravity=True)))
    settings = shape_settings(built, [-0.01, 0.002], [0.01, 0.002], [0.0, 0.002], exact=False)
    settings.shape_rods = bumped_rods(built.rod_points[0])
    with pytest.raises(ValueError, match="shape bounds"):
        _native.DesignProblem(built.model, design_poses(built), settings)


def test_template_gradients_on_a_curved_rod_with_the_template_out_of_its_plane():
    """One T_G in the middle of a spatial arc, turned out of the arc's plane: the shape
    differences sum only over what a parameter changes, and here the rest frames transported
    through the template turn beyond it, so the stencils there change too and must count."""
    spec = variant(gravity=True)
    t = np.linspace(0.0, 1.2, 25)
    spec["rods"][0]["points"] = np.c_[0.08 * np.sin(t), 0.08 * (1 - np.cos(t)), 0.01 * t].tolist()
    initial = np.array([0.004, 0.008, -0.005, 0.7])
    problem = generic_template_problem(spec, (0.03,), initial)
    assert_template_gradients(problem, len(initial))


def test_template_gradients_with_a_guide_on_its_standoff_inside_the_template():
    """One T_G over the cable guide on its standoff at s = 0.5 (the guide follows the
    re-discretised rod to its node inside the template)."""
    spec = variant(gravity=True)
    initial = np.array([0.004, 0.006, -0.004, 0.4])
    problem = generic_template_problem(spec, (0.04,), initial)
    assert_template_gradients(problem, len(initial))


def test_a_shape_that_moves_the_clamp_moves_the_state_there():
    """A parameter that lifts the whole rod lifts the clamp with it: no rest length or rest
    strain changes, yet the equilibrium moves, through the edges and stencils at the clamp
    (with_supports_of), and a marker on the clamp's second node moves with it directly (the
    adjoint sees only the free dofs: 10 % off without that term). The second parameter bends
    the middle, as in the first test."""
    spec = variant(gravity=True)
    spec["markers"].append({"name": "root", "rod": "beam", "s": 0.05})  # the clamp's second node
    for pose in spec["poses"]:
        pose["targets"]["root"] = [0.005, 0.0, 0.003]
    built = build_model(normalize_spec(spec))
    settings = shape_settings(built, [-0.01, -0.01], [0.01, 0.01], [0.002, -0.003])
    bump = bumped_rods(built.rod_points[0])
    settings.shape_rods = lambda values: [bump([0.0, values[1]])[0] + [0.0, 0.0, values[0]]]
    assert_bump_gradients(_native.DesignProblem(built.model, design_poses(built), settings))


def test_a_clamp_moved_under_an_unloaded_span_keeps_the_yield_gradient_right():
    """A beam clamped at both ends (the second at its joint with a tip piece that carries the
    cable): its moments are zero, and a parameter that moves the second clamp moves them
    through zero at the perturbed models, where each stress ratio has its kink. Differencing
    the KS value there got the yield gradient's sign wrong (+0.0024 against -0.0040); through
    the KS's moment gradient it is right."""
    spec = variant(gravity=True, joint=True)
    spec["supports"].append({"rod": "beam", "s": 1.0, "type": "clamp"})
    spec["cables"][0]["guides"] = [{"rod": "tip", "s": 0.5}]
    built = build_model(normalize_spec(spec))
    settings = shape_settings(built, [-0.005, -0.005], [0.005, 0.005], [0.001, -0.001])
    beam, tip = (np.asarray(p, float) for p in built.rod_points)
    s_beam = np.linspace(0.0, 1.0, len(beam)) ** 2  # straight, evenly resampled
    s_tip = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(tip, axis=0), axis=1))]
    s_tip /= s_tip[-1]

    def rods(v):
        a, b = beam.copy(), tip.copy()
        a[:, 2] += v[0] * s_beam
        b[:, 2] += v[0]
        b[:, 1] += v[1] * s_tip * (1 - s_tip)
        return [a, b]

    settings.shape_rods = rods
    assert_bump_gradients(_native.DesignProblem(built.model, design_poses(built), settings))


def test_template_gradients_where_the_axial_force_is_a_large_part_of_the_stress():
    """A wire pulled hard along its axis through a T_G: the yield constraint's shape gradient
    carries the axial force's change with the rest lengths (large at a fixed state, cancelled
    mostly by the equilibrium's response: an error in either would show)."""
    spec = variant(cables=False)
    spec["loads"] = [{"rod": "beam", "s": 1.0, "force": [150.0, 0, -0.3]}]
    spec["poses"] = [{"name": "a", "targets": {"tip": [0.1, 0.0, -0.01]}}]
    spec["markers"] = [{"name": "tip", "rod": "beam", "s": 1.0}]
    initial = np.array([0.004, 1e-4, -1e-4, 0.2])  # heights of 0.1 mm: the tension bends it little
    problem = generic_template_problem(spec, (0.03,), initial)
    z = problem.initial_point()
    base = problem.evaluate(z)
    axial = 150.0 / (np.pi * 0.0005**2) / 1.6e9
    assert axial > 0.3 * base.max_stress_ratio[0]  # a large part of the worst stress
    n = problem.num_variables
    for i in range(n - len(initial), n):
        _, fd_c = central_difference(problem, z, i)
        np.testing.assert_allclose(fd_c, base.constraint_gradients[:, i], rtol=1e-4,
                                   atol=1e-6 * np.abs(base.constraint_gradients).max())


def test_a_rest_shape_with_no_value_there_is_a_rejected_step_and_other_errors_propagate():
    # A user template's sqrt of a negative inside its box had ended Stage 3 as "nlopt failure".
    built = build_model(normalize_spec(variant(gravity=True)))
    settings = shape_settings(built, [-0.01, -0.01], [0.01, 0.01], [0.002, -0.003], exact=False)
    bumped = bumped_rods(built.rod_points[0])

    def rods(values):
        if values[0] > 0.005:
            raise ValueError("template U1: its vertices have no value at h = 0.006")
        return bumped(values)

    settings.shape_rods = rods
    problem = _native.DesignProblem(built.model, design_poses(built), settings)
    at = problem.initial_point()
    assert problem.evaluate(at, 1).ok
    at[-2] = 0.9  # the first shape parameter (the last two of z), 0.008
    assert not problem.evaluate(at, 1).ok

    def broken(values):
        raise RuntimeError("a bug, not a shape")

    settings.shape_rods = broken
    with pytest.raises(RuntimeError, match="a bug"):
        _native.DesignProblem(built.model, design_poses(built), settings).evaluate(at, 1)
