"""Corner rounding (method.md §6), collinear merging and the d_min / alpha_max checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bendit.fabrication.errors import FabricationError
from bendit.fabrication.geometry import edge_lengths
from bendit.fabrication.machine import Machine
from bendit.fabrication.polyline_bends import (
    bend_angles,
    check_fabricable,
    merge_collinear,
    round_corners,
)
from bendit.fabrication.program import bend_program
from emulators.results import sampled

ALPHA_MAX = math.radians(120)
D_MIN = 0.007


def _hairpin(turn_deg: float, leg: float = 0.06) -> np.ndarray:
    turn = math.radians(turn_deg)
    return np.array([[0, 0, 0], [leg, 0, 0],
                     [leg - leg * math.cos(math.pi - turn), leg * math.sin(math.pi - turn), 0]])


@pytest.mark.parametrize("turn_deg", [150.0, 165.0])
def test_sharp_hairpin_is_rounded_within_both_limits(turn_deg):
    points, _ = round_corners(_hairpin(turn_deg), ALPHA_MAX, D_MIN)
    angles = bend_angles(points)
    lengths = edge_lengths(points)
    assert len(angles) == 2  # ⌈165/120⌉ = 2 bends replace the corner
    assert max(angles) <= ALPHA_MAX + 1e-9
    assert sum(angles) == pytest.approx(math.radians(turn_deg))
    assert lengths[1:-1].min() >= D_MIN - 1e-9
    check_fabricable(points, ALPHA_MAX, D_MIN)


def test_rounding_keeps_the_legs_on_their_lines():
    original = _hairpin(165.0)
    points, _ = round_corners(original, ALPHA_MAX, D_MIN)
    assert points[1][1] == pytest.approx(0.0, abs=1e-12)  # still on the first leg
    leg2 = (original[2] - original[1]) / np.linalg.norm(original[2] - original[1])
    offset = points[2] - original[1]
    assert np.linalg.norm(offset - (offset @ leg2) * leg2) < 1e-12  # on the second leg
    np.testing.assert_allclose(points[-1], original[-1])


def test_very_sharp_corner_needs_three_bends_when_alpha_max_is_small():
    points, _ = round_corners(_hairpin(170.0, leg=0.1), math.radians(60), D_MIN)
    angles = bend_angles(points)
    assert len(angles) == 3 and max(angles) <= math.radians(60) + 1e-9
    assert edge_lengths(points)[1:-1] == pytest.approx([D_MIN, D_MIN])


def test_hairpin_with_short_legs_cannot_be_rounded_and_says_so():
    with pytest.raises(FabricationError, match=r"bend 1: rounding needs [\d.]+ mm"):
        round_corners(_hairpin(175.0, leg=0.02), ALPHA_MAX, D_MIN)


def test_a_rounding_that_uses_a_whole_straight_is_refused_by_its_own_bend(recwarn):
    # A 150° corner after a 60° one, the straight between them exactly as long as the rounding
    # cuts: the chain had ended on the 60° corner's vertex, a zero-length edge that read as a
    # phantom 150° bend and a 0.00 mm straight (and a NaN in the clearance check).
    from bendit.fabrication.polyline_bends import _corner_chain

    first = np.array([0.02, 0.0, 0.0])
    along = np.array([math.cos(math.radians(60)), math.sin(math.radians(60)), 0.0])
    out = np.array([math.cos(math.radians(210)), math.sin(math.radians(210)), 0.0])
    _, cut = _corner_chain(first, first + along, first + along + out, ALPHA_MAX, D_MIN)
    corner = first + cut * along
    points = np.array([[0, 0, 0], first, corner, corner + 0.03 * out])
    with pytest.raises(FabricationError, match=r"^bend 2: rounding needs all [\d.]+ mm of the straight beside it"):
        round_corners(points, ALPHA_MAX, D_MIN)
    longer = first + (cut + 1e-4) * along
    rounded, _ = round_corners(np.array([[0, 0, 0], first, longer, longer + 0.03 * out]), ALPHA_MAX, D_MIN)
    assert edge_lengths(rounded).min() == pytest.approx(1e-4, rel=1e-6)
    assert not recwarn.list


def test_short_straight_names_the_bend_and_its_length():
    points = np.array([[0, 0, 0], [0.02, 0, 0], [0.025, 0.003, 0], [0.05, 0.003, 0]])
    with pytest.raises(FabricationError, match=r"bend 2: the straight before it is 5\.83 mm"):
        check_fabricable(points, ALPHA_MAX, D_MIN)


def test_bend_beyond_alpha_max_is_reported():
    with pytest.raises(FabricationError, match=r"bend 1: angle 165\.0° exceeds"):
        check_fabricable(_hairpin(165.0), ALPHA_MAX, D_MIN)


def test_pin_radius_arcs_must_fit_on_the_straight():
    points = np.array([[0, 0, 0], [0.02, 0, 0], [0.02, 0.008, 0], [0.04, 0.008, 0]])
    check_fabricable(points, ALPHA_MAX, D_MIN, pin_radius=0.003)
    with pytest.raises(FabricationError, match="pin radius 5.00 mm"):
        check_fabricable(points, ALPHA_MAX, D_MIN, pin_radius=0.005)


def test_merge_collinear_drops_noisy_straight_nodes_but_keeps_corners():
    rng = np.random.default_rng(1)
    corners = [[0, 0, 0], [0.03, 0, 0], [0.03, 0.02, 0.01]]
    noisy = np.array(sampled(corners)) + rng.normal(0, 2e-6, (len(sampled(corners)), 3))
    merged, kept = merge_collinear(noisy)
    assert len(merged) == 3 and kept[0] == 0 and kept[-1] == len(noisy) - 1
    np.testing.assert_allclose(merged, corners, atol=1e-5)


def test_program_rounds_input_corners_and_counts_them():
    machine = Machine(d_min=D_MIN, alpha_max=ALPHA_MAX, wire_radius=0.0005)
    program = bend_program({"name": "pin", "rest_points": _hairpin(165.0).tolist()}, 0, machine)
    assert program.rounded_corners == 1
    assert [step.kind for step in program.steps] == ["bend", "bend", "end"]
    assert all(step.angle <= ALPHA_MAX + 1e-9 for step in program.steps)
