"""A design result's poses are checked against ``simulate`` on its own spec, from rest
(pipeline.unreproduced_notes): a design that followed a branch a cold solve misses says so."""

from __future__ import annotations

import copy
import json
from pathlib import Path

from bendit.pipeline import simulate_spec, unreproduced_notes

SPEC = json.loads((Path(__file__).parent / "data" / "minimal_finger.json").read_text())


def _as_designed(stage: str) -> dict:
    result = simulate_spec(SPEC)
    result["summary"]["stage"] = stage
    return result


def test_a_pose_simulated_again_where_the_design_left_it_gets_no_note():
    assert unreproduced_notes(_as_designed("fabricable")) == []


def test_a_pose_the_wire_does_not_settle_in_from_rest_is_noted():
    result = _as_designed("fabricable")
    pose = result["poses"][0]
    marker = next(iter(pose["markers"]))
    pose["markers"][marker] = [x + 0.002 for x in pose["markers"][marker]]  # another equilibrium's
    (note,) = unreproduced_notes(result)
    assert note.startswith(f"pose '{pose['name']}': simulated again from rest") and "settles 3.46 mm" in note


def test_a_stage_one_result_is_not_checked():
    # Its spec is the input wire, whose poses the softening does not reach (docs/spec.md).
    result = _as_designed("material")
    result["poses"][0]["markers"] = {m: [9.0, 9.0, 9.0] for m in result["poses"][0]["markers"]}
    assert unreproduced_notes(copy.deepcopy(result)) == []
