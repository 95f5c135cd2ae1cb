"""``simulate``'s summary.fabricable: whether a bender makes the rest wire as given."""

from __future__ import annotations

import json
import math
from pathlib import Path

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
