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
