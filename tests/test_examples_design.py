"""The example design specs (finger, dinosaur leg, lamp): each validates, simulates with every
pose converged, and designs: not failed, no worse than the input baseline, within yield, every
stage recorded. The design runs with fewer optimiser iterations than the files ask for (the
files keep the defaults), to keep the whole module under a minute."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest
from bendit.pipeline import design_spec, simulate_spec
from bendit.spec import validate_spec

DATA = Path(__file__).parent / "data"
ADDON = Path(__file__).resolve().parents[1] / "addon"
EXAMPLES = ("finger", "dino_leg", "lamp")
# Optimiser iterations per stage in this test (the files use the default, 500).
TEST_MAX_ITERATIONS = {"finger": 150, "dino_leg": 60, "lamp": 60}
STRESS_TOLERANCE = 1e-3
ALL_STAGES = ("material", "generic", "fabricable")


def load(name: str) -> dict:
    return json.loads((DATA / f"{name}.json").read_text())


_designs: dict[str, dict] = {}


def designed(name: str) -> dict:
    """design_spec of the example with the test's iteration limit, computed once per module."""
    if name not in _designs:
        spec = load(name)
        spec.setdefault("options", {})["max_iterations"] = TEST_MAX_ITERATIONS[name]
        try:
            _designs[name] = design_spec(spec)
        except Exception as exc:  # remembered, so a failing design costs its time only once
            _designs[name] = exc
    if isinstance(_designs[name], Exception):
        raise _designs[name]
    return _designs[name]


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_validates(name):
    assert validate_spec(load(name)) == []
    run = subprocess.run([sys.executable, "-m", "bendit", "validate", str(DATA / f"{name}.json")],
                         capture_output=True, text=True, env={"PYTHONPATH": str(ADDON), "PATH": ""})
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "ok"


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_simulates_with_every_pose_converged(name):
    spec = load(name)
    result = simulate_spec(spec)
    assert result["status"] == "converged"
    assert [p["name"] for p in result["poses"]] == [p["name"] for p in spec["poses"]]
    for pose in result["poses"]:
        assert pose["converged"], pose["name"]
        assert pose["max_stress_ratio"] <= 1.0, pose["name"]
        assert set(pose["error"]) == set(spec_pose(spec, pose["name"])["targets"])


def spec_pose(spec: dict, name: str) -> dict:
    return next(p for p in spec["poses"] if p["name"] == name)


def test_dino_leg_and_lamp_are_the_cases_they_claim_to_be():
    leg = load("dino_leg")
    edges = sum(round(_length(r["points"]) / r["segment_length"]) for r in leg["rods"])
    assert 40 <= edges <= 60
    assert 0.1 <= sum(_length(r["points"]) for r in leg["rods"]) <= 0.15
    assert len(leg["cables"]) == 3 and len(leg["poses"]) == 4
    assert all(c["max_tension"] == 10.0 and "anchor_box" in c for c in leg["cables"])
    assert leg["material"]["radius"] == 0.0005 and not any(leg.get("gravity", [0, 0, 0]))
    assert len(leg["joints"]) == len(leg["rods"]) - 1
    lamp = load("lamp")
    assert lamp["material"]["radius"] == 0.001 and lamp["gravity"][2] < 0
    assert len(lamp["rods"][0]["points"]) >= 25 and 0.28 <= _length(lamp["rods"][0]["points"]) <= 0.32
    assert len(lamp["cables"]) == 1 and lamp["masses"][0]["s"] == 1.0
    assert lamp["supports"][0]["type"] == "clamp"
    # The bulb's targets lie on one straight line, equally spaced.
    import numpy as np

    targets = np.array([p["targets"]["bulb"] for p in lamp["poses"]])
    assert len(targets) == 5
    steps = np.diff(targets, axis=0)
    assert np.allclose(steps, steps[0], atol=2e-6)


def _length(points) -> float:
    import numpy as np

    return float(np.linalg.norm(np.diff(np.asarray(points, float), axis=0), axis=1).sum())


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_designs_no_worse_than_the_baseline_and_within_yield(name):
    result = designed(name)
    stages = result["stages"]
    assert result["status"] != "failed", stages
    assert stages and stages[0]["name"] == "input"
    for stage in stages:
        assert stage["status"] != "failed", stage
        assert isinstance(stage["seconds"], float) and stage["seconds"] > 0, stage
        assert isinstance(stage["iterations"], int) and stage["iterations"] >= 1, stage
        assert stage["iterations"] <= TEST_MAX_ITERATIONS[name] + 1, stage
        assert stage["max_stress_ratio"] <= 1.0 + STRESS_TOLERANCE, stage
        assert 0.0 <= stage["error_mean"] <= stage["error_max"], stage
    baseline, final = stages[0], stages[-1]
    assert final["error_max"] <= baseline["error_max"] + 1e-9, (
        f"{name}: final stage '{final['name']}' max error {final['error_max'] * 1e3:.3f} mm is worse "
        f"than the input baseline's {baseline['error_max'] * 1e3:.3f} mm")
    # The result's poses are the final stage's point.
    assert result["summary"]["error_max"] == pytest.approx(final["error_max"], rel=1e-6, abs=1e-9)
    assert result["summary"]["max_stress_ratio"] <= 1.0 + STRESS_TOLERANCE
    for pose in result["poses"]:
        assert pose["max_stress_ratio"] <= 1.0 + STRESS_TOLERANCE, pose["name"]
        assert all(t >= 0.0 for t in pose["tensions"].values()), pose["name"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_stages_run_in_order_and_skips_are_explained(name):
    result = designed(name)
    requested = load(name).get("options", {}).get("stages", list(ALL_STAGES))
    ran = [s["name"] for s in result["stages"]]
    assert ran == ["input", *[s for s in requested if s in ran]], ran
    skipped = [s for s in requested if s not in ran]
    if skipped:  # the first skip must be explained; the later stages build on it
        assert any(skipped[0] in note for note in result.get("notes", [])), (
            f"{name}: stage '{skipped[0]}' did not run and no note says why: {result.get('notes')}")


def test_design_does_not_modify_the_spec():
    spec = load("finger")
    spec["options"]["max_iterations"] = 5
    spec["options"]["stages"] = []
    before = copy.deepcopy(spec)
    design_spec(spec)
    assert spec == before
