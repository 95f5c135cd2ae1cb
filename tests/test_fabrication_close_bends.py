"""Joining two bends closer than d_min into one (close_bends.merge_close_bends)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bendit.fabrication.close_bends import merge_close_bends
from bendit.fabrication.errors import FabricationError
from bendit.fabrication.polyline_bends import bend_angles, check_fabricable

D_MIN = 0.007


def _polyline(turns_deg: list[float], lengths: list[float], per_straight: int = 10) -> np.ndarray:
    """Planar polyline: straights of ``lengths``, turning by ``turns_deg`` between them."""
    pts, angle = [np.zeros(3)], 0.0
    for i, length in enumerate(lengths):
        d = np.array([math.cos(angle), math.sin(angle), 0.0])
        pts += [pts[-1] + d * length * (k + 1) / per_straight for k in range(per_straight)]
        if i < len(turns_deg):
            angle += math.radians(turns_deg[i])
    return np.array(pts)


def _bends(points: np.ndarray) -> list[float]:
    return [round(math.degrees(a), 6) for a in bend_angles(points) if a > 1e-4]


def test_two_close_bends_become_one_where_their_straights_meet():
    pts = _polyline([20, 15], [0.03, 0.004, 0.03])
    joined, count = merge_close_bends(pts, math.radians(120), D_MIN)
    assert count == 1 and len(joined) == len(pts)
    assert _bends(joined) == [35.0]
    np.testing.assert_allclose(joined[[0, -1]], pts[[0, -1]], atol=1e-12)  # the straights keep their lines
    check_fabricable(joined, math.radians(120), D_MIN)


def test_a_pair_that_can_be_neither_joined_nor_lengthened_within_alpha_max_stays():
    # Joined 220°; slid along a 7.5 mm leg, the other bend passes 120°; slid along the short
    # straight's own line, the leg turns the slid bend past 120°.
    pts = _polyline([20, 110, 110, 20], [0.03, 0.0075, 0.004, 0.0075, 0.03])
    joined, count = merge_close_bends(pts, math.radians(120), D_MIN)
    assert count == 0
    np.testing.assert_array_equal(joined, pts)


def test_the_bottom_of_a_hairpin_is_lengthened_along_its_own_line():
    # Two bends of a U-turn (90° and 80°) 4 mm apart, where two templates in series meet: slid
    # along a leg, the other bend would pass 120°; slid along the 4 mm straight's own line, the
    # first bend keeps its angle and the second leg turns, its end staying where it was.
    pts = _polyline([90, 80], [0.03, 0.004, 0.03])
    out, count = merge_close_bends(pts, math.radians(120), D_MIN)
    assert count == 1 and len(out) == len(pts)
    check_fabricable(out, math.radians(120), D_MIN)
    np.testing.assert_allclose(out[:11], pts[:11], atol=1e-12)  # the first leg and its bend stay
    assert np.linalg.norm(np.cross(out[20] - out[10], pts[20] - pts[10])) <= 1e-12
    assert np.linalg.norm(out[20] - out[10]) == pytest.approx(D_MIN)
    np.testing.assert_allclose(out[-1], pts[-1], atol=1e-12)
    assert _bends(out)[0] == pytest.approx(90.0)


def test_the_legs_of_a_hairpin_get_d_min_between_them_and_keep_their_lines():
    pts = _polyline([70, 90], [0.03, 0.005, 0.03])  # joined 160° > 120°
    out, count = merge_close_bends(pts, math.radians(120), D_MIN)
    assert count == 1 and len(out) == len(pts)
    check_fabricable(out, math.radians(120), D_MIN)
    np.testing.assert_allclose(out[:11], pts[:11], atol=1e-12)  # the first leg and its bend stay
    leg = pts[-1] - pts[-11]
    moved = out[-11] - pts[-1]  # the second bend slid along the second leg's line
    assert np.linalg.norm(np.cross(moved, leg)) <= 1e-12 and out[-1] == pytest.approx(pts[-1])
    assert _bends(out) == pytest.approx([70 + 44.42, 90 - 44.42], abs=0.01)


def test_a_short_straight_after_a_coil_is_lengthened_where_a_join_would_exceed_alpha_max():
    pts = _polyline([10, 10, 70, 70], [0.004, 0.004, 0.02, 0.004, 0.03], per_straight=4)
    out, count = merge_close_bends(pts, math.radians(120), D_MIN, frozen=[(4, 12)])
    assert count == 1
    np.testing.assert_array_equal(out[:13], pts[:13])  # the coil stand-in stays
    bends = [k for k, a in enumerate(bend_angles(out), start=1) if a > 1e-4]
    assert bends[2:] == [12, 16] and np.linalg.norm(out[16] - out[12]) == pytest.approx(D_MIN)
    assert max(bend_angles(out)) <= math.radians(120) + 1e-9


def test_joins_do_not_chain_and_frozen_ranges_stay():
    pts = _polyline([30, 25, 20], [0.003, 0.0007, 0.001, 0.0038], per_straight=4)
    joined, count = merge_close_bends(pts, math.radians(170), D_MIN)
    assert count == 2  # one join, then the joined bend's short straight lengthened, not joined again
    assert len(_bends(joined)) == 2
    check_fabricable(joined, math.radians(170), D_MIN)
    assert np.linalg.norm(joined - pts, axis=1).max() <= D_MIN
    frozen = merge_close_bends(pts, math.radians(170), D_MIN, frozen=[(0, len(pts) - 1)])
    assert frozen[1] == 0
    np.testing.assert_array_equal(frozen[0], pts)


def test_a_bend_next_to_a_coil_joins_at_the_coil_end_and_the_coil_stays():
    # A "coil" stand-in (frozen, its own bends), then a short straight to a bend: the chord of the
    # frozen range is what the machine bends, so the two bends join at the range's end.
    pts = _polyline([10, 10, 25, 40], [0.004, 0.004, 0.02, 0.004, 0.03], per_straight=4)
    first, last = 4, 12  # the frozen range ends at the 25° bend
    joined, count = merge_close_bends(pts, math.radians(120), D_MIN, frozen=[(first, last)])
    assert count == 1
    np.testing.assert_array_equal(joined[:last + 1], pts[:last + 1])
    chords = np.vstack([joined[:first + 1], joined[last:]])
    assert len(_bends(chords)) == 2  # the chord's two ends; the bend after the coil is gone
    np.testing.assert_allclose(joined[-1], pts[-1], atol=1e-12)
    check_fabricable(chords, math.radians(120), D_MIN)
    before = np.vstack([pts[:first + 1], pts[last:]])
    with pytest.raises(FabricationError):
        check_fabricable(before, math.radians(120), D_MIN)


def test_a_bend_between_two_short_straights_is_straightened_through():
    # Two templates in series on a curved wire meet at a bend, each ending in d_min/2 or more:
    # the junction bend goes, its neighbours take up its turn, their straight reaches d_min.
    pts = _polyline([80, 40, 80], [0.03, 0.0045, 0.0045, 0.03], per_straight=4)
    joined, count = merge_close_bends(pts, math.radians(120), D_MIN)
    assert count == 1
    assert len(_bends(joined)) == 2
    np.testing.assert_allclose(joined[[0, 4, 12, -1]], pts[[0, 4, 12, -1]], atol=1e-12)
    assert sum(_bends(joined)) == pytest.approx(200.0)  # planar: the turn is conserved
    check_fabricable(joined, math.radians(120), D_MIN)


def _rotated(d: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    """d turned about the unit ``axis`` by ``degrees`` (Rodrigues)."""
    a = math.radians(degrees)
    return d * math.cos(a) + np.cross(axis, d) * math.sin(a) + axis * np.dot(axis, d) * (1 - math.cos(a))


def _spatial(turns: list[tuple[np.ndarray, float]], lengths: list[float], per_straight: int = 8) -> np.ndarray:
    """Polyline along +x first: straights of ``lengths``, turning between them about each
    (axis, degrees); each axis is projected normal to the current direction."""
    pts, d = [np.zeros(3)], np.array([1.0, 0.0, 0.0])
    for i, length in enumerate(lengths):
        pts += [pts[-1] + d * length * (k + 1) / per_straight for k in range(per_straight)]
        if i < len(turns):
            axis, degrees = turns[i]
            axis = axis - np.dot(axis, d) * d
            d = _rotated(d, axis / np.linalg.norm(axis), degrees)
    return np.array(pts)


def test_bends_in_different_planes_join_on_the_straight_whose_bend_is_at_the_limit():
    # A template ends in a 120° bend (at α_max), a 6° junction bend tilts into another plane,
    # 4 mm later the next template's 100° bend: the two straights pass each other. The corner
    # on the first straight keeps the 120° bend; the short straight's midpoint would not.
    z, x = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    pts = _spatial([(z, 120.0), (x + z, 6.0), (x, 100.0), (z, 30.0)],
                   [0.010, 0.0095, 0.004, 0.010, 0.010])
    with pytest.raises(FabricationError, match="shorter than d_min"):
        check_fabricable(pts, math.radians(120), D_MIN)
    joined, count = merge_close_bends(pts, math.radians(120), D_MIN)
    assert count == 1
    check_fabricable(joined, math.radians(120), D_MIN)
    assert max(_bends(joined)) == pytest.approx(120.0, abs=1e-6)  # the limit bend is kept as it was
    assert len(joined) == len(pts)


@pytest.mark.parametrize("reverse", [False, True])
def test_a_coil_chord_extended_meets_the_next_templates_bend_and_both_neighbours_keep_their_angles(reverse):
    # A coil stand-in (frozen) whose chord meets the next template at an 11° junction, 5 mm
    # before that template's 103° bend, then another 103° bend 10 mm on. Dropping the 103°
    # bend would turn the next one over α_max; the chord extended to meet the straight after
    # the 103° bend joins them into one bend and keeps both neighbours' angles. Reversed, the
    # coil comes after the bends.
    pts = _polyline([10, 10, 11, 103, 103], [0.004, 0.004, 0.02, 0.005, 0.010, 0.03], per_straight=4)
    first, last = 4, 12
    if reverse:
        pts, (first, last) = pts[::-1].copy(), (len(pts) - 1 - last, len(pts) - 1 - first)

    def chords(points: np.ndarray) -> np.ndarray:
        return np.vstack([points[:first + 1], points[last:]])

    with pytest.raises(FabricationError, match="shorter than d_min"):
        check_fabricable(chords(pts), math.radians(120), D_MIN)
    joined, count = merge_close_bends(pts, math.radians(120), D_MIN, frozen=[(first, last)])
    assert count == 1
    np.testing.assert_array_equal(joined[first:last + 1], pts[first:last + 1])
    check_fabricable(chords(joined), math.radians(120), D_MIN)
    angles = _bends(chords(joined))
    assert (angles[0] if reverse else angles[-1]) == pytest.approx(103.0)  # the bend beyond is kept
    np.testing.assert_allclose(joined[[0, -1]], pts[[0, -1]], atol=1e-12)



def test_a_join_that_would_shorten_the_next_straight_below_d_min_is_not_made():
    # A bone chain's corner (28.5°) 2 mm before a template's first bend (60° the other way),
    # 8 mm on its 120° apex, 7 mm on its last bend: joined where the outer straights meet, the
    # corner would sit 6.2 mm from the apex, which can move neither way.
    pts = _polyline([30, -28.5, 60, 120, -60], [0.03, 0.012, 0.002, 0.008, 0.007, 0.03])
    merged, count = merge_close_bends(pts, math.radians(120), D_MIN)
    # Not joined (it would make the 6.2 mm straight), nor slid along a straight (the apex
    # cannot move): the template's first bend slides along the 2 mm straight's line, turning
    # the 8 mm straight to the apex, which stays.
    assert count == 1 and len(_bends(merged)) == 5
    check_fabricable(merged, math.radians(120), D_MIN)
    np.testing.assert_array_equal(merged[:21], pts[:21])
    np.testing.assert_allclose(merged[-21:], pts[-21:], atol=1e-12)  # from the apex on


def test_a_short_straight_next_to_a_joined_bend_is_lengthened_by_sliding_that_bend():
    # A template's last bend (21°), a bone chain's corner 3.5 mm on (27°) and the next template's
    # first bend 2 mm after it (60°): the closest pair joins (87°), which leaves 5.2 mm to the
    # 21° bend; that one cannot slide back (7.6 mm to the bend before it), so the joined bend
    # slides along its 27.5 mm straight.
    pts = _polyline([90, 21, 27, 60, 90], [0.03, 0.0076, 0.0035, 0.002, 0.0275, 0.007, 0.03])
    out, count = merge_close_bends(pts, math.radians(120), D_MIN)
    assert count == 2 and len(out) == len(pts)
    check_fabricable(out, math.radians(120), D_MIN)
    np.testing.assert_array_equal(out[:21], pts[:21])  # up to the 21° bend, nothing moves
    assert _bends(out)[0] == 90.0 and _bends(out)[-1] == 90.0 and len(_bends(out)) == 4
    np.testing.assert_allclose(out[-21:], pts[-21:], atol=1e-12)  # the last two straights keep their lines
