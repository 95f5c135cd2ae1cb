"""``simulate``'s summary.fabricable: whether a bender makes the rest wire as given, with a note
per problem (a design result's check, design_result.result_fabricable, is the same)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from bendit.core.design_result import result_fabricable
from bendit.core.model_build import build_model
from bendit.pipeline import simulate_spec
from bendit.spec import normalize_spec

MINIMAL = Path(__file__).parent / "data" / "minimal_finger.json"


def _spec(points: list[list[float]]) -> dict:
    spec = json.loads(MINIMAL.read_text())
    spec["rods"][0]["points"] = points
    return spec


def _broken_twice_each() -> dict:
    """Two corners of 150° (alpha_max is 120°) and two straights of 3 mm (d_min is 7 mm)."""
    points, heading = [[0.0, 0.0, 0.0]], 0.0
    for turn_deg, length in [(0, 0.04), (150, 0.04), (-150, 0.04), (30, 0.003), (30, 0.003), (30, 0.04)]:
        heading += math.radians(turn_deg)
        x, _, z = points[-1]
        points.append([x + length * math.cos(heading), 0.0, z + length * math.sin(heading)])
    spec = _spec(points)
    spec["machine"] = {"d_min": 0.007}
    return spec


BROKEN_TWICE_EACH = [
    "rod 'finger': bend 1: angle 150.0° exceeds alpha_max 120.0°",
    "rod 'finger': bend 2: angle 150.0° exceeds alpha_max 120.0°",
    "rod 'finger': bend 4: the straight before it is 3.00 mm, shorter than d_min 7.00 mm",
    "rod 'finger': bend 5: the straight before it is 3.00 mm, shorter than d_min 7.00 mm",
]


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


def test_every_fabrication_problem_of_a_rod_gets_its_own_note():
    # Only the first (bend 1's angle) had been noted.
    result = simulate_spec(_broken_twice_each())
    assert result["summary"]["fabricable"] is False
    assert [note for note in result["notes"] if note.startswith("rod 'finger'")] == BROKEN_TWICE_EACH


def test_a_design_that_ends_at_the_input_wire_notes_every_problem_too():
    built = build_model(normalize_spec(_broken_twice_each()))
    notes: list[str] = []
    assert result_fabricable(built, None, SimpleNamespace(name="input"), notes) is False
    assert notes == BROKEN_TWICE_EACH


def test_a_wire_through_itself_is_noted_and_not_fabricable():
    # Two 120-degree bends: the third straight crosses the first (an arch's templates in series
    # had done so, "fabricable").
    spec = _spec([[-0.01, 0, 0], [0.03, 0, 0], [0.015, 0.026, 0], [-0.003, -0.0052, 0]])
    spec["supports"] = [{"rod": "finger", "s": 0.0, "type": "clamp"}]
    spec["machine"] = {"alpha_max_deg": 125.0}
    result = simulate_spec(spec)
    assert result["summary"]["fabricable"] is False
    assert any("passes 0.00 mm from itself" in note for note in result["notes"]), result["notes"]
