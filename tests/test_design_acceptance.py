"""Issue 4's acceptance on the three example specs, run with their own options (all stages,
default iterations): fabricable, within yield, every stage recorded, and the final max error at
most a quarter of the input baseline's: the finger 46.5 -> 4.9 mm, the dinosaur leg 4.6 -> 0.7
mm, the lamp 7.5 -> 1.1 mm (mechanics revision 8). Each one's targets are a reference wire's,
softened where a design must soften (scripts/make_design_specs). A branching character (a body
and two arms joined at its top: three ends at one joint, a cable and a hand weight on each arm)
is held to the same (15.0 -> 1.00 mm). The leg with a rigid-bone leg's targets, which no design
reaches exactly, is a benchmark (scripts/bench_design), not held to the bar."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from bendit.pipeline import design_spec, simulate_spec

DATA = Path(__file__).parent / "data"
STAGES = ["input", "material", "generic", "fabricable"]
_results: dict[str, dict] = {}


def designed(name: str) -> dict:
    if name not in _results:
        _results[name] = design_spec(json.loads((DATA / f"{name}.json").read_text()))
    return _results[name]


EXAMPLES = ["finger", "dino_leg", "lamp", "branching_character"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_all_stages_give_a_fabricable_wire_within_yield(name):
    result = designed(name)
    assert [s["name"] for s in result["stages"]] == STAGES
    for stage in result["stages"]:
        assert stage["error_max"] > 0 and stage["seconds"] > 0, stage
    assert result["summary"]["fabricable"], result["notes"]
    assert result["summary"]["max_stress_ratio"] <= 1.0 + 1e-3
    assert all(t["type"] != "TG" for rod in result["rods"] for t in rod["templates"])


@pytest.mark.parametrize("name", EXAMPLES)
def test_final_max_error_is_at_most_a_quarter_of_the_baseline(name):
    result = designed(name)
    baseline, final = result["stages"][0]["error_max"], result["summary"]["error_max"]
    assert final <= 0.25 * baseline, (baseline, final)


@pytest.mark.parametrize("name", EXAMPLES)
def test_the_embedded_spec_simulates_to_the_designed_markers(name):
    """Joined pieces, cables guided across them, gravity and a bulb: the result's spec is the
    designed wire (tests/test_design_result_spec.py has the details)."""
    result = designed(name)
    again = simulate_spec(result["spec"])
    for pose, redo in zip(result["poses"], again["poses"], strict=True):
        for marker, x in pose["markers"].items():
            assert np.linalg.norm(np.subtract(redo["markers"][marker], x)) < 1e-7, (pose["name"], marker)
