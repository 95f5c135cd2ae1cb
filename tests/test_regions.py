"""Growing Stage 1's labelled runs into template regions (method.md §3)."""

from __future__ import annotations

import numpy as np
from bendit.core.regions import grow_regions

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
