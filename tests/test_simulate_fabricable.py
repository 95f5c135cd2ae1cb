"""``simulate``'s summary.fabricable: whether a bender makes the rest wire as given."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from bendit.pipeline import simulate_spec

MINIMAL = Path(__file__).parent / "data" / "minimal_finger.json"


def _spec(points: list[list[float]]) -> dict:
    spec = json.loads(MINIMAL.read_text())
    spec["rods"][0]["points"] = points
    return spec


def test_a_wire_the_machine_makes_is_fabricable():
    result = simulate_spec(_spec([[0, 0, 0], [0.05, 0, 0], [0.1, 0, 0.02]]))
    assert result["summary"]["fabricable"] is True and result["notes"] == []


def test_a_corner_sharper_than_alpha_max_is_not_and_says_where():
    turn = math.radians(150)  # alpha_max is 120 degrees
    corner = [0.05, 0, 0]
    points = [[0, 0, 0], corner, [0.05 + 0.04 * math.cos(turn), 0, 0.04 * math.sin(turn)]]
    result = simulate_spec(_spec(points))
    assert result["summary"]["fabricable"] is False
    assert any(note.startswith("rod 'finger'") and "150" in note for note in result["notes"]), result["notes"]


def test_a_drawn_shallow_bend_stays_one_bend_on_the_drawn_line():
    # Four points, bends of 19.7° and 11.3° between straights of 28 mm or more: the 11.3° one,
    # under corner_angle_deg's 15°, had been smoothed into bends 2 mm apart, 0.14 mm off the line.
    points = [[0, 0, 0], [0.04, 0.01, 0], [0.07, 0.03, 0], [0.09, 0.05, 0]]
    spec = {"bendit_spec": 1, "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8.0e10,
                                           "yield_strength": 1.6e9, "density": 7850, "radius": 0.0005},
            "rods": [{"name": "tail", "points": points}],
            "supports": [{"rod": "tail", "s": 0.0, "type": "clamp"}], "poses": [{"name": "rest"}]}
    result = simulate_spec(spec)
    assert result["summary"]["fabricable"], result["notes"]
    rest = np.array(result["rods"][0]["rest_points"])
    for vertex in points[1:3]:
        assert np.min(np.linalg.norm(rest - vertex, axis=1)) < 1e-12  # a node at each drawn bend
