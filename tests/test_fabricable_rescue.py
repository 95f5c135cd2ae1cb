"""Stage 3's start rescue (fabricable_stage._rescue_start): where the best matches' wire starts
far off the generic stage's, each slot in turn takes the candidate, among its next ones, with
the lowest start objective; otherwise the picks stay. The start evaluation is replaced by a
table, so what is checked is the choice, not the physics (scripts/stress_design measures that)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from bendit.core import fabricable_stage as fs


def generic_outcome(error: float):
    return SimpleNamespace(stage=SimpleNamespace(evaluation=SimpleNamespace(error_max=np.array([error]))))


def run(monkeypatch, start_error: float, cost) -> list[int]:
    """Two slots with five candidates each; ``cost(i, j)`` is the start objective with slot 0 on
    its candidate i and slot 1 on j."""
    choices = [SimpleNamespace(index=0, candidates=list(range(5))) for _ in range(2)]

    def start(built0, cs, generic, threads):
        return cost(cs[0].index, cs[1].index), start_error

    monkeypatch.setattr(fs, "_start", start)
    fs._rescue_start(None, choices, generic_outcome(0.004), 2, None)
    return [c.index for c in choices]


def test_a_start_close_to_the_generic_one_keeps_the_best_matches(monkeypatch):
    assert run(monkeypatch, fs.START_LOST * 0.004, lambda i, j: float(-i - j)) == [0, 0]


def test_a_lost_start_takes_the_cheapest_candidate_slot_by_slot(monkeypatch):
    table = np.array([[9.0, 8.0, 7.0, 9.0, 9.0],
                      [9.0, 9.0, 9.0, 9.0, 9.0],
                      [5.0, 9.0, 9.0, 9.0, 1.0],  # slot 1 on its candidate 4 only pays with slot 0 on 2
                      [9.0, 9.0, 9.0, 9.0, 9.0],
                      [9.0, 9.0, 9.0, 9.0, 9.0]])
    assert run(monkeypatch, 1.0, lambda i, j: float(table[i, j])) == [2, 4]


def test_no_candidate_better_than_the_pick_keeps_it(monkeypatch):
    assert run(monkeypatch, 1.0, lambda i, j: 0.0 if (i, j) == (0, 0) else 1.0) == [0, 0]


def test_a_failing_equilibrium_never_wins(monkeypatch):
    assert run(monkeypatch, np.inf, lambda i, j: np.inf if i else 3.0) == [0, 0]


@pytest.mark.parametrize("first", [0, 3])
def test_only_the_next_alternatives_are_tried(monkeypatch, first):
    tried = []
    choices = [SimpleNamespace(index=first, candidates=list(range(12)))]

    def start(built0, cs, generic, threads):
        tried.append(cs[0].index)
        return 1.0, 1.0

    monkeypatch.setattr(fs, "_start", start)
    fs._rescue_start(None, choices, generic_outcome(0.004), 2, None)
    assert tried == [first, *range(first + 1, first + fs.ALTERNATIVES)]

