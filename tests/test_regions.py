"""Growing Stage 1's labelled runs into template regions (method.md §3)."""

from __future__ import annotations

import numpy as np
from bendit.core.regions import corner_nodes, grow_regions

L = 0.02


def _mask(n: int, *runs: tuple[int, int]) -> np.ndarray:
    m = np.zeros(n, bool)
    for a, b in runs:
        m[a:b] = True
    return m


def test_a_short_run_grows_to_one_template_centred_on_it():
    edges = np.full(40, 0.0025)  # 0.1 m
    (region,) = grow_regions("r", edges, _mask(40, (18, 20)), L)
    assert region.templates == 1
    assert np.isclose((region.s_end - region.s_start) * 0.1, L)
    assert np.isclose(0.5 * (region.s_start + region.s_end) * 0.1, 0.0475)


def test_runs_that_meet_while_growing_merge():
    edges = np.full(40, 0.0025)
    regions = grow_regions("r", edges, _mask(40, (10, 12), (16, 18)), L)
    assert len(regions) == 1 and regions[0].templates == 2


def test_a_rod_holds_only_whole_templates():
    edges = np.full(12, 0.0025)  # 0.03 m: room for one template, not two
    (region,) = grow_regions("r", edges, np.ones(12, bool), L)
    assert region.templates == 1
    assert np.isclose((region.s_end - region.s_start) * 0.03, L)
    assert grow_regions("r", np.full(6, 0.0025), np.ones(6, bool), L) == []  # shorter than l


def test_a_bone_rounded_to_a_hair_under_two_templates_holds_two():
    # The dinosaur leg's shin: 40 mm between micrometre-rounded joints sums to 39.9999 mm, and
    # its knee and ankle ends soften apart.
    edges = np.full(16, 0.0399999 / 16)
    regions = grow_regions("r", edges, _mask(16, (0, 5), (9, 16)), L)
    assert sum(r.templates for r in regions) == 2
    assert np.isclose(regions[0].s_start, 0.0) and np.isclose(regions[-1].s_end, 1.0, atol=1e-4)


def _ends(region, total: float) -> np.ndarray:
    return region.s_start * total + L * np.arange(region.templates + 1)


def test_a_guide_inside_a_region_ends_up_at_a_template_end_by_shifting_the_region():
    edges = np.full(40, 0.0025)  # 0.1 m; the run 45-50 mm grows to one template 37.5-57.5 mm
    (region,) = grow_regions("r", edges, _mask(40, (18, 20)), L, pinned=(0.040,))
    assert region.templates == 1
    assert np.isclose(np.abs(_ends(region, 0.1) - 0.040).min(), 0.0, atol=1e-12)
    assert region.s_start * 0.1 <= 0.045 + 1e-12 and region.s_end * 0.1 >= 0.050 - 1e-12  # still covers


def test_a_guide_in_the_middle_of_a_region_takes_one_more_template():
    edges = np.full(40, 0.0025)  # the run 42.5-57.5 mm: one template, 40-60 mm, guide at 50 mm
    (region,) = grow_regions("r", edges, _mask(40, (17, 23)), L, pinned=(0.050,))
    assert region.templates == 2
    assert np.isclose(np.abs(_ends(region, 0.1) - 0.050).min(), 0.0, atol=1e-12)
    assert region.s_start * 0.1 <= 0.0425 + 1e-12 and region.s_end * 0.1 >= 0.0575 - 1e-12


def test_a_guide_the_region_cannot_clear_leaves_it_as_grown():
    edges = np.full(12, 0.0025)  # 0.03 m holds one template: no room to shift far or add one
    unpinned = grow_regions("r", edges, _mask(12, (4, 8)), L)
    pinned = grow_regions("r", edges, _mask(12, (4, 8)), L, pinned=(0.015,))
    assert pinned == unpinned


def test_corners_are_the_vertices_turning_by_fifteen_degrees_or_more():
    turns = np.radians(np.cumsum([0.0, 5.0, 14.9, 65.0, 0.0, 16.0]))
    steps = 0.005 * np.c_[np.cos(turns), np.sin(turns), 0 * turns]
    points = np.vstack([[0.0, 0.0, 0.0], np.cumsum(steps, axis=0)])
    assert corner_nodes(points, 0.005) == (3, 5)  # the 14.9° turn is smooth enough to template across
    assert corner_nodes(points, 0.01) == (3,)  # the 16° corner would leave 5 mm beyond it: no template


def test_a_smooth_curve_given_by_coarse_points_has_no_corners():
    # 20° at every 5 mm vertex, as a spline's control polygon: each turn is no joint.
    turns = np.radians(20.0 * np.arange(12))
    steps = 0.005 * np.c_[np.cos(turns), np.sin(turns), 0 * turns]
    assert corner_nodes(np.vstack([[0.0, 0.0, 0.0], np.cumsum(steps, axis=0)]), 0.02) == ()


def test_a_run_across_a_corner_softens_both_sides_with_templates_ending_at_the_corner():
    # A knee at 40 mm of an 80 mm wire, softened from 32.5 to 47.5 mm: one template centred
    # on it would cut the corner; instead each side takes one that ends there.
    edges = np.full(32, 0.0025)
    regions = grow_regions("r", edges, _mask(32, (13, 19)), L, corners=(16,))
    assert [r.templates for r in regions] == [1, 1]
    assert np.isclose(regions[0].s_end * 0.08, 0.04) and np.isclose(regions[1].s_start * 0.08, 0.04)
    (centred,) = grow_regions("r", edges, _mask(32, (13, 19)), L)
    assert centred.s_start * 0.08 < 0.04 < centred.s_end * 0.08


def test_a_piece_between_corners_shorter_than_l_gets_no_template():
    edges = np.full(32, 0.0025)  # corners at 35 and 50 mm: the 15 mm between them holds none
    assert grow_regions("r", edges, _mask(32, (15, 19)), L, corners=(14, 20)) == []


def test_runs_merged_past_what_the_piece_holds_keep_the_template_on_labelled_wire():
    # A random bone chain (stress seed 209): a 38.7 mm bone holds one template; runs near both
    # ends grow into each other, and the merged span centred in the bone covered neither.
    edges = np.full(10, 0.00387)
    regions = grow_regions("r", edges, _mask(10, (1, 2), (9, 10)), L)
    assert len(regions) == 1 and regions[0].templates == 1
    a, b = regions[0].s_start * 0.0387, regions[0].s_end * 0.0387
    assert np.isclose(b - a, L)
    covers = [a - 1e-12 <= r0 and r1 <= b + 1e-12 for r0, r1 in ((0.00387, 0.00774), (0.03483, 0.0387))]
    assert any(covers)
