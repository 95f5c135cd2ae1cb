"""Stage 3's resorts (core/fabricable_stage.py, core/fabricable_tries.py): a repaired shape is kept even
when it misses the targets by more than the unrepaired one, which the machine cannot make; picks
that never hold together under the generic stage's tensions are refined from slack cables; the
best matches go first, and only a wire that cannot be made, or that loses most of what the
generic stage reached, is redone with the junction rule (the better of the two kept)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from bendit.core import fabricable_stage as fs
from bendit.core.stages import StageOutcome
from bendit.core.template_stages import ShapeOutcome

FAILED = "stage fabricable: equilibrium failed at the initial design"


def _stage(tensions: list[dict[str, float]], worst: float) -> StageOutcome:
    evaluation = SimpleNamespace(error_max=np.array([worst]), error_mean=worst / 2)
    return StageOutcome(name="fabricable", status="converged", seconds=1.0, iterations=100,
                        evaluation=evaluation, tensions=tensions, anchors={}, regions=[], labelled={})


def test_a_repair_found_only_from_slack_cables_is_kept_though_it_misses_by_more(monkeypatch):
    stage = _stage([{"flexor": 2.0}], worst=0.004)
    asked = []

    def run_stage(built, name, *, tensions, **_):
        asked.append(tensions)
        if tensions[0]["flexor"] > 0:
            raise RuntimeError(FAILED)
        return _stage(tensions, worst=0.006)

    monkeypatch.setattr(fs, "run_stage", run_stage)
    built0 = SimpleNamespace(spec={"options": {"max_iterations": 500}})
    redo = fs._reoptimise(built0, None, stage, "1 pair(s) of bends joined", threads=1, progress=None,
                          cancel=None)
    assert asked == [[{"flexor": 2.0}], [{"flexor": 0.0}]]
    assert redo is not None and float(redo.evaluation.error_max[0]) == 0.006
    assert redo.iterations == 200
    assert "1 pair(s) of bends joined; tensions and anchors re-optimised" in redo.message


def test_picks_that_never_hold_together_are_refined_first_picks_from_slack_cables(monkeypatch):
    choices = [fs._Choice(generic=None, matches=[], candidates=["A0", "A1", "A2", "A3", "A4"], pinned=None,
                          in_series=False, machine={}, junctions=(0.0, 0.0)) for _ in range(2)]
    refined = []

    def refine(built0, generic, picked, *_):
        refined.append(([c.pick for c in picked], generic.stage.tensions))
        if generic.stage.tensions[0]["flexor"] > 0:
            raise RuntimeError(FAILED)
        return "refined"

    monkeypatch.setattr(fs, "_choices", lambda *_: choices)
    monkeypatch.setattr(fs, "_next_candidates", lambda *_: False)
    monkeypatch.setattr(fs, "_rescue_start", lambda *_: None)
    monkeypatch.setattr(fs, "_step_one", lambda *_: False)
    monkeypatch.setattr(fs, "_refine", refine)
    generic = ShapeOutcome(stage=_stage([{"flexor": 2.0}], 0.003), built=None, shape=None, slots=[])
    built0 = SimpleNamespace(spec={"material": {}})
    assert fs.run_fabricable(built0, generic, threads=1, database=object()) == "refined"
    assert len(refined) == fs.PROBE_ROUNDS + 2
    assert refined[-2] == (["A3", "A3"], [{"flexor": 2.0}])  # every pick stepped on each round
    assert refined[-1] == (["A0", "A0"], [{"flexor": 0.0}])
    assert generic.stage.tensions == [{"flexor": 2.0}]  # the generic stage's outcome is not changed


def _shape(seconds: float, label: object, worst: float = 0.003) -> ShapeOutcome:
    stage = _stage([{"flexor": 1.0}], worst)
    stage.seconds = seconds
    return ShapeOutcome(stage=stage, built=label, shape=None, slots=[])


GENERIC = _shape(0.0, "generic", worst=0.003)


@pytest.mark.parametrize(("buildable", "tries", "seconds"), [
    ({False}, [False], 2.0),  # the best matches' wire can be made: kept
    ({True}, [False, True], 4.0),  # it cannot: again with the junction rule, both tries counted
])
def test_stage3_meets_the_junctions_up_front_only_where_the_repairs_could_not(monkeypatch, buildable,
                                                                             tries, seconds):
    from bendit.core import fabricable_tries

    calls = []

    def run_fabricable(built, generic, junctions, **_):
        calls.append(junctions)
        return _shape(2.0, junctions)

    monkeypatch.setattr(fabricable_tries, "run_fabricable", run_fabricable)
    monkeypatch.setattr(fabricable_tries, "result_fabricable", lambda built, *_: built in buildable)
    out = fabricable_tries.run_tries(None, GENERIC, {"threads": 1, "progress": None, "cancel": None}, [])
    assert calls == tries and out.built == tries[-1] and out.stage.seconds == seconds


@pytest.mark.parametrize(("first", "second", "kept"), [
    ((0.02, True), (0.005, True), True),  # lost (7x the generic error), the second closer: second
    ((0.02, True), (0.03, True), False),  # lost, the second further off: first
    ((0.02, True), (0.001, False), False),  # the second closer but unbuildable: first
    ((0.001, False), (0.03, True), True),  # the first unbuildable: the buildable second
])
def test_a_lost_or_unbuildable_first_try_is_redone_and_the_better_kept(monkeypatch, first, second, kept):
    from bendit.core import fabricable_tries

    tries = {False: _shape(2.0, False, first[0]), True: _shape(3.0, True, second[0])}
    buildable = {False: first[1], True: second[1]}
    monkeypatch.setattr(fabricable_tries, "run_fabricable",
                        lambda built, generic, junctions, **_: tries[junctions])
    monkeypatch.setattr(fabricable_tries, "result_fabricable", lambda built, *_: buildable[built])
    out = fabricable_tries.run_tries(None, GENERIC, {"cancel": None}, [])
    assert out.built is kept and out.stage.seconds == 5.0


@pytest.mark.parametrize("raises", [False, True])
def test_a_second_try_that_cannot_start_leaves_the_first(monkeypatch, raises):
    from bendit.core import fabricable_tries

    def run_fabricable(built, generic, junctions, **_):
        if junctions:
            raise RuntimeError(FAILED)
        return _shape(2.0, junctions)

    monkeypatch.setattr(fabricable_tries, "run_fabricable", run_fabricable)
    monkeypatch.setattr(fabricable_tries, "result_fabricable", lambda built, *_: False)
    notes: list[str] = []
    out = fabricable_tries.run_tries(None, GENERIC, {"cancel": None}, notes, raises=raises)
    assert out.built is False and notes == []


def test_a_stage3_that_cannot_start_either_way_ends_at_the_stage_before(monkeypatch):
    from bendit.core import fabricable_tries

    def run_fabricable(*_, **__):
        raise RuntimeError(FAILED)

    monkeypatch.setattr(fabricable_tries, "run_fabricable", run_fabricable)
    notes: list[str] = []
    assert fabricable_tries.run_tries(None, GENERIC, {"cancel": None}, notes) is None
    assert notes == [f"{FAILED}; the result is the previous stage's"]
    with pytest.raises(RuntimeError):
        fabricable_tries.run_tries(None, None, {"cancel": None}, [], raises=True)


@pytest.mark.parametrize(("third_buildable", "kept"), [(True, "third"), (False, False)])
def test_where_neither_try_can_be_bent_the_slots_at_the_bad_bends_are_made_straight(
        monkeypatch, third_buildable, kept):
    """Both tries unbuildable: a third with T0 pins at the bends the machine cannot make, kept
    (and noted) only if it can be bent; else the better of the first two stays."""
    from dataclasses import dataclass

    from bendit.core import fabricable_tries

    @dataclass
    class Built:
        spec: dict

    pins = [{"rod": "w", "slot": 1, "type": "T0"}]
    seen = []

    def run_fabricable(built, generic, junctions, **_):
        seen.append(built.spec["options"]["template_pins"])
        return _shape(1.0, "third" if len(seen) == 3 else junctions)

    monkeypatch.setattr(fabricable_tries, "run_fabricable", run_fabricable)
    monkeypatch.setattr(fabricable_tries, "result_fabricable",
                        lambda built, *_: third_buildable and built == "third")
    monkeypatch.setattr(fabricable_tries, "_pins_at_problems", lambda shape: pins)
    notes: list[str] = []
    built = Built({"options": {"template_pins": []}})
    out = fabricable_tries.run_tries(built, GENERIC, {"cancel": None}, notes)
    assert seen == [[], [], pins] and built.spec["options"]["template_pins"] == []  # the input is untouched
    assert out.built == kept and out.stage.seconds == 3.0
    assert (notes == ["fabricable: no picks could be bent at rod 'w' slot 1, which were made straight (T0)"]) \
        is third_buildable


def test_a_cancel_during_the_second_try_runs_no_third(monkeypatch):
    import threading

    from bendit.core import fabricable_tries

    stop, calls = threading.Event(), []

    def run_fabricable(built, generic, junctions, **_):
        calls.append(junctions)
        if len(calls) == 2:
            stop.set()  # Esc while the second try runs
        return _shape(1.0, len(calls))

    monkeypatch.setattr(fabricable_tries, "run_fabricable", run_fabricable)
    monkeypatch.setattr(fabricable_tries, "result_fabricable", lambda built, *_: False)
    monkeypatch.setattr(fabricable_tries, "_pins_at_problems",
                        lambda shape: [{"rod": "w", "slot": 1, "type": "T0"}])
    out = fabricable_tries.run_tries(None, GENERIC, {"cancel": stop}, [])
    assert calls == [False, True] and out.built in (1, 2)


@pytest.mark.parametrize(("stage", "before"),
                         [("generic", "the generic ones"), ("material", "Stage 1's softened wire")])
def test_the_lost_note_names_the_stage_the_templates_stand_for(stage, before):
    """With stages material and fabricable no generic stage runs: the note had said "the generic
    ones reached" Stage 1's error (the design audit)."""
    from bendit.core.fabricable_tries import lost_to_matches

    reached = SimpleNamespace(name=stage, evaluation=SimpleNamespace(error_max=np.array([0.2e-3, 0.23e-3])))
    missed = SimpleNamespace(stage=SimpleNamespace(evaluation=SimpleNamespace(error_max=np.array([1.59e-3]))),
                             slots=[SimpleNamespace(score=0.21)])
    (note,) = lost_to_matches(reached, missed)
    assert f"miss the targets by 1.59 mm where {before} reached 0.23 mm (best-match scores up to 0.21)" in note
