"""When the design's fabricable wire misses the targets by more than the input wire, in the mean
and at the worst marker, the input wire is the result (design_run._worse_than_input); never
with template pins, which are the user's choice: a note says so instead. Where the fabricable
templates lose most of what the generic ones reached, a note says so
(fabricable_tries.lost_to_matches)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from bendit.core.design_run import _worse_than_input
from bendit.core.fabricable_tries import lost_to_matches


def _outcome(mean: float, worst: list[float], name: str = "generic") -> SimpleNamespace:
    return SimpleNamespace(name=name, evaluation=SimpleNamespace(error_mean=mean, error_max=np.array(worst)))


def _spec(pins: list | None = None) -> dict:
    return {"options": {"template_pins": pins or []}}


@pytest.mark.parametrize(("final", "expected", "note"), [
    (_outcome(0.02, [0.05, 0.01]), True, "max 50.00 mm against 8.00 mm"),  # worse in both
    # Worse on one count only: kept, and said (it had been kept silently).
    (_outcome(0.02, [0.007, 0.006]), False, "mean error (20.00 mm) is above the input wire's (4.00 mm)"),
    (_outcome(0.003, [0.05, 0.001]), False, "max error (50.00 mm) is above the input wire's (8.00 mm)"),
    (_outcome(0.002, [0.004, 0.003]), False, None),  # better
    # Worse by less than the note's 0.01 mm: "11.29 mm is above 11.29 mm" had been said.
    (_outcome(0.003, [0.008000004, 0.001]), False, None),
])
def test_the_input_wire_wins_only_when_the_design_is_worse_in_both(final, expected, note):
    notes: list[str] = []
    baseline = _outcome(0.004, [0.008, 0.002])
    assert _worse_than_input(_spec(), final, baseline, notes) is expected
    if note is None:
        assert notes == []
    else:
        (only,) = notes
        assert note in only


def test_template_pins_keep_the_design_with_a_note_when_it_is_worse_in_both():
    # It had been kept silently, though worse than the input wire on both counts.
    notes: list[str] = []
    pins = [{"rod": "w", "slot": 0, "type": "T3"}]
    assert not _worse_than_input(_spec(pins), _outcome(0.02, [0.05]), _outcome(0.004, [0.008]), notes)
    (only,) = notes
    assert "pinned fabricable design misses the targets by more than the input wire" in only
    assert "max 50.00 mm against 8.00 mm, mean 20.00 mm against 4.00 mm" in only
    assert "options.template_pins" in only


def test_template_pins_better_than_the_input_wire_get_no_note():
    notes: list[str] = []
    pins = [{"rod": "w", "slot": 0, "type": "T3"}]
    assert not _worse_than_input(_spec(pins), _outcome(0.002, [0.004]), _outcome(0.004, [0.008]), notes)
    assert notes == []


@pytest.mark.parametrize(("generic", "fabricable", "noted"), [
    (0.0102, 0.0955, True),  # reachable seed 9: the matches, scoring up to 0.33, behave unlike T_G
    (0.0102, 0.0150, False),  # within twice the generic stage's error
    (0.0002, 0.0008, False),  # four times, but by less than a millimetre
])
def test_a_fabricable_stage_far_behind_the_generic_one_gets_a_note(generic, fabricable, noted):
    slots = [SimpleNamespace(score=score) for score in (0.18, 0.33, None)]  # None: a pinned T0, say
    shape = SimpleNamespace(stage=_outcome(0.0, [fabricable]), slots=slots)
    notes = lost_to_matches(_outcome(0.0, [generic]), shape)
    assert bool(notes) == noted
    if noted:
        assert "95.50 mm" in notes[0] and "10.20 mm" in notes[0] and "0.33" in notes[0]
