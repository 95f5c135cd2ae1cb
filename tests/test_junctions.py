"""Three or more rod ends joined at one node: a T of a body and two arms against beam theory.

The junction is a rigid hub: each arm bends from it as a cantilever would from a wall, and a
moment passes from one arm to another without bending the third. Written as two pairwise
joints, the junction had counted the body's half edge in series with each arm's: the arms of a
symmetric T, whose moments cancel in the body, came out 1.5 h/L too soft (6 % at 2 mm edges
on 50 mm arms), and the mechanics depended on which pairs the spec named.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

_native = pytest.importorskip("bendit._native")

E_YOUNG, RADIUS, YIELD = 209e9, 0.5e-3, 1.6e9
MATERIAL = dict(youngs_modulus=E_YOUNG, shear_modulus=80e9, yield_strength=YIELD, density=7850.0,
                radius=RADIUS)
INERTIA = math.pi * RADIUS**4 / 4
EI, EA = E_YOUNG * INERTIA, E_YOUNG * math.pi * RADIUS**2
BODY, ARM, EDGES = 0.05, 0.05, 25  # lengths (m); edges per rod: 2 mm
FORCE = 0.1  # N: tip deflections about 1 % of the arm, in the linear range
BODY_LEFT, BODY_RIGHT, LEFT_RIGHT = (0, True, 1, False), (0, True, 2, False), (1, False, 2, False)


def _line(a, b):
    return np.linspace(a, b, EDGES + 1)


def tee(joints, left_force=FORCE, right_force=FORCE):
    """Body up the z axis from a clamp at the origin, arms along -x and +x from its top; tip
    forces down. Returns the model and its equilibrium's node positions."""
    top = np.array([0, 0, BODY])
    rods = [_line([0, 0, 0], top), _line(top, top - [ARM, 0, 0]), _line(top, top + [ARM, 0, 0])]
    model = _native.Model(MATERIAL, rods, list(joints), [(0, 0, "clamp")], [])
    params = model.default_params()
    forces = np.zeros((model.num_nodes, 3))
    forces[model.rod_nodes(1)[-1], 2] = -left_force
    forces[model.rod_nodes(2)[-1], 2] = -right_force
    params.node_forces = forces
    state = model.rest_state()
    report = _native.StaticSolver(model).solve(params, state, 100, 1e-10)
    assert report.converged and report.stable, report.message
    return model, params, state, state.positions(model.num_nodes)


def _drop(model, x, rod):
    """How far an arm's tip sinks below the junction (the body's top)."""
    return x[model.rod_nodes(0)[-1], 2] - x[model.rod_nodes(rod)[-1], 2]


def test_the_arms_of_a_symmetric_tee_bend_as_cantilevers_from_the_junction():
    model, _, _, x = tee([BODY_LEFT, BODY_RIGHT])
    reference = FORCE * ARM**3 / (3 * EI)
    for rod in (1, 2):
        assert _drop(model, x, rod) == pytest.approx(reference, rel=3e-3)
    assert abs(x[model.rod_nodes(0)[-1], 0]) < 1e-9  # the body stays straight


def test_one_loaded_arm_bends_the_body_as_an_l_frame_does():
    # Castigliano: the arm as a cantilever, the body under the moment F a and the force F. A
    # tenth of FORCE: the body's top moving towards the load lengthens the lever by 1 % at FORCE.
    force = 0.1 * FORCE
    model, _, _, x = tee([BODY_LEFT, BODY_RIGHT], left_force=0.0, right_force=force)
    tip = model.rod_nodes(2)[-1]
    reference = force * ARM**3 / (3 * EI) + force * ARM**2 * BODY / EI + force * BODY / EA
    assert BODY - x[tip, 2] == pytest.approx(reference, rel=3e-3)


@pytest.mark.parametrize("joints", [[BODY_LEFT, LEFT_RIGHT], [BODY_RIGHT, LEFT_RIGHT],
                                    [BODY_LEFT, BODY_RIGHT, LEFT_RIGHT], [LEFT_RIGHT, BODY_RIGHT]])
def test_the_junction_is_the_same_whichever_pairs_the_spec_joins(joints):
    _, _, _, reference = tee([BODY_LEFT, BODY_RIGHT], left_force=0.3 * FORCE)
    _, _, _, x = tee(joints, left_force=0.3 * FORCE)
    assert np.abs(x - reference).max() < 1e-9 * ARM


def test_an_arm_root_reads_its_whole_moment():
    # The arms' moments F a cancel in the body; each arm's root carries F a (r / I).
    model, params, state, _ = tee([BODY_LEFT, BODY_RIGHT])
    ratio = _native.node_stress_ratio(model, state, params)
    junction = model.rod_nodes(0)[-1]
    assert ratio[junction] == pytest.approx(FORCE * ARM * RADIUS / INERTIA / YIELD, rel=0.02)



def _y_stress(angles_deg, joints, reversed_arm=False, turn_deg=0.0):
    """Body up the z axis, two 50 mm arms leaving its top at the given angles from +z in the xz
    plane (all of it turned by ``turn_deg`` about z), arm 1's tip pushed across that plane: its
    root carries F a, as statics says. Returns the junction's stress ratio over F a r / I / yield."""
    c, s = math.cos(math.radians(turn_deg)), math.sin(math.radians(turn_deg))
    turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    top = np.array([0, 0, BODY])
    arms = [top + ARM * turn @ [math.sin(math.radians(a)), 0, math.cos(math.radians(a))] for a in angles_deg]
    rods = [_line([0, 0, 0], top), _line(top, arms[0]), _line(top, arms[1])]
    if reversed_arm:
        rods[1] = rods[1][::-1].copy()
    model = _native.Model(MATERIAL, rods, joints, [(0, 0, "clamp")], [])
    params = model.default_params()
    forces = np.zeros((model.num_nodes, 3))
    forces[model.rod_nodes(1)[0 if reversed_arm else -1]] = 0.02 * turn @ [0, 1, 0]
    params.node_forces = forces
    state = model.rest_state()
    assert _native.StaticSolver(model).solve(params, state, 100, 1e-10).converged
    ratio = _native.node_stress_ratio(model, state, params)[model.rod_nodes(0)[-1]]
    return ratio / (0.02 * ARM * RADIUS / INERTIA / YIELD)


@pytest.mark.parametrize("angles", [(60, -60), (0, 150), (90, -90)], ids=["Y120", "through-and-branch", "T"])
@pytest.mark.parametrize("joints", [[BODY_LEFT, BODY_RIGHT], [LEFT_RIGHT, BODY_LEFT],
                                    [(2, False, 0, True), (1, False, 0, True)]], ids=["ab", "ba", "reversed"])
@pytest.mark.parametrize("turn_deg", [0.0, 30.0])
def test_an_arm_root_reads_its_whole_moment_however_the_wire_is_written(angles, joints, turn_deg):
    # Pushed across its plane: the pairs' readings had been summed in their stencils' own f
    # frames (turned by the frame offsets), and one sign had been dropped: 0.52-0.90 of it,
    # depending on the joints' order, the rods' directions and the wire's turn about z.
    assert _y_stress(angles, joints, turn_deg=turn_deg) == pytest.approx(1.0, rel=1e-3)
    written_back = [(0, True, 1, True), BODY_RIGHT]  # arm 1 from its tip to the junction
    assert _y_stress(angles, written_back, reversed_arm=True, turn_deg=turn_deg) == pytest.approx(1.0, rel=1e-3)


BODY_END_CLAMP, ARM_START_CLAMP = (0, EDGES, "clamp"), (2, 0, "clamp")


@pytest.mark.parametrize("clamps", [[BODY_END_CLAMP], [ARM_START_CLAMP], [BODY_END_CLAMP, ARM_START_CLAMP]],
                         ids=["body-end", "arm-start", "both"])
def test_a_clamp_at_the_junction_holds_the_hub_and_each_arm_bends_from_it(clamps):
    # The pairs between unclamped ends had stayed: they coupled the arms through the held hub
    # (1.3 % too stiff at 2 mm edges, first order) and moved the unloaded arm; with two clamps
    # there each free arm had paired with both, its half edge counted twice (3 % too stiff).
    top = np.array([0, 0, BODY])
    rods = [_line([0, 0, 0], top), _line(top, top - [ARM, 0, 0]), _line(top, top + [0, ARM, 0])]
    model = _native.Model(MATERIAL, rods, [BODY_LEFT, BODY_RIGHT], clamps, [])
    params = model.default_params()
    forces = np.zeros((model.num_nodes, 3))
    force = 0.1 * FORCE
    forces[model.rod_nodes(1)[-1], 1] = force
    params.node_forces = forces
    state = model.rest_state()
    assert _native.StaticSolver(model).solve(params, state, 100, 1e-10).converged
    x, rest = state.positions(model.num_nodes), model.rest_positions
    loaded, other = model.rod_nodes(1)[-1], model.rod_nodes(2)[-1]
    assert x[loaded, 1] - rest[loaded, 1] == pytest.approx(force * ARM**3 / (3 * EI), rel=3e-3)
    assert np.abs(x[other] - rest[other]).max() < 1e-6 * (x[loaded, 1] - rest[loaded, 1])
