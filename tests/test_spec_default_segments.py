"""The default segment length (docs/spec.md): ten edges a template, thirty a rod, and edges
that turn at most 10 degrees along a curve drawn as points, so a coil is as soft as the helix."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from bendit.cli import main
from bendit.spec.defaults import default_segment_length

E, G, R = 209e9, 80e9, 0.5e-3
MATERIAL = {"youngs_modulus": E, "shear_modulus": G, "yield_strength": 1.6e9, "density": 7850.0, "radius": R}


def helix(radius: float, pitch: float, turns: int, points: int) -> np.ndarray:
    t = np.linspace(0.0, 2 * math.pi * turns, points)
    return np.c_[radius * np.cos(t), radius * np.sin(t), pitch * t / (2 * math.pi)]


def test_straight_wires_and_bone_chains_keep_the_template_and_rod_rule():
    assert default_segment_length([[0, 0, 0], [0.1, 0, 0]], 0.02) == pytest.approx(0.002)
    assert default_segment_length([[0, 0, 0], [0.03, 0, 0]], 0.02) == pytest.approx(0.001)
    bones = [[0, 0, 0], [0.045, 0, 0], [0.07, 0.02, 0], [0.1, 0.0, 0]]  # 39° and 72° corners
    assert default_segment_length(bones, 0.02) == pytest.approx(0.002)


@pytest.mark.parametrize("coil_radius", [3e-3, 5e-3])
def test_a_coil_drawn_as_points_gets_edges_turning_at_most_ten_degrees(coil_radius):
    pitch = 3e-3
    segment = default_segment_length(helix(coil_radius, pitch, 5, 2000).tolist(), 0.02)
    rise = pitch / (2 * math.pi)
    turn = segment * coil_radius / (coil_radius**2 + rise**2)  # the helix's curvature
    assert turn == pytest.approx(math.radians(10.0), rel=2e-3)


def test_jitter_in_a_drawn_curve_refines_by_at_most_eight():
    rng = np.random.default_rng(3)
    for noise in (1e-5, 1e-4):
        jagged = np.c_[np.linspace(0, 0.1, 400), rng.normal(0, noise, 400), np.zeros(400)]
        assert 0.002 / 8 <= default_segment_length(jagged.tolist(), 0.02) < 0.002


def test_a_helical_spring_at_the_default_edges_is_as_stiff_as_the_open_coil_formula(tmp_path):
    # At the 2 mm edges of the old rule a 3 mm coil radius turned 38° an edge: 4.4 % too stiff.
    coil_radius, pitch, turns = 3e-3, 3e-3, 5
    points = helix(coil_radius, pitch, turns, 2001)
    top = points[-1]
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "spring", "points": points.tolist()}],
            "supports": [{"rod": "spring", "s": 0.0, "type": "clamp"}],
            # an arm from the last point to the axis, and the pull along the axis from 1 m away
            "cables": [{"name": "pull", "attach": {"rod": "spring", "s": 1.0, "offset": [-top[0], -top[1], 0.0]},
                        "anchor": [0.0, 0.0, top[2] + 1.0]}],
            "poses": [{"name": "slack", "tensions": {"pull": 0.0}}, {"name": "pulled", "tensions": {"pull": 0.1}}]}
    (tmp_path / "spring.json").write_text(json.dumps(spec))
    assert main(["--quiet", "simulate", str(tmp_path / "spring.json"), "-o", str(tmp_path / "r.json")]) == 0
    result = json.loads((tmp_path / "r.json").read_text())
    slack, pulled = (p["cable_lengths"]["pull"] for p in result["poses"])
    # Open-coiled spring (Timoshenko, Strength of Materials I): torsion cos² a / GJ, bending
    # sin² a / EI over the wire length, and the stretch; transverse shear neglected.
    alpha = math.atan(pitch / (2 * math.pi * coil_radius))
    wire = turns * math.hypot(2 * math.pi * coil_radius, pitch)
    area = math.pi * R**2
    gj, ei = G * area * R**2 / 2, E * area * R**2 / 4
    compliance = coil_radius**2 * wire * (math.cos(alpha) ** 2 / gj + math.sin(alpha) ** 2 / ei)
    compliance += wire * math.sin(alpha) ** 2 / (E * area)
    assert (0.1 / (slack - pulled)) * compliance == pytest.approx(1.0, abs=6e-3)


def test_a_long_coil_valid_under_the_template_rule_stays_valid():
    # 800 turns of 2 mm radius: the template rule's 5,039 edges are valid; refined for curvature
    # they had become 28,709 and the spec was refused (review).
    from bendit.spec import validate_spec

    points = helix(2e-3, 1e-3, 800, 40000)
    spec = {"bendit_spec": 1, "material": MATERIAL, "rods": [{"name": "coil", "points": points.tolist()}],
            "supports": [{"rod": "coil", "s": 0.0, "type": "clamp"}], "poses": [{"name": "rest"}]}
    assert validate_spec(spec) == []
    assert default_segment_length(points.tolist(), 0.02) == pytest.approx(0.002)  # 5,039 edges, as before
