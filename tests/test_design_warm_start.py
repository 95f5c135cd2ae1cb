"""A design evaluation after an accepted one starts Newton from the equilibrium moved along its
tangent, q - H^-1 (dg/dy dy + dg/ds ds) (DesignProblem::predicted_start). That changes where
Newton starts, never what it finds: the objective, constraints and gradients at the next point
equal a cold evaluation's there, for stiffness, tension and anchor steps (Stage 1) and for
rest-shape steps (a generic template's). On a rest-shape step, whose changed rest lengths load
the warm state with large stretch forces, it saves Newton steps."""

from __future__ import annotations

import numpy as np
import pytest
from bendit import _native
from bendit.core.design_setup import design_poses, design_settings
from bendit.core.model_build import build_model
from bendit.spec import normalize_spec
from design_cases import variant
from test_design_shape_gradients import generic_template_problem


def stiffness_problem():
    built = build_model(normalize_spec(variant(gravity=True)))
    return _native.DesignProblem(built.model, design_poses(built), design_settings(built, True))


def template_problem():
    length = normalize_spec(variant())["machine"]["template_length"]
    initial = np.array([0.004, 0.006, -0.003, 0.3, 0.003, -0.004, 0.002, -0.2])
    return generic_template_problem(variant(gravity=True), (0.0, length), initial)


def after_a_step(make):
    """(evaluation at z1 after an accepted one at z0, cold evaluation at z1, evaluation at z1
    from z0's equilibria without their tangent)."""
    warm, cold, untangented = make(), make(), make()
    z0 = warm.initial_point()
    z1 = np.clip(z0 + 0.02 * np.random.default_rng(3).standard_normal(z0.size), 0.0, 1.0)
    first = warm.evaluate(z0, 1)
    assert first.ok
    warm.accept(first)
    untangented.evaluate(z0, 1)
    untangented.set_warm_states(list(first.states))
    cold.objective_scale = untangented.objective_scale = warm.objective_scale
    return warm.evaluate(z1, 1), cold.evaluate(z1, 1), untangented.evaluate(z1, 1)


@pytest.mark.parametrize("make", [stiffness_problem, template_problem], ids=["stiffness", "template"])
def test_the_predicted_start_finds_the_cold_start_equilibrium(make):
    after, direct, _ = after_a_step(make)
    assert after.ok and direct.ok
    assert after.objective == pytest.approx(direct.objective, rel=1e-8)
    np.testing.assert_allclose(after.constraints, direct.constraints, rtol=1e-8, atol=1e-10)
    scale = np.abs(direct.objective_gradient).max()
    np.testing.assert_allclose(after.objective_gradient, direct.objective_gradient, rtol=1e-6, atol=1e-8 * scale)
    for a, b in zip(after.states, direct.states, strict=True):
        assert np.abs(np.subtract(a.q[:30], b.q[:30])).max() < 1e-10  # m


def test_a_rest_shape_step_takes_fewer_newton_steps_from_the_predicted_start():
    after, _, plain = after_a_step(template_problem)
    assert plain.ok and after.newton_iterations.sum() < plain.newton_iterations.sum()


def test_warm_solves_get_the_warm_budget_and_cold_ones_the_full_one():
    """A pose with an equilibrium (accepted or set) is solved within warm_max_iterations; the
    first solve from rest keeps the full budget."""
    built = build_model(normalize_spec(variant(gravity=True)))

    def problem(warm_iterations):
        settings = design_settings(built, True)
        settings.warm_max_iterations, settings.warm_max_load_steps = warm_iterations, 1
        return _native.DesignProblem(built.model, design_poses(built), settings)

    starved, roomy = problem(1), problem(100)
    z0 = starved.initial_point()
    first = starved.evaluate(z0, 1)
    assert first.ok and first.newton_iterations.max() > 1  # from rest: more than the warm budget
    roomy.evaluate(z0, 1)  # sets the objective scale, as the first evaluation does
    for p in (starved, roomy):
        p.set_warm_states(list(first.states))  # no tangent: the step needs several iterations
    z1 = np.clip(z0 + 0.2 * np.random.default_rng(5).standard_normal(z0.size), 0.0, 1.0)
    within = roomy.evaluate(z1, 1)
    assert within.ok and within.newton_iterations.max() > 1
    assert not starved.evaluate(z1, 1).ok


def test_an_accepted_evaluation_also_gives_the_warm_budget():
    built = build_model(normalize_spec(variant(gravity=True)))
    settings = design_settings(built, True)
    settings.warm_max_iterations = settings.warm_max_load_steps = settings.warm_max_backtracks = 1
    problem = _native.DesignProblem(built.model, design_poses(built), settings)
    z0 = problem.initial_point()
    problem.accept(problem.evaluate(z0, 1))
    z1 = np.clip(z0 + 0.2 * np.random.default_rng(5).standard_normal(z0.size), 0.0, 1.0)
    assert not problem.evaluate(z1, 1).ok  # a full step or nothing, once, from the tangent
