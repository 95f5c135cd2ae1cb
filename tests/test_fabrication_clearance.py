"""A bent wire may not pass closer to itself than its diameter (fabrication/clearance.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bendit.fabrication.clearance import close_passes
from bendit.fabrication.polyline_bends import fabrication_problems

DIAMETER = 0.001


def _problems(points):
    return fabrication_problems(np.asarray(points, float), math.radians(125), 0.007, 0.0, DIAMETER)


@pytest.mark.parametrize("lift", [0.0, 0.0009])
def test_a_wire_through_itself_is_not_fabricable(lift):
    # Two 120-degree bends of a triangle whose last straight crosses its first at the origin.
    points = [[-0.01, 0, 0], [0.03, 0, 0], [0.015, 0.026, lift / 2], [-0.003, -0.0052, lift]]
    (problem,) = _problems(points)
    vertices, message = problem
    assert "mm from itself" in message and "closer than its diameter 1.00 mm" in message
    assert {0, 1, 2, 3} <= set(vertices)


def test_stretches_apart_by_more_than_the_diameter_pass():
    points = [[-0.01, 0, 0], [0.03, 0, 0], [0.015, 0.026, 0.0006], [-0.003, -0.0052, 0.0012]]
    assert _problems(points) == []


def test_a_finely_drawn_curve_does_not_meet_itself_at_its_neighbours():
    turn = np.linspace(0, math.pi, 400)  # 0.2 mm edges on a 25 mm radius
    arc = np.c_[0.025 * np.cos(turn), 0.025 * np.sin(turn), np.zeros_like(turn)]
    assert close_passes(arc, DIAMETER) == []


def test_a_coil_tighter_than_the_wire_touches_itself_and_one_apart_does_not():
    turn = np.linspace(0, 6 * math.pi, 600)
    def helix(pitch):
        return np.c_[0.003 * np.cos(turn), 0.003 * np.sin(turn), pitch * turn / (2 * math.pi)]
    assert close_passes(helix(0.0008), DIAMETER)
    assert close_passes(helix(0.0012), DIAMETER) == []


def _spiral_spec(pitch: float) -> dict:
    """A flat spiral from 10 mm radius out, 80 points a quarter radian apart, of r = 0.5 mm wire."""
    angles = 0.25 * np.arange(80)
    radius = 0.010 + pitch / (2 * np.pi) * angles
    points = np.c_[radius * np.cos(angles), radius * np.sin(angles), np.zeros(80)]
    return {"bendit_spec": 1, "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8e10,
                                           "yield_strength": 1.6e9, "density": 7850, "radius": 0.0005},
            "rods": [{"name": "sp", "points": points.tolist()}],
            "supports": [{"rod": "sp", "s": 0.0, "type": "clamp"}], "poses": [{"name": "p"}]}


def test_the_design_input_is_not_thinned_into_a_wire_through_itself():
    """A spiral whose turns are 1.8 mm apart, thinned to bends d_min (7 mm) apart, had chords
    that cut across the next turn: every stage optimised a wire through itself (design audit).
    Its vertices are kept as drawn, with a note; a spiral with room between its turns is thinned."""
    from bendit.core.design_input import prepare_input
    from bendit.spec import normalize_spec

    tight, notes = normalize_spec(_spiral_spec(0.0018)), []
    prepared = prepare_input(tight, notes)
    assert np.allclose(prepared["rods"][0]["points"], tight["rods"][0]["points"])
    assert not close_passes(np.asarray(prepared["rods"][0]["points"]), 0.001)
    assert any("kept as drawn" in n and "would pass" in n for n in notes), notes
    loose, notes = normalize_spec(_spiral_spec(0.012)), []
    assert len(prepare_input(loose, notes)["rods"][0]["points"]) < 70 and not notes  # of 80 drawn
