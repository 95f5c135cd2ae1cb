"""Pin-radius feed model against values computed by hand."""

from __future__ import annotations

import math

import pytest
from bendit.fabrication.pin_radius import arc_length, feed_lengths, setback


def test_setback_and_arc_at_90_degrees_and_3_mm():
    assert setback(0.003, math.pi / 2) == pytest.approx(0.003)  # R·tan 45° = R
    assert arc_length(0.003, math.pi / 2) == pytest.approx(0.0047124, abs=1e-7)  # 3·π/2 mm
    # Notes §1: each 90° bend at R = 3 mm shortens the wire by 2R − Rπ/2 = 1.29 mm.
    assert 2 * setback(0.003, math.pi / 2) - arc_length(0.003, math.pi / 2) == pytest.approx(
        0.00129, abs=5e-6)


def test_feeds_for_two_bends_by_hand():
    # Straights 20, 30, 25 mm; bends 90° then 60°; R = 2 mm.
    # s90 = 2 mm, a90 = π mm; s60 = 2·tan 30° = 1.1547 mm, a60 = 2π/3 = 2.0944 mm.
    feeds = feed_lengths([0.020, 0.030, 0.025], [math.pi / 2, math.pi / 3, 0.0], 0.002)
    assert feeds[0] * 1e3 == pytest.approx(20 - 2 + math.pi, abs=1e-9)
    assert feeds[1] * 1e3 == pytest.approx(30 - 2 - 1.1547005 + 2.0943951, abs=1e-6)
    assert feeds[2] * 1e3 == pytest.approx(25 - 1.1547005, abs=1e-6)
    developed = sum(feeds)  # the wire to cut
    assert developed * 1e3 == pytest.approx(75 - (4 - math.pi) - (2.309401 - 2.0943951), abs=1e-5)


def test_zero_radius_feeds_are_the_sharp_lengths():
    assert feed_lengths([0.01, 0.02], [1.0, 0.0], 0.0) == pytest.approx([0.01, 0.02])
