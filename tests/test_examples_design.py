"""The example design specs (finger, dinosaur leg, lamp): each validates, simulates with every
pose converged, and designs: not failed, no worse than the input baseline, within yield, every
stage recorded. The design runs with fewer optimiser iterations than the files ask for (the
files keep the defaults), to keep the whole module under a minute."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from itertools import pairwise
from pathlib import Path

import numpy as np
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


@pytest.mark.parametrize("name", [*EXAMPLES, "dino_leg_rigid"])
def test_example_validates(name):
    assert validate_spec(load(name)) == []
    run = subprocess.run([sys.executable, "-m", "bendit", "validate", str(DATA / f"{name}.json")],
                         capture_output=True, text=True, env={"PYTHONPATH": str(ADDON), "PATH": ""})
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "ok"


@pytest.mark.parametrize("name", [*EXAMPLES, "dino_leg_rigid"])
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
    rigid = load("dino_leg_rigid")
    assert {k: v for k, v in rigid.items() if k != "poses"} == {k: v for k, v in leg.items() if k != "poses"}
    assert [p["tensions"] for p in rigid["poses"]] == [p["tensions"] for p in leg["poses"]]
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
    targets = np.array([p["targets"]["bulb"] for p in lamp["poses"]])
    assert len(targets) == 5
    steps = np.diff(targets, axis=0)
    assert np.allclose(steps, steps[0], atol=2e-6)


def test_leg_and_lamp_are_what_their_generator_writes_and_the_lamp_is_within_reach():
    """The finger's and the leg's targets are a reference (softened) wire's equilibria, which
    --check recomputes. The lamp's sit on the line between a reference arm's slack and taut
    bulb positions; that arm's bulb path must pass close to every target, or the bar of
    test_design_acceptance would ask for more than any design can do."""
    script = ADDON.parent / "scripts" / "make_design_specs"
    # The bendit under test: the same environment as this process (the script imports it).
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    run = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True,
                         env=env, check=False)
    assert run.returncode == 0, run.stderr
    gap_mm = float(run.stdout.split("within")[1].split("mm")[0])
    assert 0.0 < gap_mm <= 3.0


@pytest.mark.parametrize("name", ["dino_leg", "dino_leg_rigid"])
def test_dino_leg_keyframes_turn_each_joint_only_the_way_some_cable_turns_it(name):
    """Cables only pull: a keyframe that turns a joint the way no cable's moment does is out of
    reach of any design (the bar of test_design_acceptance would then test nothing)."""
    leg = load(name)
    ends = [np.asarray(r["points"], float) for r in leg["rods"]]
    arms = _joint_moment_arms(leg, ends)  # (joints, cables), CCW in the x-z plane positive
    rest = [_direction(e[1] - e[0]) for e in ends]
    for pose in leg["poses"]:
        t = pose["targets"]
        chain = [ends[0][1], *(np.asarray(t[m], float) for m in ("ankle", "ball", "toe_tip"))]
        turned = [0.0] + [_direction(b - a) - rest[i + 1] for i, (a, b) in enumerate(pairwise(chain))]
        for joint, rotation in enumerate(np.diff(turned)):
            if abs(rotation) > np.radians(0.5):
                assert np.any(np.sign(rotation) * arms[joint] > 1e-3), (pose["name"], joint, rotation)


def _direction(v) -> float:
    return float(np.arctan2(v[2], v[0]))


def _joint_moment_arms(leg: dict, ends: list) -> np.ndarray:
    """Moment about each joint per newton of each cable: the route's one segment that crosses
    the joint pulls the distal bone towards the proximal point."""
    names = [r["name"] for r in leg["rods"]]

    def point(p):
        a, b = ends[names.index(p["rod"])]
        return a + p["s"] * (b - a) + np.asarray(p.get("offset", [0, 0, 0]), float), names.index(p["rod"]) + p["s"]

    arms = np.zeros((len(ends) - 1, len(leg["cables"])))
    for c, cable in enumerate(leg["cables"]):
        route = [(np.asarray(cable["anchor"], float), -1.0), *map(point, cable["guides"]), point(cable["attach"])]
        for j in range(len(ends) - 1):
            for (p0, w0), (p1, w1) in pairwise(route):
                if w0 < j + 1 <= w1:
                    u, r = (p0 - p1) / np.linalg.norm(p0 - p1), p1 - ends[j + 1][0]
                    arms[j, c] = r[0] * u[2] - r[2] * u[0]  # about -y: CCW from +x towards +z
    return arms


def _length(points) -> float:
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
