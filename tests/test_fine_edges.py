"""Edges far finer than the wire's reach, through `simulate` (the CLI's path and its round-off
stop): the answers stay those of beam theory.

A node's coordinates carry round-off eps * reach, so the residual has a floor that grows as the
edges shrink (StaticSolver::residual_floor). A 0.1 m cantilever in 10^4 edges had stopped at
that worst-case floor after one Newton step, 4.4 % short of F L^3 / 3EI; a quarter circle in
0.1 mm edges, whose floor is its bending forces' (below l = r/2), had never reached the floor
counted from the stretch forces alone and came back `failed`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from bendit.pipeline import simulate_spec

E, RADIUS = 209e9, 0.5e-3
EI = E * math.pi * RADIUS**4 / 4
MATERIAL = {"youngs_modulus": E, "shear_modulus": 80e9, "yield_strength": 1.6e9, "density": 7850,
            "radius": RADIUS}


def _tip(points: list[list[float]], segment: float, force: list[float]) -> tuple[dict, np.ndarray]:
    spec = {"bendit_spec": 1, "material": MATERIAL,
            "rods": [{"name": "r", "points": points, "segment_length": segment, "corner_angle_deg": 90}],
            "supports": [{"rod": "r", "s": 0.0, "type": "clamp"}],
            "loads": [{"rod": "r", "s": 1.0, "force": force}],
            "markers": [{"name": "tip", "rod": "r", "s": 1.0}], "poses": [{"name": "p"}]}
    result = simulate_spec(spec)
    pose = result["poses"][0]
    return pose, np.subtract(pose["markers"]["tip"], points[-1])


@pytest.mark.parametrize("edges", [5000, 10000])
def test_a_cantilever_in_ten_thousand_edges_deflects_as_beam_theory(edges):
    length, force = 0.1, 1e-3
    pose, moved = _tip([[0, 0, 0], [length, 0, 0]], length / edges, [0, 0, -force])
    assert pose["converged"]
    # At the floor the answer carries round-off: from 7,000 to 12,000 edges it scatters by 1e-4
    # to 8e-3 around beam theory, edge count to edge count, whatever the wall's shares (5e-4 had
    # passed here by luck: 9,000 edges read -1.2e-3 and 11,000 -8.3e-3 under mechanics revision 6).
    assert -moved[2] == pytest.approx(force * length**3 / (3 * EI), rel=5e-4 if edges <= 5000 else 1e-2)


@pytest.mark.parametrize("edges", [3000, 5000])
def test_a_quarter_circle_in_tenth_millimetre_edges_converges_to_castigliano(edges):
    # Clamped at (0, 0, 0) along +x, centre (0, 0, R), tip (R, 0, R); a load -F z at the tip:
    # M(θ) = F R (1 - sin θ), so δz = F R³/EI (3π/4 - 2) and δx = F R³/(2 EI) (axial: 1e-6 of it).
    radius, force = 0.2, 1e-5
    theta = np.linspace(0.0, math.pi / 2, 401)
    points = np.c_[radius * np.sin(theta), np.zeros_like(theta), radius * (1 - np.cos(theta))]
    pose, moved = _tip(points.tolist(), radius * math.pi / 2 / edges, [0, 0, -force])
    assert pose["converged"]
    scale = force * radius**3 / EI
    assert moved[[0, 2]] == pytest.approx([scale / 2, -scale * (3 * math.pi / 4 - 2)], rel=2e-3)
