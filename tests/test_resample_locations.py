"""Resampling keeps a node at every location (spec/locations.py): by priority, so a marker never
moves a support or a load, and never next to a clamp, whose wall shares want even edges there;
what acts close to a clamp gets even fine edges from the clamp to it."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from bendit import _native
from bendit.pipeline import simulate_spec
from bendit.spec import validate_spec
from bendit.spec.locations import ZONE_EDGES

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


EI = MATERIAL["youngs_modulus"] * math.pi * MATERIAL["radius"] ** 4 / 4


@pytest.mark.parametrize("gap", [0.5, 1.5, 3.0, 7.0])
def test_a_load_close_to_a_clamp_acts_where_the_spec_puts_it(gap):
    """2 mm edges: a load 1.5 of them from the clamp had gone to the clamp's rigid edge and
    vanished with its stress (or, at 1.5 exactly, to the next node: +66 % at the tip); at 3 it
    read the deflection under it 9 % low (36 %/m^2 with m edges to the wall)."""
    force, a = 0.5, gap * 0.002  # small deflection
    spec = _rod([(0.0, "clamp")], [], 0.002)
    spec["material"] = {**MATERIAL, "density": 0.0}
    spec["loads"] = [{"rod": "b", "s": a / 0.1, "force": [0, 0, -force]}]
    spec["markers"].append({"name": "under", "rod": "b", "s": a / 0.1})
    (pose,) = simulate_spec(spec)["poses"]
    bound = 6e-3 if gap < 1 else 2.5e-3  # 8 edges of a sixteenth of a segment, else 12
    assert -pose["markers"]["tip"][2] == pytest.approx(force * a**2 * (0.3 - a) / (6 * EI), rel=bound)
    assert -pose["markers"]["under"][2] == pytest.approx(force * a**3 / (3 * EI), rel=bound)
    stress = force * a * MATERIAL["radius"] / (EI / MATERIAL["youngs_modulus"]) / MATERIAL["yield_strength"]
    assert pose["max_stress_ratio"] == pytest.approx(stress, rel=1e-3)


def test_a_mass_beside_a_clamp_weighs_on_its_wall():
    # 1 kg 3 mm from the clamp on 2 mm edges had hung from the rigid edge: stress ratio 0.
    spec = _rod([(0.0, "clamp")], [], 0.002)
    spec["material"] = {**MATERIAL, "density": 0.0}
    spec["loads"], spec["gravity"] = [], [0, 0, -9.81]
    spec["masses"] = [{"rod": "b", "s": 0.03, "mass": 1.0}]
    (pose,) = simulate_spec(spec)["poses"]
    moment = 9.81 * 0.003
    expected = moment * MATERIAL["radius"] / (EI / MATERIAL["youngs_modulus"]) / MATERIAL["yield_strength"]
    assert pose["max_stress_ratio"] == pytest.approx(expected, rel=1e-3)


def test_a_zone_divides_the_stretch_to_the_clamp_evenly_and_leaves_the_rest():
    points = np.array([[0, 0, 0], [0.1, 0, 0]], float)
    zone = np.array([[0.0, 0.03, 0.003 / ZONE_EDGES]])
    x, s = _native.resample_polyline(points, 0.002, math.pi, np.array([0.0, 0.03]), zone)
    edges = np.diff(x[:, 0])
    inside = s[1:] <= 0.03 + 1e-12
    assert inside.sum() == ZONE_EDGES and np.allclose(edges[inside], 0.003 / ZONE_EDGES)
    assert np.allclose(edges[~inside], 0.097 / math.floor(0.097 / 0.002 + 0.5))


def test_the_edge_limit_counts_a_zones_edges():
    spec = _rod([(0.0, "clamp")], [], 5e-5)
    spec["rods"][0]["points"] = [[0, 0, 0], [1.0, 0, 0]]  # exactly the 20,000 edges allowed
    spec["markers"] = []
    spec["loads"] = [{"rod": "b", "s": 1e-4, "force": [0, 0, -0.01]}]  # two segments from the clamp
    problems = validate_spec(spec)
    assert any("a node at each location counted" in p for p in problems), problems
