"""Resampling keeps a node at every location (spec/locations.py): by priority, so a marker never
moves a support or a load, and never next to a clamp, whose wall shares want even edges there."""

from __future__ import annotations

import copy

import pytest
from bendit.pipeline import simulate_spec
from bendit.spec import validate_spec

MATERIAL = {"youngs_modulus": 209e9, "shear_modulus": 80e9, "yield_strength": 1.6e9, "density": 7850.0,
            "radius": 0.5e-3}


def _rod(supports, loads, segment=None):
    rod = {"name": "b", "points": [[0, 0, 0], [0.1, 0, 0]]}
    if segment is not None:
        rod["segment_length"] = segment
    return {"bendit_spec": 1, "material": MATERIAL, "rods": [rod],
            "supports": [{"rod": "b", "s": s, "type": kind} for s, kind in supports],
            "loads": [{"rod": "b", "s": s, "force": [0, 0, -0.01]} for s in loads],
            "markers": [{"name": "tip", "rod": "b", "s": 1.0}, {"name": "root", "rod": "b", "s": 0.0}],
            "poses": [{"name": "p"}]}


def _with_marker(spec, s):
    spec = copy.deepcopy(spec)
    spec["markers"].append({"name": "extra", "rod": "b", "s": s})
    return spec


def _markers(spec):
    return simulate_spec(spec)["poses"][0]["markers"]


@pytest.mark.parametrize(("supports", "loads", "segment", "extra"), [
    # A marker at 0.363 had taken the node for a clamp at 0.37: its arms read -5.7 % and +3.2 %.
    ([(0.37, "clamp")], [0.0, 1.0], 0.005, 0.363),
    # A marker 0.67 mm from a clamp had shortened its rigid edge: the tip 0.098 % off, was 0.007 %.
    ([(0.0, "clamp")], [1.0], None, 0.0067),
    ([(0.5, "clamp")], [1.0], None, 0.507),
], ids=["marker beside an interior clamp", "marker beside an end clamp", "marker inside the rigid edge"])
def test_a_marker_near_a_clamp_changes_nothing_it_does_not_read(supports, loads, segment, extra):
    spec = _rod(supports, loads, segment)
    plain, marked = _markers(spec), _markers(_with_marker(spec, extra))
    for name in ("tip", "root"):
        assert marked[name] == pytest.approx(plain[name], abs=1e-12)


def test_a_load_keeps_its_place_beside_a_marker_listed_first():
    # Sorted by s, the marker at 0.363 had come first and put the load at 0.365 0.2 mm off.
    spec = _rod([(0.0, "clamp")], [0.365], 0.005)
    spec["markers"].insert(0, {"name": "first", "rod": "b", "s": 0.363})
    spec["markers"].append({"name": "at_load", "rod": "b", "s": 0.365})
    assert _markers(spec)["at_load"][0] == pytest.approx(0.0365, abs=1e-7)  # less its bending's shortening


def test_the_edge_limit_counts_a_node_for_each_location():
    # 20,000 even edges and a marker every third of one had resampled to 58,823 edges and passed.
    spec = _rod([(0.0, "clamp")], [], 5e-5)
    spec["rods"][0]["points"] = [[0, 0, 0], [1.0, 0, 0]]  # exactly the 20,000 edges allowed
    assert validate_spec(spec) == []
    spec["markers"] += [{"name": f"m{i}", "rod": "b", "s": (i + 0.5) / 10} for i in range(10)]
    problems = validate_spec(spec)
    assert any("a node at each location counted" in p for p in problems), problems
