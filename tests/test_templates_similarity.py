"""Similarity score (method.md §5): identity, straight equivalence, monotonicity, asymmetry."""

import numpy as np
import pytest
from bendit.templates import get_template
from bendit.templates import similarity as sim

L = 0.020
MATERIAL = {"youngs_modulus": 209e9, "shear_modulus": 80e9, "yield_strength": 1.6e9, "density": 7850.0,
            "radius": 0.0005}
TG = get_template("TG")


def response(name, values):
    return sim.template_response(get_template(name).simulation_polyline(values, L), L, MATERIAL)


@pytest.fixture(scope="module")
def straight_tg():
    return response("TG", {"w": 0.003, "h1": 0.0, "h2": 0.0})


def test_load_magnitude_gives_moderate_deflection_of_the_straight_wire(straight_tg):
    tip = np.linalg.norm(straight_tg, axis=1) / L
    assert 0.08 < tip.min() and tip.max() < 0.2  # 10–16 % of l: moderate, mildly nonlinear
    assert sim.load_magnitude(MATERIAL, L) == pytest.approx(11.54, rel=1e-3)


def test_score_of_an_instance_with_itself_is_zero(straight_tg):
    r = response("TG", {"w": 0.001, "h1": 0.008, "h2": -0.004})
    assert sim.similarity_score(r, r) == 0.0


def test_straight_generic_template_matches_the_straight_template(straight_tg):
    assert sim.similarity_score(straight_tg, response("T0", {})) < 1e-3


def test_score_grows_monotonically_with_the_parameter_difference():
    base = response("TG", {"w": 0.003, "h1": 0.006, "h2": 0.0})
    scores = [sim.similarity_score(base, response("TG", {"w": 0.003, "h1": 0.006 + d, "h2": 0.0}))
              for d in (0.001, 0.002, 0.004, 0.008)]
    assert all(a < b for a, b in zip(scores, scores[1:], strict=False)), scores
    assert scores[0] > 1e-3


def test_score_is_asymmetric_because_the_generic_displacement_normalises_it():
    a = response("TG", {"w": 0.003, "h1": 0.002, "h2": 0.0})
    b = response("TG", {"w": 0.003, "h1": 0.016, "h2": 0.0})
    s_ab, s_ba = sim.similarity_score(a, b), sim.similarity_score(b, a)
    assert s_ab > 1.5 * s_ba  # the stiffer generic's small displacements magnify the difference


def test_symmetries_used_by_the_database_match_direct_solves():
    values = {"w": 0.002, "h1": 0.01, "h2": -0.004}
    r = response("TG", values)
    rotated = response("TG", {"w": 0.002, "h1": -0.01, "h2": 0.004})  # θ = π
    assert np.allclose(sim.apply(sim.R_MAT, sim.PERM_R, r), rotated, atol=1e-9)
    mirrored = response("TG", {"w": L - 0.7 * L - 0.002, "h1": -0.004, "h2": 0.01})
    assert np.allclose(sim.apply(sim.P_MAT, sim.PERM_P, r[:10]), mirrored[10:], atol=1e-9)
    full, _ = sim.end_response(TG.simulation_polyline(values, L), L, MATERIAL, "B", planar=False)
    assert np.allclose(full, r[:10], atol=1e-9)


def test_score_matrix_equals_pairwise_scores():
    g = np.random.default_rng(0).normal(size=(5, 20, 3))
    f = np.random.default_rng(1).normal(size=(7, 20, 3))
    f[2] = g[3]  # an exact match: the expanded form must not lose a zero score
    m = sim.score_matrix(g, f)
    assert m.shape == (5, 7)
    assert np.allclose(m, [[sim.similarity_score(a, b) for b in f] for a in g], rtol=1e-6, atol=1e-7)
    assert m[3, 2] < 1e-7


def test_newton_variants_reach_the_same_equilibrium_the_databases_fastest():
    """A tall generic spike under the database load, solved from rest: the exact Hessian turns
    indefinite on the way and the spike swings through a large angle. Shifting the exact
    Hessian or stepping on its convex part, moving nodes straight or turning the edges, must
    not change the equilibrium, only the path to it; the database's choice (convex, turned)
    takes the fewest iterations."""
    from bendit import _native

    values = {"w": 0.002, "h1": -0.005, "h2": -0.025, "theta": 0.0}
    pts = sim.rod_points(TG.simulation_polyline(values, L), L)
    rod = np.vstack([pts[0] - [L / sim.SEGMENTS_PER_TEMPLATE, 0.0, 0.0], pts])
    model = _native.Model(sim.rod_material(MATERIAL), [rod], [], [(0, 0, "clamp")], [])
    n = model.num_nodes
    results = {}
    for threshold, turn in ((float("inf"), False), (0.0, False), (float("inf"), True), (0.0, True)):
        solver = _native.StaticSolver(model)
        iterations, ends = 0, []
        for direction in sim.LOAD_DIRECTIONS:
            params = model.default_params()
            forces = np.zeros((n, 3))
            forces[-1] = sim.load_magnitude(MATERIAL, L) * direction
            params.node_forces = forces
            state = model.rest_state()
            report = solver.solve(params, state, sim.SOLVER_ITERATIONS, sim.SOLVER_TOLERANCE,
                                  convex_beyond_residual=threshold, turn_edges=turn)
            assert report.converged and report.stable
            iterations += report.iterations
            ends.append(state.positions(n)[-1])
        results[(threshold, turn)] = (iterations, np.array(ends))
    reference = results[(float("inf"), False)][1]
    for _, ends in results.values():
        assert np.allclose(ends, reference, rtol=0, atol=1e-8 * L)
    fastest = results[(0.0, True)][0]
    assert all(fastest < its for key, (its, _) in results.items() if key != (0.0, True))
    # Without turning, convex steps are no slower than shifted ones (297 each on this spike).
    assert results[(0.0, False)][0] <= results[(float("inf"), False)][0]
