"""A corner too sharp to bend is cut (method.md §6) without moving what sits on the wire."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from bendit.fabrication.geometry import point_at_fraction
from bendit.pipeline import design_spec
from bendit.polyline import nearest_fraction

MINIMAL = Path(__file__).parent / "data" / "minimal_finger.json"
# A zig-zag whose first corner turns by 146 degrees, past alpha_max (120): the cut corner makes
# the wire 26 mm shorter.
ZIGZAG = [[0, 0, 0], [0.03, 0, 0], [0.012, 0.012, 0], [0.042, 0.024, 0], [0.06, 0.024, 0]]


def _zigzag_spec() -> dict:
    spec = json.loads(MINIMAL.read_text())
    spec["rods"] = [{"name": "finger", "points": ZIGZAG}]
    spec["supports"] = [{"rod": "finger", "s": 0.0, "type": "clamp"}]
    spec["markers"] = [{"name": "tip", "rod": "finger", "s": 1.0}, {"name": "mid", "rod": "finger", "s": 0.7}]
    spec["cables"][0]["guides"] = [{"rod": "finger", "s": 0.9, "offset": [0, 0.004, 0]}]
    spec["loads"] = [{"rod": "finger", "s": 0.8, "force": [0, -0.01, 0]}]
    spec["options"] = {"stages": []}
    return spec


def test_locations_keep_their_places_on_a_wire_whose_corner_is_cut():
    spec = _zigzag_spec()
    before = np.asarray(ZIGZAG, float)
    result = design_spec(copy.deepcopy(spec))
    designed = result["spec"]
    after = np.asarray(designed["rods"][0]["points"], float)
    assert np.linalg.norm(np.diff(after, axis=0), axis=1).sum() < 0.9 * np.linalg.norm(np.diff(before, axis=0),
                                                                                           axis=1).sum()
    places = [(spec["markers"][1], designed["markers"][1]), (spec["loads"][0], designed["loads"][0]),
              (spec["cables"][0]["guides"][0], designed["cables"][0]["guides"][0])]
    half_edge = 0.5 * max(np.linalg.norm(np.diff(after, axis=0), axis=1))  # a place takes its nearest node
    for given, kept in places:  # all on straights away from the cut corner (they had moved 11 mm)
        moved = np.linalg.norm(point_at_fraction(after, kept["s"]) - point_at_fraction(before, given["s"]))
        assert moved <= half_edge + 1e-12, (given, moved)
    assert designed["markers"][0]["s"] == 1.0 and designed["supports"][0]["s"] == 0.0


def test_the_nearest_fraction_of_a_point_on_a_polyline_is_its_own():
    points = np.array([[0, 0, 0], [0.01, 0, 0], [0.01, 0.03, 0]], float)
    assert nearest_fraction(points.tolist(), [0.005, 0.0, 0.0]) == pytest.approx((0.125, 0.0))
    assert nearest_fraction(points.tolist(), [0.02, 0.01, 0.0]) == pytest.approx((0.5, 0.01))  # off the wire
