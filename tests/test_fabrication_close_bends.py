"""Joining two bends closer than d_min into one (polyline_bends.merge_close_bends)."""

from __future__ import annotations

import math

import numpy as np
from bendit.fabrication.polyline_bends import bend_angles, check_fabricable, merge_close_bends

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


def test_a_join_that_would_exceed_alpha_max_is_not_made():
    pts = _polyline([90, 80], [0.03, 0.004, 0.03])
    joined, count = merge_close_bends(pts, math.radians(120), D_MIN)
    assert count == 0
    np.testing.assert_array_equal(joined, pts)


def test_joins_do_not_chain_and_frozen_ranges_stay():
    pts = _polyline([30, 25, 20], [0.003, 0.0007, 0.001, 0.0038], per_straight=4)
    joined, count = merge_close_bends(pts, math.radians(170), D_MIN)
    assert count == 1
    assert np.linalg.norm(joined - pts, axis=1).max() <= D_MIN
    frozen = merge_close_bends(pts, math.radians(170), D_MIN, frozen=[(0, len(pts) - 1)])
    assert frozen[1] == 0
    np.testing.assert_array_equal(frozen[0], pts)
