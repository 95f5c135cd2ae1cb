"""Stage 3's in-wire choice (options.template_choice "wire", core/wire_choice.py): each slot may
also take the best instance of every type retrieval left out, a greedy sweep keeps per slot the
type whose wire starts lowest, and the design keeps that try only where it ends better."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from bendit.core.wire_choice import best_of_each_type, sweep
from bendit.pipeline import design_spec
from bendit.spec import SpecError, normalize_spec

DATA = Path(__file__).parent / "data"


def match(kind: str, score: float) -> SimpleNamespace:
    return SimpleNamespace(type=kind, score=score)


def test_each_type_gives_its_best_accepted_instance_in_score_order():
    found = [match("T3", 0.1), match("T0", 0.11), match("T3", 0.12), match("T9", 0.2), match("T9", 0.21),
             match("T10", 0.3), match("T2", 0.4)]
    rejected = {id(found[3])}  # the best T9 fails its check: the next T9 stands in
    out = best_of_each_type(found, lambda m: id(m) not in rejected, skip={"T2"})
    assert [(m.type, m.score) for m in out] == [("T3", 0.1), ("T9", 0.21), ("T10", 0.3)]


def choice(types: list[str | None], pinned: str | None = None) -> SimpleNamespace:
    return SimpleNamespace(candidates=[None if t is None else match(t, 0.0) for t in types], index=0,
                           pinned=pinned)


def test_the_sweep_keeps_per_slot_the_type_with_the_lowest_wire_cost_given_the_slots_before():
    # Slot 0: candidates T3, T3 (a second of a type is never tried), T9, then T0 and an
    # unbuildable T5 (never tried). Slot 1: T2, T10.
    a = choice(["T3", "T3", "T9", None, "T5"])
    b = choice(["T2", "T10"])
    table = {(0, 0): 5.0, (1, 0): 0.0, (2, 0): 4.0, (4, 0): -9.0,
             (0, 1): 6.0, (2, 1): 3.0, (1, 1): -1.0, (4, 1): -9.0}
    tried = []

    def cost() -> float:
        tried.append((a.index, b.index))
        return table[(a.index, b.index)]

    sweep([a, b], cost)
    assert (a.index, b.index) == (2, 1)  # T9 (4 < 5), then T10 with it (3 < 4)
    assert tried == [(0, 0), (2, 0), (2, 1)]


def test_pinned_and_straight_slots_are_left_alone_and_a_failing_wire_never_wins():
    pinned, straight, free = choice(["T9", "T10"], pinned="T9"), choice([None, "T3"]), choice(["T1", "T4"])
    costs = iter([1.0, float("inf")])
    sweep([pinned, straight, free], lambda: next(costs))
    assert (pinned.index, straight.index, free.index) == (0, 0, 0)


def test_the_option_is_part_of_the_spec_and_checked():
    spec = json.loads((DATA / "minimal_finger.json").read_text())
    assert normalize_spec(spec)["options"]["template_choice"] == "similarity"
    spec["options"] = {"template_choice": "everything"}
    with pytest.raises(SpecError, match="options.template_choice"):
        normalize_spec(spec)


def _finger_both_ways(algorithm: str) -> tuple[dict, dict]:
    spec = json.loads((DATA / "finger.json").read_text())
    spec["options"]["algorithm"] = algorithm
    wire = copy.deepcopy(spec)
    wire["options"]["template_choice"] = "wire"
    return design_spec(spec), design_spec(wire)


@pytest.fixture(scope="module")
def finger_both_ways() -> tuple[dict, dict]:
    # The default by_stage. Which try wins moves with the optimiser's path: the wire's picks won
    # under mechanics revision 5 (coils T9 and T10, 3.98 mm against the retrieved 5.23 mm), MMA's
    # tied, and since standoff arms turn with their node the retrieved picks win (4.87 mm against
    # 5.18). So this checks what the option promises, not who wins.
    return _finger_both_ways("by_stage")


def test_the_wire_choice_is_kept_only_where_it_ends_better():
    retrieved, wire = _finger_both_ways("mma")
    assert wire["summary"]["error_max"] <= retrieved["summary"]["error_max"]
    kept = any("picks chosen in the wire were kept" in n for n in wire["notes"])
    assert kept == (wire["summary"]["error_max"] < retrieved["summary"]["error_max"]), wire["notes"]


def test_on_the_finger_the_wire_choice_reports_both_tries_and_keeps_the_better(finger_both_ways):
    retrieved, wire = finger_both_ways
    assert wire["summary"]["fabricable"] and wire["summary"]["max_stress_ratio"] <= 1
    (note,) = [n for n in wire["notes"] if "chosen in the wire" in n]
    found = re.search(r"max error ([0-9.]+) mm chosen in the wire, ([0-9.]+) mm retrieved", note)
    assert found, note
    in_wire, by_retrieval = float(found[1]), float(found[2])
    assert by_retrieval == pytest.approx(retrieved["summary"]["error_max"] * 1e3, abs=0.006)
    assert wire["summary"]["error_max"] * 1e3 == pytest.approx(min(in_wire, by_retrieval), abs=0.006)
    assert np.isclose(wire["stages"][-1]["error_max"], wire["summary"]["error_max"])
