"""Physics reference tests of the native rod model against independent solutions.

Every reference is computed here, independently of the native code: closed-form beam and
spring formulas, and the planar elastica solved with SciPy's ``solve_bvp``.

Material: the paper's spring steel (E = 209 GPa, G = 80 GPa, r = 0.5 mm), 100 mm wires.

Where a discrete clamp sits. A clamp holds its node and the edge beside it (both nodes and
the edge's twist angle), so the wire bends from that edge's far node on; the stencils next to
the rigid edge count it whole (at its far node) or not at all (at the clamp node), so the
wall is at the clamp node and a cantilever of length L is the rod from that node on, to
second order in h. (With half-edge Voronoi lengths there, the wall had sat at the clamp
edge's midpoint: every cantilever 3h/(2L) too stiff, 1.5 % at 100 edges.)
"""

from __future__ import annotations

import math

import numpy as np
import pytest

_native = pytest.importorskip("bendit._native")
from scipy.integrate import solve_bvp  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

E_YOUNG = 209e9
G_SHEAR = 80e9
RADIUS = 0.5e-3
DENSITY = 7850.0
MATERIAL = dict(youngs_modulus=E_YOUNG, shear_modulus=G_SHEAR, yield_strength=1.6e9,
                density=DENSITY, radius=RADIUS)
AREA = math.pi * RADIUS**2
EI = E_YOUNG * AREA * RADIUS**2 / 4
GJ = G_SHEAR * AREA * RADIUS**2 / 2
EA = E_YOUNG * AREA
LENGTH = 0.1

# The solver's scaled-residual tolerance. The default (1e-9) is at the round-off floor of
# the stretch forces (~ EA * eps * num_nodes / force scale, ~2e-9 at 100 nodes with
# PL^2/EI = 1e-3): whether it is reached depends on the geometry's rounding.
TOL = 1e-8


# ---------------------------------------------------------------------------------------
# helpers


def straight_points(n_edges: int, length: float, start: float = 0.0) -> np.ndarray:
    x = start + length * np.arange(n_edges + 1) / n_edges
    return np.c_[x, np.zeros_like(x), np.zeros_like(x)]


def cantilever_model(n_edges: int, free_length: float = LENGTH):
    """Straight rod along +x from x = 0, clamped there."""
    h = free_length / n_edges
    pts = straight_points(n_edges, free_length)
    return _native.Model(MATERIAL, [pts], [], [(0, 0, "clamp")], []), h


def tip_loaded_params(model, force) -> object:
    params = model.default_params()
    f = np.zeros((model.num_nodes, 3))
    f[-1] = force
    params.node_forces = f
    return params


def solve(model, params, state=None, tol=TOL, max_iterations=100):
    state = model.rest_state() if state is None else state
    report = _native.StaticSolver(model).solve(params, state, max_iterations, tol)
    return report, state, state.positions(model.num_nodes)


def solve_converged(model, params, state=None, tol=TOL):
    report, state, x = solve(model, params, state, tol)
    assert report.converged, report.message
    assert report.stable, "equilibrium reported unstable"
    assert np.all(np.isfinite(x))
    return state, x


def elastica_tip(alpha: float) -> tuple[float, float]:
    """Cantilever, clamped at s = 0 along +x, dead load P along -y at s = L, alpha = P L^2/EI.

    Moment balance EI theta' = -P (x(L) - x(s)), differentiated: theta'' = alpha cos(theta)
    (s in units of L), theta(0) = 0, theta'(1) = 0, x(0) = y(0) = 0. Returns (x, y)(1) / L.
    Solved by continuation in alpha from the linear solution.
    """

    s = np.linspace(0.0, 1.0, 401)

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    # linear beam: theta = -a (s - s^2/2), theta' = -a (1 - s)
    a0 = min(alpha, 0.2)
    y = np.vstack([-a0 * (s - s**2 / 2), -a0 * (1 - s), s, -a0 * (s**2 / 2 - s**3 / 6)])
    for a in np.unique(np.r_[np.linspace(a0, alpha, 1 + int(math.ceil(alpha / 0.5))), alpha]):
        def rhs(_s, v, a=a):
            return np.vstack([v[1], a * np.cos(v[0]), np.cos(v[0]), np.sin(v[0])])

        sol = solve_bvp(rhs, bc, s, y, tol=1e-10, max_nodes=200000)
        assert sol.success, sol.message
        s, y = sol.x, sol.y
    return float(y[2, -1]), float(y[3, -1])


def cantilever_tip_error(n_edges: int, alpha: float, ref: tuple[float, float]) -> np.ndarray:
    model, _ = cantilever_model(n_edges)
    params = tip_loaded_params(model, [0.0, -alpha * EI / LENGTH**2, 0.0])
    _, x = solve_converged(model, params)
    return np.abs(x[-1, :2] / LENGTH - np.asarray(ref))


def clamp_reaction(model, state, params, nodes, theta_edge):
    """Force and moment (about the first listed node) the clamp applies to the rod, and the
    torque on the clamped edge angle. The gradient at a fixed dof is minus the rod's internal
    force there, i.e. the support reaction."""
    g = _native.gradient(model, state, params)
    x = state.positions(model.num_nodes)
    force = sum(g[3 * i:3 * i + 3] for i in nodes)
    moment = sum(np.cross(x[i] - x[nodes[0]], g[3 * i:3 * i + 3]) for i in nodes)
    return force, moment, g[3 * model.num_nodes + theta_edge]


# ---------------------------------------------------------------------------------------
# cantilevers


def test_small_deflection_cantilever_matches_beam_theory():
    model, _ = cantilever_model(100)
    p = 1e-4 * EI / LENGTH**2
    _, x = solve_converged(model, tip_loaded_params(model, [0.0, -p, 0.0]))
    reference = p * LENGTH**3 / (3 * EI)
    error = abs(-x[-1, 1] / reference - 1)
    assert error < 5e-3, f"tip deflection error {error:.2e}"
    # out-of-plane load: the round wire is isotropic
    _, x = solve_converged(model, tip_loaded_params(model, [0.0, 0.0, p]))
    assert abs(x[-1, 2] / reference - 1) < 5e-3


@pytest.mark.parametrize("alpha", [0.5, 1.0, 2.0, 5.0, 10.0])
def test_large_deflection_cantilever_matches_elastica(alpha):
    ref = elastica_tip(alpha)
    error = cantilever_tip_error(100, alpha, ref)
    assert np.all(error < 1e-2), f"PL^2/EI={alpha}: tip error / L = {error}"


def test_elastica_reference_against_known_value():
    # Guard on the reference itself: the classical elastica table (Bisshopp & Drucker 1945)
    # gives, for PL^2/EI = 1, a horizontal tip displacement 0.0566 L and vertical 0.3017 L.
    x, y = elastica_tip(1.0)
    assert abs((1 - x) - 0.0566) < 5e-4 and abs(-y - 0.3017) < 5e-4


def test_mesh_convergence_large_deflection():
    alpha = 5.0
    ref = elastica_tip(alpha)
    n_edges = [10, 20, 40, 80]
    errors = [float(np.max(cantilever_tip_error(n, alpha, ref))) for n in n_edges]
    assert all(b < a for a, b in zip(errors[:-1], errors[1:], strict=True)), errors
    # second order in the segment length (the wall at the clamp node, Voronoi curvature)
    orders = [math.log2(a / b) for a, b in zip(errors[:-1], errors[1:], strict=True)]
    assert min(orders) > 1.5, (errors, orders)


def test_self_weight_cantilever():
    model, _ = cantilever_model(100)
    params = model.default_params()
    params.node_forces = model.self_weight(np.array([0.0, 0.0, -9.81]))
    _, x = solve_converged(model, params)
    w = DENSITY * AREA * 9.81
    reference = w * LENGTH**4 / (8 * EI)
    error = abs(-x[-1, 2] / reference - 1)
    assert error < 5e-3, f"self-weight tip deflection error {error:.2e}"


# Small-deflection beams of 60 mm at 30 edges through simulate (Roark, Formulas for Stress and
# Strain, table 8.1): supports, load at s (None: the wire's weight), marker s, deflection over
# P L^3/EI (q L^4/EI), measured error, bound. Before the wall's shares (mechanics revision 7)
# they read -0.28, -0.53, -1.6, -3.1, -0.92, -1.1 and +0.22 %.
BEAMS = [
    ([(0.0, "clamp")], 1.0, 1.0, 1 / 3, "cantilever, tip load -0.022 %", 1e-3),
    ([(0.0, "clamp")], None, 1.0, 1 / 8, "cantilever, its weight -0.052 %", 1e-3),
    ([(0.0, "clamp"), (1.0, "clamp")], 0.5, 0.5, 1 / 192, "clamped-clamped, central load +0.10 %", 2e-3),
    ([(0.0, "clamp"), (1.0, "clamp")], None, 0.5, 1 / 384, "clamped-clamped, its weight -0.57 %", 7e-3),
    ([(0.0, "clamp"), (1.0, "pin")], 0.5, 0.5, 7 / 768, "clamp and pin, central load +0.11 %", 2e-3),
    ([(0.5, "clamp")], 1.0, 1.0, 1 / 24, "interior clamp, the arm beyond -0.11 %", 2e-3),
    ([(0.5, "clamp")], 0.0, 0.0, 1 / 24, "interior clamp, the clamp node's arm -0.036 %", 1e-3),
]


@pytest.mark.parametrize(("supports", "load_s", "marker_s", "coefficient", "case", "bound"), BEAMS,
                         ids=[b[4] for b in BEAMS])
def test_beams_held_by_clamps_and_pins_match_roark_at_thirty_edges(supports, load_s, marker_s, coefficient,
                                                                   case, bound):
    from bendit.pipeline import simulate_spec

    length, force = 0.06, 0.05
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "b", "points": [[0, 0, 0], [length, 0, 0]], "segment_length": length / 30}],
            "supports": [{"rod": "b", "s": s, "type": kind} for s, kind in supports],
            "markers": [{"name": "m", "rod": "b", "s": marker_s}], "poses": [{"name": "p"}]}
    if load_s is None:
        spec["gravity"] = [0, 0, -9.81]
        reference = coefficient * DENSITY * AREA * 9.81 * length**4 / EI
    else:
        spec["loads"] = [{"rod": "b", "s": load_s, "force": [0, 0, -force]}]
        reference = coefficient * force * length**3 / EI
    moved = -simulate_spec(spec)["poses"][0]["markers"]["m"][2]
    assert abs(moved / reference - 1) < bound, (case, moved / reference - 1)


@pytest.mark.parametrize("at", [0.37, 0.613])
def test_a_load_and_a_marker_between_default_nodes_act_where_the_spec_puts_them(at):
    # The default 2 mm edges of a 100 mm cantilever have no node at s = 0.37: the load and the
    # marker went to the nearest one, 1 mm off, and the tip read 5 % off P a^2 (3L - a) / 6EI.
    from bendit.pipeline import simulate_spec

    force = 0.01
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "b", "points": [[0, 0, 0], [LENGTH, 0, 0]]}],
            "supports": [{"rod": "b", "s": 0.0, "type": "clamp"}],
            "loads": [{"rod": "b", "s": at, "force": [0, 0, -force]}],
            "markers": [{"name": "tip", "rod": "b", "s": 1.0}, {"name": "there", "rod": "b", "s": at}],
            "poses": [{"name": "p"}]}
    markers = simulate_spec(spec)["poses"][0]["markers"]
    a = at * LENGTH
    assert -markers["tip"][2] == pytest.approx(force * a**2 * (3 * LENGTH - a) / (6 * EI), rel=1e-3)
    assert markers["there"][0] == pytest.approx(a, abs=1e-6 * LENGTH)  # less its bending's shortening
    assert -markers["there"][2] == pytest.approx(force * a**3 / (3 * EI), rel=1e-3)


def frame_tip_displacement(a: float, b: float, psi: float, force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A planar frame clamped at the origin: an arm a along +x, a sharp corner, an arm b turned
    by psi; a small in-plane tip force. Castigliano's theorem with bending and axial energy:
    delta_j = int M m_j ds / EI + sum N n_j L / EA, m_j and n_j of a unit load along j.
    Returns the tip and its displacement (both in the plane)."""
    from scipy.integrate import simpson

    d2 = np.array([math.cos(psi), math.sin(psi)])
    tip = np.array([a, 0.0]) + b * d2
    arms = [(np.zeros(2), np.array([1.0, 0.0]), a), (np.array([a, 0.0]), d2, b)]
    delta = np.zeros(2)
    for j, unit in enumerate(np.eye(2)):
        for start, along, length in arms:
            s = np.linspace(0.0, length, 2001)
            r = tip - (start + s[:, None] * along)
            moment, unit_moment = r[:, 0] * force[1] - r[:, 1] * force[0], r[:, 0] * unit[1] - r[:, 1] * unit[0]
            delta[j] += simpson(moment * unit_moment, x=s) / EI + (force @ along) * (unit @ along) * length / EA
    return tip, delta


@pytest.mark.parametrize("psi_deg", [90, 120])
def test_a_frame_with_a_sharp_corner_matches_castigliano(psi_deg):
    """Two 50 mm arms meeting at a sharp rest corner (a bend of psi), at the default 2 mm edges.
    The curvature measures the turning angle, so the corner's stencil is as compliant as the
    wire it stands for: 0.09 % (90 degrees) and 0.12 % (120) off. With Bergou's 2 tan(phi/2) it
    was sec^4(psi/2) too stiff there, 4x and 16x: 1.8 % and 2.5 %, halving with the edges."""
    from bendit.pipeline import simulate_spec

    a = b = 0.05
    psi = math.radians(psi_deg)
    force = np.array([-1.0, 0.5]) * 1e-4 * EI / a**2
    tip, delta = frame_tip_displacement(a, b, psi, force)
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [a, 0, 0], [*tip, 0]]}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "markers": [{"name": "tip", "rod": "w", "s": 1.0}],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": [*force, 0]}]}]}
    moved = np.array(simulate_spec(spec)["poses"][0]["markers"]["tip"])[:2] - tip
    assert np.linalg.norm(moved - delta) / np.linalg.norm(delta) < 3e-3, (moved, delta)


def frame_out_of_plane_deflection(a: float, b: float, psi: float, force: float) -> float:
    """The frame of frame_tip_displacement under a tip force across its plane (-z): arm b only
    bends, arm a bends under F (u + b cos psi) and twists under F b sin psi (Castigliano)."""
    bend = b**3 + (a + b * math.cos(psi)) ** 3 - (b * math.cos(psi)) ** 3
    return force * (bend / (3 * EI) + a * (b * math.sin(psi)) ** 2 / GJ)


def out_of_plane_frame_error(psi_deg: float, segment: float) -> float:
    from bendit.pipeline import simulate_spec
    from bendit.spec import normalize_spec

    a = b = 0.05
    psi, force = math.radians(psi_deg), 1e-5
    tip = [a + b * math.cos(psi), b * math.sin(psi), 0.0]
    spec = normalize_spec({
        "bendit_spec": 1, "material": MATERIAL,
        "rods": [{"name": "w", "points": [[0, 0, 0], [a, 0, 0], tip], "segment_length": segment}],
        "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
        "markers": [{"name": "tip", "rod": "w", "s": 1.0}],
        "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": [0, 0, -force]}]}]})
    moved = -simulate_spec(spec)["poses"][0]["markers"]["tip"][2]
    return moved / frame_out_of_plane_deflection(a, b, psi, force) - 1


@pytest.mark.parametrize("psi_deg", [60, 90, 120, 150])
def test_a_sharp_corner_loaded_across_its_plane_converges_at_second_order(psi_deg):
    """A relative turn of the arms about one arm's axis is twist on that arm's side of the corner
    and bending on the other's: the corner's stencil takes its two half edges in series, each in
    its own frame (StencilHalves). Measured +8.5e-5 (90 degrees) and +2.4e-4 (120) at 2 mm edges,
    a quarter of that at 1 mm (-5.2e-4 and -1.7e-4 before the clamp's wall shares). Taken as
    twist plus a turn of the curvature vector it had been 1 % and 2 % too stiff, halving with
    the edges."""
    coarse, fine = out_of_plane_frame_error(psi_deg, 0.002), out_of_plane_frame_error(psi_deg, 0.001)
    if psi_deg == 60:  # 3.6e-6 and 3.2e-6: the h^2 term nearly cancels, below what halves cleanly
        assert abs(coarse) < 1e-5 and abs(fine) < 1e-5, (coarse, fine)
    else:
        assert abs(coarse) < 1e-3 and abs(fine) < 0.3 * abs(coarse), (coarse, fine)


def out_of_plane_frame_stress(psi_deg: float, first_arm: float) -> tuple[np.ndarray, float, float]:
    """The frame of out_of_plane_frame_error (arms first_arm and 50 mm, 2 mm edges) under a tip
    force across its plane: the per-node stress ratios, and beam theory's at the corner (arm b's
    root: bending F b; arm a there bends by F b cos psi and twists by F b sin psi, less) and at the
    wall (bending F (a + b cos psi), twist F b sin psi)."""
    from bendit.pipeline import simulate_spec

    a, b, force, psi = first_arm, 0.05, 1e-3, math.radians(psi_deg)
    tip = [a + b * math.cos(psi), b * math.sin(psi), 0.0]
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [a, 0, 0], tip], "segment_length": 0.002}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": [0, 0, -force]}]}]}
    ratio = np.array(simulate_spec(spec)["poses"][0]["stress_ratio"]["w"])
    unit = RADIUS / (EI / E_YOUNG) / MATERIAL["yield_strength"]  # r / (I sigma_y)
    bend, twist = force * (a + b * math.cos(psi)), force * b * math.sin(psi)
    return ratio, force * b * unit, math.sqrt(bend**2 + 0.75 * twist**2) * unit


@pytest.mark.parametrize("psi_deg", [90, 120])
def test_a_sharp_corner_loaded_across_its_plane_reads_its_peak_stress(psi_deg):
    """The corner's moment is read on both its half edges, each in its own frame: arm b's root
    carries pure bending F b, the largest stress. Read as the stencil's strains carry it, the
    corner had shown 0.77 (90 degrees) and 0.56 (120) of it, the unsafe side."""
    ratio, corner, wall = out_of_plane_frame_stress(psi_deg, 0.05)
    assert ratio[25] == pytest.approx(corner, rel=1e-3)
    assert ratio[0] == pytest.approx(wall, rel=1e-3)


@pytest.mark.parametrize("psi_deg", [90, 120])
def test_a_clamps_wall_a_node_from_a_sharp_corner_reads_near_its_stress(psi_deg):
    """The wall's load is extrapolated from the two nearest stencils, both read on the edge they
    share and turned into the rigid edge's frame; the lever turns at the corner, so it reads a
    few per cent high (measured 3.9 % at 90 degrees, 6.5 % at 120). Mixing the corner's two
    frames it reads 2.3 and 2.8 times the stress."""
    ratio, corner, wall = out_of_plane_frame_stress(psi_deg, 0.002)
    assert 1.0 <= ratio[0] / wall < 1.08
    assert ratio[1] == pytest.approx(corner, rel=1e-3)


def test_a_corners_half_edges_carry_their_own_axial_force():
    """An L frame, arm a 10 mm along x and arm b 40 mm along y, pulled along b with a small side
    load: at the corner arm b's half edge carries the 1 N tension and its bending, arm a's no
    tension. Each half edge reads its own edge's axial force; their mean had read the corner
    46 % low whatever the edge length."""
    from bendit.pipeline import simulate_spec

    force = np.array([-0.005, 1.0, 0.0])
    corner, tip = [0.01, 0.0, 0.0], [0.01, 0.04, 0.0]
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], corner, tip], "segment_length": 0.002}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": force.tolist()}]}]}
    pose = simulate_spec(spec)["poses"][0]
    x = np.array(pose["points"]["w"])
    n = 5  # the corner node
    t = (x[n + 1] - x[n]) / np.linalg.norm(x[n + 1] - x[n])
    moment = np.cross(x[-1] - x[n], force)
    twist = moment @ t
    bend = np.linalg.norm(moment - twist * t)
    inertia = EI / E_YOUNG
    normal = bend * RADIUS / inertia + abs(force @ t) / AREA
    sigma = math.hypot(normal, math.sqrt(3) * twist * RADIUS / (2 * inertia))
    assert pose["stress_ratio"]["w"][n] == pytest.approx(sigma / MATERIAL["yield_strength"], rel=1e-3)


@pytest.mark.parametrize("edges", [60, 120])
def test_a_ring_closed_by_a_joint_matches_castigliano_under_a_diametral_load(edges):
    """A 30 mm ring, its end joined to its start, clamped at the bottom and pushed down at the
    top: by symmetry a free ring under two opposite forces, which shortens its diameter by
    (pi/4 - 2/pi) F R^3 / EI (bending only; the axial part is ~1e-4 of it). Measured 0.30 % and
    0.06 % off at 60 and 120 edges."""
    from bendit.pipeline import simulate_spec

    radius, force = 0.03, 1e-3
    angles = np.linspace(-math.pi / 2, 1.5 * math.pi, edges + 1)
    points = [[radius * math.cos(a), radius * (1 + math.sin(a)), 0.0] for a in angles]
    points[-1] = points[0]
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "r", "points": points, "segment_length": 2 * math.pi * radius / edges}],
            "joints": [{"a": {"rod": "r", "end": "end"}, "b": {"rod": "r", "end": "start"}}],
            "supports": [{"rod": "r", "s": 0.0, "type": "clamp"}],
            "markers": [{"name": "top", "rod": "r", "s": 0.5}],
            "poses": [{"name": "p", "loads": [{"rod": "r", "s": 0.5, "force": [0, -force, 0]}]}]}
    pose = simulate_spec(spec)["poses"][0]
    shortening = 2 * radius - pose["markers"]["top"][1]
    reference = (math.pi / 4 - 2 / math.pi) * force * radius**3 / EI
    assert abs(shortening / reference - 1) < 4e-3 * (60 / edges) ** 2


def heavy_elastica_tip(lam: float) -> tuple[float, float]:
    """Cantilever clamped at s = 0 along +x under its own weight q along -z, lam = q L^3/EI.

    The moment of the wire beyond s, EI theta' = -q int_s^L (x(t) - x(s)) dt, differentiated:
    theta'' = lam (1 - s) cos(theta) (s in units of L), theta(0) = 0, theta'(1) = 0. Returns
    (x, z)(1) / L, by continuation in lam from the linear solution.
    """
    s = np.linspace(0.0, 1.0, 401)

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    y = np.vstack([np.zeros_like(s), np.zeros_like(s), s, np.zeros_like(s)])
    for a in np.linspace(0.0, lam, 1 + int(math.ceil(lam / 0.5)))[1:]:
        def rhs(t, v, a=a):
            return np.vstack([v[1], a * (1 - t) * np.cos(v[0]), np.cos(v[0]), np.sin(v[0])])

        sol = solve_bvp(rhs, bc, s, y, tol=1e-10, max_nodes=200000)
        assert sol.success, sol.message
        s, y = sol.x, sol.y
    return float(y[2, -1]), float(y[3, -1])


@pytest.mark.parametrize("length, segment", [(1.7, None), (1.0, 0.0005)])
def test_a_long_wire_hanging_under_its_weight_matches_the_heavy_elastica(length, segment):
    """Through simulate, as a user writes it: a long thin wire (q L^3/EI = 29 at 1.7 m) swings
    down past 60 degrees at its tip. Plain Newton's steps did not get there from the straight
    wire within 100 iterations per load step, and on 2,000 edges of 0.5 mm the residual that
    round-off leaves (1e-6) stayed above the solver's floor: both results had failed."""
    from bendit.pipeline import simulate_spec

    rod = {"name": "w", "points": [[0, 0, 0], [length, 0, 0]]}
    if segment:
        rod["segment_length"] = segment
    spec = {"bendit_spec": 1, "material": MATERIAL, "gravity": [0, 0, -9.81], "rods": [rod],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "markers": [{"name": "tip", "rod": "w", "s": 1.0}], "poses": [{"name": "hung"}]}
    result = simulate_spec(spec)
    assert result["status"] == "converged"
    tip = np.array(result["poses"][0]["markers"]["tip"])
    x, z = heavy_elastica_tip(DENSITY * AREA * 9.81 * length**3 / EI)
    assert z < -0.3  # far into the nonlinear range
    assert np.hypot(tip[0] / length - x, tip[2] / length - z) < 1e-3, (tip / length, (x, z))


# ---------------------------------------------------------------------------------------
# a curved cantilever: rest curvature, and bending coupled to twist


def quarter_circle_tip_displacement(radius: float, force: np.ndarray) -> np.ndarray:
    """Tip displacement of a quarter-circle cantilever (Castigliano, as in Roark's formulas for
    curved beams): the arc (R sin p, R (1 - cos p), 0), p in [0, pi/2], clamped at p = 0 along
    +x, a small force at the tip. In the plane the tip load bends (M = r x F) and pulls along the
    wire (N = F.t); out of it the moment splits into bending F R cos p and torsion F R (1 - sin p):
        delta_z = F R^3 (pi / (4 EI) + (3 pi / 4 - 2) / GJ).
    """
    fx, fy, fz = force
    r3 = radius**3
    # in-plane: M_z = r_x F_y - r_y F_x with r = tip - p = R (1 - sin p, cos p); integrals over p
    dx = (fx * math.pi / 4 - fy / 2) * r3 / EI + (fx * math.pi / 4 + fy / 2) * radius / EA
    dy = (-fx / 2 + fy * (3 * math.pi / 4 - 2)) * r3 / EI + (fx / 2 + fy * math.pi / 4) * radius / EA
    dz = fz * r3 * (math.pi / (4 * EI) + (3 * math.pi / 4 - 2) / GJ)
    return np.array([dx, dy, dz])


@pytest.mark.parametrize("direction", [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                         ids=["in-plane-x", "in-plane-y", "out-of-plane"])
def test_a_quarter_circle_cantilever_matches_castigliano(direction):
    """A wire with rest curvature: 100 edges on a 30 mm quarter circle, a small tip load
    (linear response). Out of the plane a fifth of the deflection is twist, so this checks the
    twist of a curved rest shape as well as its bending (measured 2.7e-4 off, falling as h^2:
    4.1e-3 at 25 edges, 6.5e-5 at 200; in the plane 1.2e-4 along x, 4.6e-4 along y)."""
    radius, n_edges = 0.03, 100
    phi = np.linspace(0.0, math.pi / 2, n_edges + 1)
    pts = np.c_[radius * np.sin(phi), radius * (1 - np.cos(phi)), np.zeros_like(phi)]
    model = _native.Model(MATERIAL, [pts], [], [(0, 0, "clamp")], [])
    force = 1e-4 * EI / radius**2 * np.asarray(direction, float)
    _, x = solve_converged(model, tip_loaded_params(model, force))
    moved, reference = x[-1] - pts[-1], quarter_circle_tip_displacement(radius, force)
    assert np.linalg.norm(moved - reference) < 1e-3 * np.linalg.norm(reference), (moved, reference)


# ---------------------------------------------------------------------------------------
# prescribed clamp motion: pure bending and pure torsion


def doubly_clamped_model(n_edges: int, free_length: float = LENGTH):
    """Straight rod from x = 0 to free_length, clamped at both ends."""
    h = free_length / n_edges
    pts = straight_points(n_edges, free_length)
    model = _native.Model(MATERIAL, [pts], [], [(0, 0, "clamp"), (0, n_edges, "clamp")], [])
    return model, h


def end_stencil_shares(n_edges: int) -> np.ndarray:
    """Each interior node's Voronoi length over h on a rod clamped at both ends: the nodes
    beside the rigid clamp edges count those whole and most of the next edge (1 + s), the next
    nodes the rest of it and half the edge after (1.5 - s), the others half of each edge (1);
    s = _native.NEAR_WALL_SHARE (Model::place_halves)."""
    share = _native.NEAR_WALL_SHARE
    shares = np.ones(n_edges - 1)
    shares[[0, -1]] = 1 + share
    shares[[1, -2]] = 1.5 - share
    return shares


def pure_moment(n_edges: int, phi: float):
    """A rod clamped at both ends, its end clamp turned by phi in the xy plane and moved to
    where a uniform moment puts it: a polygon of equal edges h whose discrete curvature
    2 tan(psi_k / 2) / l_k is the same at every interior node k (l_k of end_stencil_shares).
    Returns the model, the solved state, its params, the node positions and that polygon."""
    model, h = doubly_clamped_model(n_edges)
    n = model.num_nodes
    shares = end_stencil_shares(n_edges)

    def turns(psi: float) -> np.ndarray:
        return 2 * np.arctan(shares * math.tan(psi / 2))

    psi = brentq(lambda p: turns(p).sum() - phi, 0.0, 2 * phi / n_edges)
    angles = np.r_[0.0, np.cumsum(turns(psi))]
    arc = np.zeros((n, 3))
    arc[1:, 0] = np.cumsum(h * np.cos(angles))
    arc[1:, 1] = np.cumsum(h * np.sin(angles))
    arc += model.rest_positions[0]
    rest = model.rest_state()
    q = rest.q.copy()
    # initial guess: interior nodes on a circle of 70 % of the curvature; clamp at the arc
    guess_angles = 0.7 * angles
    guess = np.zeros((n, 3))
    guess[1:, 0] = np.cumsum(h * np.cos(guess_angles))
    guess[1:, 1] = np.cumsum(h * np.sin(guess_angles))
    guess += model.rest_positions[0]
    guess[-2:] = arc[-2:]
    q[: 3 * n] = guess.reshape(-1)
    params = model.default_params()
    state, x = solve_converged(model, params, model.moved_state(rest, q))
    return model, state, params, x, arc


def end_clamp_force(n_edges: int, phi: float) -> float:
    """The net force on the pure-moment rod's end clamp, over its moment / L."""
    model, state, params, _, _ = pure_moment(n_edges, phi)
    n = model.num_nodes
    force, _, _ = clamp_reaction(model, state, params, [n - 1, n - 2], model.num_edges - 1)
    return float(np.linalg.norm(force)) / (EI * phi / LENGTH**2)


@pytest.mark.parametrize("phi", [0.3, math.pi / 2, 3.0])
def test_pure_end_moment_gives_circular_arc(phi):
    model, state, params, x, arc = pure_moment(100, phi)
    n = model.num_nodes
    # the prescribed clamp is held
    assert np.allclose(x[-2:], arc[-2:], rtol=0, atol=1e-15)

    # to second order in h: the stencils beside the rigid clamp edges differ from the others
    # (measured 6e-10 L at phi = 0.3, 8e-7 L at phi = 3)
    assert np.allclose(x, arc, rtol=0, atol=1e-5 * LENGTH)
    # the bent nodes on a circle to second order (the two beside each wall turn by their own
    # lengths, 1.9 h and 0.6 h: off it by about (s - 1/2) h^2 / R, 4e-4 R at phi = 3):
    # circumcentre of the first, middle and last of them (the rigid clamp edges run along its
    # tangents)
    h, radius = LENGTH / 100, LENGTH / phi
    x = x[1:-1]
    a, b, c = x[0, :2], x[len(x) // 2, :2], x[-1, :2]
    d = 2 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
    centre = np.array([
        (a @ a * (b[1] - c[1]) + b @ b * (c[1] - a[1]) + c @ c * (a[1] - b[1])) / d,
        (a @ a * (c[0] - b[0]) + b @ b * (a[0] - c[0]) + c @ c * (b[0] - a[0])) / d,
    ])
    radii = np.linalg.norm(x[:, :2] - centre, axis=1)
    assert np.max(np.abs(x[:, 2])) < 1e-12
    assert np.max(np.abs(radii / radii.mean() - 1)) < (_native.NEAR_WALL_SHARE - 0.5) * (h / radius) ** 2
    assert abs(radii.mean() / (LENGTH / phi) - 1) < 1e-3

    # reactions: moment EI phi / L at both clamps, no net force to second order in h (measured
    # up to 1.8e-4 m / L at phi = 3; h^2 / L^2 = 1e-4)
    m_ref = EI * phi / LENGTH
    e_last = model.num_edges - 1
    f_end, m_end, t_end = clamp_reaction(model, state, params, [n - 1, n - 2], e_last)
    f_start, m_start, t_start = clamp_reaction(model, state, params, [0, 1], 0)
    assert np.linalg.norm(f_end) < 1e-3 * m_ref / LENGTH
    assert np.linalg.norm(f_start) < 1e-3 * m_ref / LENGTH
    assert abs(abs(m_end[2]) / m_ref - 1) < 5e-3, m_end[2] / m_ref
    assert abs(m_start[2] + m_end[2]) < 1e-6 * m_ref
    assert np.linalg.norm(m_end[:2]) < 1e-6 * m_ref
    assert abs(t_end) < 1e-6 * m_ref and abs(t_start) < 1e-6 * m_ref


def test_pure_moment_clamp_force_vanishes_with_the_edge_length():
    """The net clamp force the tolerances above allow is discretisation error: it falls by more
    than h^2 (measured about 8x per halving of h)."""
    forces = [end_clamp_force(n, 3.0) for n in (50, 100, 200)]
    assert forces[1] < forces[0] / 4 and forces[2] < forces[1] / 4, forces


@pytest.mark.parametrize("theta", [0.1, 1.0, -2.0])
def test_torsion_of_straight_rod(theta):
    n_edges = 100
    model, _ = doubly_clamped_model(n_edges)
    rest = model.rest_state()
    q = rest.q.copy()
    e_last = model.num_edges - 1
    q[3 * model.num_nodes + e_last] = theta
    state = model.moved_state(rest, q)
    params = model.default_params()
    state, x = solve_converged(model, params, state)
    assert np.allclose(x, model.rest_positions, rtol=0, atol=1e-12)
    _, _, torque_end = clamp_reaction(model, state, params, [model.num_nodes - 1], e_last)
    _, _, torque_start = clamp_reaction(model, state, params, [0], 0)
    reference = GJ * theta / LENGTH
    assert abs(torque_end / reference - 1) < 5e-3, torque_end / reference
    assert abs(torque_start / reference + 1) < 5e-3
    # the twist is uniform along the rod: each node's twist over its Voronoi length
    angles = state.q[3 * model.num_nodes:]
    assert np.allclose(np.diff(angles), theta * end_stencil_shares(n_edges) / n_edges, rtol=1e-6, atol=0)


@pytest.mark.parametrize("segment", [0.002, 0.001])
def test_a_torque_at_a_free_end_twists_the_wire_to_its_end(segment):
    """A 30 mm cantilever twisted by a couple of two cables on ±5 mm standoffs at its free tip:
    the tip turns by T L / GJ, read from the cables' lengths. The end edge's frame had turned as
    the wire half an edge in: too stiff by h/(2L), 3.3 % at 2 mm edges, 1.7 % at 1 mm."""
    from bendit.pipeline import simulate_spec

    length, arm, far = 0.03, 0.005, 10.0
    torque = 1e-3 * GJ / length
    tension = torque / (2 * arm)
    cables = [{"name": f"c{k}", "attach": {"rod": "w", "s": 1.0, "offset": [0, 0, side * arm]},
               "anchor": [length, -side * far, side * arm]} for k, side in ((1, 1), (2, -1))]
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [length, 0, 0]], "segment_length": segment}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}], "cables": cables,
            "poses": [{"name": "p", "tensions": {"c1": tension, "c2": tension}}]}
    pose = simulate_spec(spec)["poses"][0]
    for name in ("c1", "c2"):  # each standoff swings by arm * phi towards its far anchor
        turned = (far - pose["cable_lengths"][name]) / arm
        assert turned / (torque * length / GJ) - 1 == pytest.approx(0, abs=1e-5), name


# ---------------------------------------------------------------------------------------
# helical coil spring


def open_coil_stiffness(coil_radius, pitch_angle, wire_length):
    """Axial stiffness of an open-coiled helical spring under an axial load W through the
    coil axis (Wahl, Mechanical Springs, 2nd ed. 1963, ch. 'open-coiled helical springs';
    also Timoshenko, Strength of Materials I, sec. 'open-coiled helical spring').
    Each wire section carries the moment W R about the horizontal tangent direction, i.e. a
    torque T = W R cos(a) and a bending moment M = W R sin(a); with the axial force W sin(a)
    along the wire, Castigliano gives
        delta = W R^2 l (cos^2 a / GJ + sin^2 a / EI) + W l sin^2 a / EA,
    l the wire length (= 2 pi R n / cos a). Transverse shear is neglected (as in the rod model).
    """
    ca, sa = math.cos(pitch_angle), math.sin(pitch_angle)
    compliance = coil_radius**2 * wire_length * (ca**2 / GJ + sa**2 / EI) + wire_length * sa**2 / EA
    return 1.0 / compliance


@pytest.mark.parametrize("pitch_deg", [5.0, 30.0])
def test_helical_coil_axial_stiffness(pitch_deg):
    alpha = math.radians(pitch_deg)
    coil_radius, turns, per_turn = 3e-3, 5, 48
    t = np.linspace(0.0, 2 * math.pi * turns, turns * per_turn + 1)
    helix = np.c_[coil_radius * np.cos(t), coil_radius * np.sin(t),
                  coil_radius * math.tan(alpha) * t]
    # a stiff radial arm from the last coil point to the axis carries the load onto the axis
    arm_edges = 4
    s = np.linspace(0.0, 1.0, arm_edges + 1)[1:, None]
    arm = (1 - s) * helix[-1] + s * np.array([0.0, 0.0, helix[-1, 2]])
    pts = np.vstack([helix, arm])
    model = _native.Model(MATERIAL, [pts], [], [(0, 0, "clamp")], [])
    params = model.default_params()
    k = params.edge_stiffness.copy()
    k[-arm_edges:] *= 1e3
    params.edge_stiffness = k
    w = 1e-2  # N, small: linear response (deflection ~ 1e-4 of the coil height)
    f = np.zeros((model.num_nodes, 3))
    f[-1, 2] = w
    params.node_forces = f
    _, x = solve_converged(model, params)
    delta = x[-1, 2] - pts[-1, 2]
    # The clamp holds the first edge: the spring starts at its midpoint (half an edge of wire
    # less); the stiff arm corner takes another half edge out of the coil.
    edge = np.linalg.norm(helix[1] - helix[0])
    wire_length = edge * (len(helix) - 1) - edge
    reference = open_coil_stiffness(coil_radius, alpha, wire_length)
    error = abs((w / delta) / reference - 1)
    assert error < 5e-3, f"pitch {pitch_deg} deg: stiffness error {error:.2e}"  # 0.11-0.12 %


# ---------------------------------------------------------------------------------------
# joints


def curved_rod_points(n_edges: int) -> np.ndarray:
    """A non-planar rest shape, so that bending, twist and rest curvature cross the joint."""
    t = np.linspace(0.0, 1.0, n_edges + 1)
    return np.c_[LENGTH * t, 0.02 * np.sin(2.5 * t), 0.015 * t**2]


def straight_rod_points(n_edges: int) -> np.ndarray:
    return straight_points(n_edges, LENGTH)


def joint_reference_and_split(points: np.ndarray, reverse: bool, scale: float = 1.0):
    """Equilibrium of a clamped rod with a 3D tip load, and of the same rod cut into two
    rods joined end-to-start (or end-to-end, the second rod reversed). Returns both node
    arrays in the single rod's node order."""
    cut = 17
    load = scale * np.array([0.3, -1.2, 0.8]) * EI / LENGTH**2

    single = _native.Model(MATERIAL, [points], [], [(0, 0, "clamp")], [])
    _, x_single = solve_converged(single, tip_loaded_params(single, load), tol=1e-10)

    a, b = points[: cut + 1], points[cut:]
    if reverse:
        rods, joint, tip = [a, b[::-1].copy()], (0, True, 1, True), (1, 0)
    else:
        rods, joint, tip = [a, b], (0, True, 1, False), (1, len(b) - 1)
    split = _native.Model(MATERIAL, rods, [joint], [(0, 0, "clamp")], [])
    assert split.num_nodes == single.num_nodes
    params = split.default_params()
    f = np.zeros((split.num_nodes, 3))
    f[split.rod_nodes(tip[0])[tip[1]]] = load
    params.node_forces = f
    _, x_split = solve_converged(split, params, tol=1e-10)
    second = list(split.rod_nodes(1))
    order = list(split.rod_nodes(0)) + (second[1:] if not reverse else second[::-1][1:])
    return x_single, x_split[order]


# The curved case is a regression test: rest frames must be transported across joints. With
# each rod's frame started at any_normal(t), the rest twist across this joint was 3.09 rad (2.40
# reversed) and the averaged-frame curvature kb.(m2e+m2f)/2 shrank the joint's bending stiffness
# by cos^2(beta/2) = 0.0008 (0.13): a near-hinge, 0.32 L (0.02 L) off the continuous rod.
@pytest.mark.parametrize("shape", [straight_rod_points, curved_rod_points], ids=["straight", "curved"])
@pytest.mark.parametrize("reverse", [False, True], ids=["end_to_start", "end_to_end_reversed"])
def test_joint_matches_continuous_rod(shape, reverse):
    points = shape(40)
    x_single, x_split = joint_reference_and_split(points, reverse)
    assert np.max(np.linalg.norm(x_single - points, axis=1)) > 0.2 * LENGTH  # large deflection
    diff = np.max(np.abs(x_split - x_single)) / LENGTH
    assert diff < 1e-9, f"joint vs continuous rod: {diff:.2e} L"


# ---------------------------------------------------------------------------------------
# pinned supports


def test_pinned_pinned_beam_solves_or_reports_instability():
    """Pins fix positions only. A straight rod between two pins still has a zero-energy
    rigid spin about its axis (all edge angles together), so the Hessian is singular: the
    solver must either return the correct equilibrium or say it is not stable, never garbage."""
    n_edges = 100
    pts = straight_points(n_edges, LENGTH)
    model = _native.Model(MATERIAL, [pts], [], [(0, 0, "pin"), (0, n_edges, "pin")], [])
    p = 1e-3 * EI / LENGTH**2
    params = model.default_params()
    f = np.zeros((model.num_nodes, 3))
    f[n_edges // 2, 1] = -p
    params.node_forces = f
    report, state, x = solve(model, params)
    assert np.all(np.isfinite(state.q))
    if report.converged:
        reference = p * LENGTH**3 / (48 * EI)
        assert abs(-x[n_edges // 2, 1] / reference - 1) < 5e-3
        # pins carry no moment: the end slopes are free, ~ P L^2 / 16 EI
        slope = (x[1, 1] - x[0, 1]) / (x[1, 0] - x[0, 0])
        assert abs(-slope / (p * LENGTH**2 / (16 * EI)) - 1) < 2e-2
    else:
        assert report.message


def test_single_pin_is_a_mechanism():
    """One pin cannot hold a rod against a transverse load: no stable equilibrium exists at
    the rest configuration. The solver must not claim a stable solution there."""
    n_edges = 50
    pts = straight_points(n_edges, LENGTH)
    model = _native.Model(MATERIAL, [pts], [], [(0, 0, "pin")], [])
    params = tip_loaded_params(model, [0.0, -1e-3, 0.0])
    report, state, x = solve(model, params)
    assert np.all(np.isfinite(state.q))
    if report.converged:
        # the only equilibria hang the rod along the load from the pin
        direction = (x[-1] - x[0]) / np.linalg.norm(x[-1] - x[0])
        assert abs(direction[1]) > 1 - 1e-6
        assert not report.stable or direction[1] < 0
    else:
        assert report.message


def test_euler_buckling_is_reported_unstable():
    """Straight rod clamped at one end, axial compressive tip load along the rod axis: the
    straight configuration is an equilibrium for any load; it is stable below the Euler load
    pi^2 EI / (4 L^2) and unstable above it."""
    model, _ = cantilever_model(60)
    critical = math.pi**2 * EI / (4 * LENGTH**2)
    below = tip_loaded_params(model, [-0.9 * critical, 0.0, 0.0])
    report, _, x = solve(model, below)
    assert report.converged and report.stable
    assert np.max(np.abs(x[:, 1:])) < 1e-12
    above = tip_loaded_params(model, [-1.1 * critical, 0.0, 0.0])
    report, _, x = solve(model, above)
    assert np.all(np.isfinite(x))
    if report.converged:
        # either it found the straight (unstable) branch and said so, or a buckled one
        straight = np.max(np.abs(x[:, 1:])) < 1e-9
        assert (straight and not report.stable) or (not straight)


@pytest.mark.parametrize("length", [0.05, 0.1, 0.2])
def test_a_spec_cantilever_at_the_default_segment_length_matches_beam_theory(length):
    """Through the spec, as a user writes it: the rod starts at its clamp. Second order in h:
    0.4 % at the 50 mm rod's 25 edges, 0.1 % at 100 mm; with the wall half an edge into the
    wire this was 3 % (100 mm) to 6 % (50 mm) too stiff."""
    from bendit.pipeline import simulate_spec

    force = 1e-4 * EI / length**2
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [length, 0, 0]]}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "markers": [{"name": "tip", "rod": "w", "s": 1.0}],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": [0, 0, -force]}]}]}
    tip = simulate_spec(spec)["poses"][0]["markers"]["tip"]
    assert abs(-tip[2] / (force * length**3 / (3 * EI)) - 1) < 5e-3


@pytest.mark.parametrize("length", [0.05, 0.1])
def test_a_cantilevers_root_stress_is_read_at_the_wall(length):
    """The root of a tip-loaded cantilever carries sigma = F L r / I, the wire's largest stress.
    A stencil carries the moment at its node, and the nearest sits an edge from the wall: it read
    2 % (100 mm) to 4 % (50 mm) low at the default 2 mm edges. The clamp node now reports the
    moment extrapolated to the wall from the two nearest stencils."""
    from bendit.pipeline import simulate_spec

    force = 1e-4 * EI / length**2
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [length, 0, 0]]}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": [0, 0, -force]}]}]}
    pose = simulate_spec(spec)["poses"][0]
    root = force * length * RADIUS / (EI / E_YOUNG) / MATERIAL["yield_strength"]
    assert pose["stress_ratio"]["w"][0] == pytest.approx(root, rel=1e-3)
    assert pose["max_stress_ratio"] == pytest.approx(root, rel=1e-3)


@pytest.mark.parametrize("pull", [100.0, -1.0])
def test_an_axial_force_gives_force_over_area(pull):
    """A wire pulled (or pushed, below its buckling load) along its axis: sigma_v = |F| / A.
    The ratio counted bending and torsion only and read 0."""
    from bendit.pipeline import simulate_spec

    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [LENGTH, 0, 0]]}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": [pull, 0, 0]}]}]}
    pose = simulate_spec(spec)["poses"][0]
    expected = abs(pull) / AREA / MATERIAL["yield_strength"]
    assert pose["stable"]
    assert pose["max_stress_ratio"] == pytest.approx(expected, rel=1e-6)
    assert min(pose["stress_ratio"]["w"][1:-1]) == pytest.approx(expected, rel=1e-6)  # all along


def test_bending_and_tension_add_where_they_share_a_sign():
    """A cantilever pulled by P along its axis with a small transverse tip load F (a beam-tie):
    the root moment is F tanh(kL) / k, k = sqrt(P / EI), and the root's normal stress
    P / A + M r / I, here half of it from each. Without the axial term it read half."""
    from bendit.pipeline import simulate_spec

    pull = 2.0
    k = math.sqrt(pull / EI)
    transverse = pull * RADIUS / 4 * k / math.tanh(k * LENGTH)  # M r / I = P / A
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [LENGTH, 0, 0]]}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": [pull, 0, -transverse]}]}]}
    pose = simulate_spec(spec)["poses"][0]
    moment = transverse * math.tanh(k * LENGTH) / k
    root = (pull / AREA + moment * RADIUS / (EI / E_YOUNG)) / MATERIAL["yield_strength"]
    assert pose["max_stress_ratio"] == pytest.approx(root, rel=2e-3)


def test_an_unstable_equilibrium_is_noted_in_the_simulate_result():
    """A perfectly straight column past its buckling load stays straight by symmetry: Newton
    converges, the equilibrium is a saddle, and the result says so."""
    from bendit.pipeline import simulate_spec

    critical = math.pi**2 * EI / (4 * LENGTH**2)  # clamped-free
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [LENGTH, 0, 0]]}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "poses": [{"name": "below", "loads": [{"rod": "w", "s": 1.0, "force": [-0.5 * critical, 0, 0]}]},
                      {"name": "past", "loads": [{"rod": "w", "s": 1.0, "force": [-1.5 * critical, 0, 0]}]}]}
    result = simulate_spec(spec)
    assert result["status"] == "converged"
    assert [p["stable"] for p in result["poses"]] == [True, False]
    (note,) = result["notes"]
    assert "'past'" in note and "not stable" in note


@pytest.mark.parametrize("supports", [[("pin", 0.0), ("pin", 1.0)], [("pin", 0.0)]])
def test_a_spin_about_the_pins_is_neutral_not_unstable(supports):
    """A straight wire between two pins under a transverse load, or hanging from one pin, can
    spin about the line through its pins at no cost (between the pins its material frames turn
    while it keeps its sag: a round wire without rest curvature bends alike in every plane): its
    Hessian is singular, not indefinite. It had been reported unstable, with a note blaming
    compression past buckling."""
    from bendit.pipeline import simulate_spec

    hanging = len(supports) == 1
    force = [0, 0, -1e-3 * EI / LENGTH**2]
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [0, 0, -LENGTH] if hanging else [LENGTH, 0, 0]]}],
            "supports": [{"rod": "w", "s": s, "type": kind} for kind, s in supports],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0 if hanging else 0.5, "force": force}]}]}
    result = simulate_spec(spec)
    (pose,) = result["poses"]
    assert pose["converged"] and pose["stable"] and pose["neutral"]
    assert result["notes"] == []
    if not hanging:  # and the deflection is the simply supported beam's, P L^3 / (48 EI)
        sag = -min(z for _, _, z in pose["points"]["w"])
        assert sag == pytest.approx(-force[2] * LENGTH**3 / (48 * EI), rel=5e-3)


def _pinned_at_both_ends(points: list[list[float]], segment: float | None, loads: list | None = None) -> dict:
    from bendit.pipeline import simulate_spec

    rod = {"name": "w", "points": points, **({"segment_length": segment} if segment else {})}
    spec = {"bendit_spec": 1, "material": MATERIAL, "rods": [rod],
            "supports": [{"rod": "w", "s": 0.0, "type": "pin"}, {"rod": "w", "s": 1.0, "type": "pin"}],
            "poses": [{"name": "p", "loads": loads or []}]}
    return simulate_spec(spec)


def _arc(turn: float, radius: float = 0.05, n: int = 201) -> list[list[float]]:
    return [[radius * math.cos(a), radius * math.sin(a), 0.0] for a in np.linspace(0.0, turn, n)]


@pytest.mark.parametrize("segment", [None, 0.0025, 0.0015, 0.001, 0.0007, 0.0005, 0.0003])
@pytest.mark.parametrize("shape", ["semicircle", "L", "V"])
def test_a_bent_wire_between_two_pins_turns_about_them_at_no_cost(shape, segment):
    """Unloaded, a bent wire between two pins turns about the line through them freely: its
    Hessian is semi-definite with one zero mode, whose pivot round-off leaves at up to 1e-6 of
    its diagonal, of either sign. The pivots alone had called the semicircle unstable at some
    edge lengths (with a note about buckling) and the L and V positive definite."""
    points = {"semicircle": _arc(math.pi), "L": [[0, 0, 0], [0.05, 0, 0], [0.05, 0.05, 0]],
              "V": [[0, 0, 0], [0.05, 0, 0], [0.05 - 0.025, 0.05 * math.sin(math.radians(60)), 0]]}[shape]
    result = _pinned_at_both_ends(points, segment)
    (pose,) = result["poses"]
    assert pose["converged"] and pose["stable"] and pose["neutral"]
    assert not [note for note in result["notes"] if "stable" in note]


@pytest.mark.parametrize("down", [True, False])
def test_an_arch_between_two_pins_tips_over_under_a_crown_load_and_stands_under_a_pull(down):
    """Loaded at its crown, the semicircle's turn about its pins costs energy: a load towards
    its chord (pushing the arch over, as on an upturned pendulum) makes it unstable, one away
    from it (a hanging pendulum) stable; neither is neutral."""
    force = [0.0, -1e-3 if down else 1e-3, 0.0]
    result = _pinned_at_both_ends(_arc(math.pi), None, [{"rod": "w", "s": 0.5, "force": force}])
    (pose,) = result["poses"]
    assert pose["converged"] and not pose["neutral"]
    assert pose["stable"] is (not down)
    # It tips over about its pins, not by buckling: the note had blamed compression.
    assert pose["turns_about_supports"] is down
    notes = [note for note in result["notes"] if "not stable" in note]
    assert len(notes) == down and all("turn about its supports" in note for note in notes)


def test_a_column_past_its_euler_load_is_noted_as_buckling_not_as_turning():
    from bendit.pipeline import simulate_spec

    critical = math.pi**2 * EI / (4 * LENGTH**2)
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [LENGTH, 0, 0]], "segment_length": LENGTH / 60}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "poses": [{"name": "p", "loads": [{"rod": "w", "s": 1.0, "force": [-1.1 * critical, 0, 0]}]}]}
    result = simulate_spec(spec)
    (pose,) = result["poses"]
    assert pose["converged"] and not pose["stable"] and not pose["turns_about_supports"]
    assert any("buckling load" in note for note in result["notes"])


def _simulated_pose(rods: list[tuple[str, list]], supports: list[tuple[str, float, str]],
                    loads: list | None = None, gravity: list[float] | None = None,
                    segment: float | None = None) -> dict:
    from bendit.pipeline import simulate_spec

    material = MATERIAL if gravity else {**MATERIAL, "density": 0.0}
    spec = {"bendit_spec": 1, "material": material,
            "rods": [{"name": n, "points": p, **({"segment_length": segment} if segment else {})}
                     for n, p in rods],
            "supports": [{"rod": r, "s": s, "type": t} for r, s, t in supports],
            "poses": [{"name": "p", "loads": loads or []}], **({"gravity": gravity} if gravity else {})}
    (pose,) = simulate_spec(spec)["poses"]
    assert pose["converged"]
    return pose


_STRAIGHT = [[0, 0.2, 0], [0.1, 0.2, 0]]


@pytest.mark.parametrize("segment", [None, 0.0015, 0.001, 0.0007, 0.0005])
@pytest.mark.parametrize("case", ["two pinned wires", "semicircle on one pin", "straight wire on one pin"])
def test_several_motions_at_no_cost_are_neutral(case, segment):
    """Two pieces each between two pins, or a wire on a single pin (three free turns): round-off
    can leave several pivots negative; each free motion is found and held, and the rest of the
    Hessian is positive definite."""
    rods, supports = {
        "two pinned wires": ([("a", _STRAIGHT), ("b", [[0, 0.4, 0], [0.1, 0.4, 0]])],
                             [("a", 0, "pin"), ("a", 1, "pin"), ("b", 0, "pin"), ("b", 1, "pin")]),
        "semicircle on one pin": ([("a", _arc(math.pi))], [("a", 0, "pin")]),
        "straight wire on one pin": ([("a", _STRAIGHT)], [("a", 0, "pin")]),
    }[case]
    pose = _simulated_pose(rods, supports, segment=segment)
    assert pose["stable"] and pose["neutral"]


@pytest.mark.parametrize("segment", [None, 0.0007])
def test_a_motion_at_no_cost_beside_an_unstable_one_is_unstable(segment):
    # A straight wire between two pins (a free spin) beside a pinned arch pushed over at its crown:
    # the free spin's pivot had passed for the arch's negative one.
    pose = _simulated_pose([("a", _STRAIGHT), ("b", _arc(math.pi))],
                           [("a", 0, "pin"), ("a", 1, "pin"), ("b", 0, "pin"), ("b", 1, "pin")],
                           [{"rod": "b", "s": 0.5, "force": [0, -1e-3, 0]}], segment=segment)
    assert not pose["stable"] and not pose["neutral"]


@pytest.mark.parametrize("hanging", [True, False])
def test_an_arch_between_two_pins_swings_under_its_weight(hanging):
    """Its own weight makes the turn about the pins a pendulum: hanging below them it is stable
    (a soft motion the supports allow, not a neutral one), standing above them unstable."""
    points = [[x, -y if hanging else y, z] for x, y, z in _arc(math.pi)]
    pose = _simulated_pose([("a", points)], [("a", 0, "pin"), ("a", 1, "pin")], gravity=[0, -9.81, 0],
                           segment=0.0005)
    assert not pose["neutral"]
    assert pose["stable"] is hanging


def test_a_tendon_through_guides_listed_from_the_anchor_side_bends_the_wire_evenly():
    """A tendon on standoffs d below a straight cantilever, from an anchor at the root through
    guides listed from the anchor side (the spec's order) to the tip: it runs parallel to the
    wire, so it bends it by the uniform moment T d, tip deflection T d L^2 / (2 EI), and its
    route is the wire's length. Routed in the list's order from the tip (attach, first guide,
    ...) it had zig-zagged back to the root and out again: 0.16 m and 1.7 times the deflection."""
    from bendit.pipeline import simulate_spec

    d, tension = 0.004, 0.2
    arm = [0, 0, -d]
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "w", "points": [[0, 0, 0], [LENGTH, 0, 0]], "segment_length": 0.0025}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "cables": [{"name": "c", "attach": {"rod": "w", "s": 1.0, "offset": arm},
                        "guides": [{"rod": "w", "s": s, "offset": arm} for s in (0.25, 0.5, 0.75)],
                        "anchor": [0, 0, -d]}],
            "markers": [{"name": "tip", "rod": "w", "s": 1.0}],
            "poses": [{"name": "p", "tensions": {"c": tension}}]}
    pose = simulate_spec(spec)["poses"][0]
    assert -pose["markers"]["tip"][2] == pytest.approx(tension * d * LENGTH**2 / (2 * EI), rel=0.01)
    assert pose["cable_lengths"]["c"] == pytest.approx(LENGTH, rel=1e-3)


@pytest.mark.parametrize("turn_deg", [30.0, 60.0, 90.0, 135.0])
def test_an_arch_between_two_pins_swings_far_to_hang_along_gravity(turn_deg):
    """A semicircle between two pins with gravity turned about the line through them hangs
    along it: its crown's direction from that line is gravity's. Newton's turned edges had
    rebuilt the wire from its first pin, far off the second, on a large swing: 60 and 90
    degrees found no equilibrium (the CLI audit), 30 took 96 iterations."""
    turn = math.radians(turn_deg)
    g = 9.81 * np.array([0.0, math.cos(turn), math.sin(turn)])
    pose = _simulated_pose([("a", _arc(math.pi))], [("a", 0, "pin"), ("a", 1, "pin")], gravity=list(g),
                           segment=0.0025)
    assert pose["converged"] and pose["stable"]
    x = np.asarray(pose["points"]["a"])
    crown = x[np.argmax(np.hypot(x[:, 1], x[:, 2]))]
    assert math.degrees(math.atan2(crown[2], crown[1])) == pytest.approx(turn_deg, abs=1e-3)


@pytest.mark.parametrize("tilt_deg, edges", [(0.5, 50), (2.0, 200), (10.0, 100), (10.0, 200)])
def test_a_wire_on_one_pin_hangs_along_gravity(tilt_deg, edges):
    """A straight wire along the gravity it hangs in carries no moment: exact at any edge count.
    Newton had stopped at its round-off rule on a step whose residual had grown while it swung
    the wire on: 10 degrees read 10.07 at 100 edges and 10.10 at 200 (now 10.01 and 10.04). A
    smaller tilt in finer edges meets round-off (README, Known limits)."""
    g = 9.81 * np.array([math.cos(math.radians(tilt_deg)), 0.0, -math.sin(math.radians(tilt_deg))])
    pose = _simulated_pose([("w", [[0, 0, 0], [LENGTH, 0, 0]])], [("w", 0.0, "pin")], gravity=list(g),
                           segment=LENGTH / edges)
    x = np.asarray(pose["points"]["w"])
    hangs = math.degrees(math.atan2(-(x[-1, 2] - x[0, 2]), x[-1, 0] - x[0, 0]))
    assert hangs == pytest.approx(tilt_deg, rel=5e-3)


@pytest.mark.parametrize("edges", [30, 60])
def test_a_standoff_arm_inside_the_wire_turns_as_its_node_does(edges):
    """Two tip cables on 5 mm standoffs to anchors 10 m off bend a cantilever by a uniform
    moment M; two slack probe cables on standoffs at mid-span read their arm's turn, M (L/2)/EI.
    The arm had turned with the next edge's frame: h/L too far (3.3 % at 30 edges)."""
    from bendit.pipeline import simulate_spec

    d, far, moment = 0.005, 10.0, 1e-3 * EI / LENGTH
    half, pull = LENGTH / 2, moment / (2 * d)

    def cable(name, s, offset, anchor):
        return {"name": name, "attach": {"rod": "w", "s": s, "offset": offset}, "anchor": anchor}

    spec = {"bendit_spec": 1, "material": {**MATERIAL, "density": 0.0},
            "rods": [{"name": "w", "points": [[0, 0, 0], [LENGTH, 0, 0]], "segment_length": LENGTH / edges}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "cables": [cable("up", 1.0, [0, 0, d], [LENGTH + far, 0, d]),
                       cable("down", 1.0, [0, 0, -d], [LENGTH - far, 0, -d]),
                       cable("probe_up", 0.5, [0, 0, d], [half + far, 0, d]),
                       cable("probe_down", 0.5, [0, 0, -d], [half + far, 0, -d])],
            "poses": [{"name": "rest"}, {"name": "bent", "tensions": {"up": pull, "down": pull}}]}
    rest, bent = (pose["cable_lengths"] for pose in simulate_spec(spec)["poses"])
    # The upper arms lean towards +x, where the probes' anchors are: the upper probe shortens.
    turn = ((rest["probe_up"] - bent["probe_up"]) - (rest["probe_down"] - bent["probe_down"])) / (2 * d)
    assert turn == pytest.approx(moment * half / EI, rel=1e-3)
