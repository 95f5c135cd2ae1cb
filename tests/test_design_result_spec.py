"""A design result's embedded spec is the designed wire: simulated again, it reproduces the
design's equilibria (``simulate`` and ``servo`` run on it). The template stages change the wire's
length, so every location is re-expressed on the final rest shape, a marker inside a template
keeps its place on the chord, and the wire's weight is the designed wire's."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from bendit.pipeline import design_spec, simulate_spec

SPEC = json.loads((Path(__file__).parent / "data" / "minimal_finger.json").read_text())


@pytest.fixture(scope="module")
def designed() -> dict:
    spec = copy.deepcopy(SPEC)  # gravity on; markers at a template's chord and past it
    spec["markers"] += [{"name": "mid", "rod": "finger", "s": 0.5}, {"name": "late", "rod": "finger", "s": 0.75}]
    spec["poses"][0]["targets"].update(mid=[0.05, 0.0, -0.005], late=[0.07, 0.0, -0.015])
    spec["masses"] = [{"rod": "finger", "s": 0.8, "mass": 0.002}]
    return design_spec(spec)


def test_the_embedded_spec_simulates_to_the_designed_equilibria(designed):
    assert designed["stages"][-1]["name"] == "fabricable"
    again = simulate_spec(designed["spec"])
    for pose, redo in zip(designed["poses"], again["poses"], strict=True):
        for name, x in pose["markers"].items():
            assert np.linalg.norm(np.subtract(redo["markers"][name], x)) < 1e-7, (pose["name"], name)
        for rod, pts in pose["points"].items():
            assert np.abs(np.subtract(redo["points"][rod], pts)).max() < 1e-7


def test_locations_are_fractions_of_the_designed_wire(designed):
    spec = designed["spec"]
    rest = np.asarray(designed["rods"][0]["rest_points"])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(rest, axis=0), axis=1))])
    fractions = arc / arc[-1]
    cable = spec["cables"][0]
    for where in [*spec["supports"], *spec["masses"], cable["attach"], *cable["guides"], *spec["markers"]]:
        assert np.min(np.abs(fractions - where["s"])) < 1e-12  # at a node of the final shape
    # Which markers fall inside templates is the design's to decide ("late" is inside one since
    # locations became nodes, mechanics revision 7); "mid" always is, the tip never (a template
    # ends before the rod does).
    chords = {m["name"]: m for m in spec["markers"] if "chord" in m}
    assert "mid" in chords and "tip" not in chords
    for marker in chords.values():
        assert 0 < marker["chord"]["weight"] < 1 and marker["chord"]["s"] > marker["s"]


def test_servo_tracking_of_the_design_poses_finds_the_designed_tensions(designed):
    """Tracking fixes the designed wire and optimises the tensions alone, with the design's
    objective: at the design's own targets its optimum is the design's (to the optimiser's
    tolerance)."""
    from bendit.tracking import fit_frames

    frames = [{"frame": i, "targets": p["targets"]} for i, p in enumerate(designed["spec"]["poses"])]
    for solution, pose in zip(fit_frames(designed, frames), designed["poses"], strict=True):
        assert solution.tensions["flexor"] == pytest.approx(pose["tensions"]["flexor"], rel=2e-3)
        assert solution.error_max == pytest.approx(max(pose["error"].values()), abs=2e-5)


@pytest.fixture(scope="module")
def coiled() -> dict:
    spec = copy.deepcopy(SPEC)
    spec["options"] = {"template_pins": [{"rod": "finger", "slot": 0, "type": "T9"}], "max_iterations": 30}
    return design_spec(spec)


def test_the_embedded_spec_lists_the_coils_so_simulate_judges_the_wire_as_the_design_does(coiled):
    coils = [t for t in coiled["rods"][0]["templates"] if t["type"] in ("T9", "T10", "T11")]
    listed = coiled["spec"]["rods"][0]["coils"]
    assert coils and [(c["type"], c["s_start"], c["s_end"]) for c in listed] == \
        [(c["type"], c["s_start"], c["s_end"]) for c in coils]
    again = simulate_spec(coiled["spec"])
    assert again["summary"]["fabricable"] == coiled["summary"]["fabricable"] is True, again["notes"]
    assert [t["type"] for t in again["rods"][0]["templates"]] == [c["type"] for c in listed]  # export sees them
    without = copy.deepcopy(coiled["spec"])
    del without["rods"][0]["coils"]
    assert simulate_spec(without)["summary"]["fabricable"] is False  # the helix is no machine's bends


def _turned_about_the_wire(spec: dict, angle: float) -> dict:
    """The minimal finger with its cable and targets turned about the wire's axis (x)."""
    c, s = math.cos(angle), math.sin(angle)

    def turn(v: list[float]) -> list[float]:
        return [v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]]

    spec = copy.deepcopy(spec)
    spec["gravity"] = [0, 0, 0]
    for pose in spec["poses"]:
        pose["targets"] = {k: turn(v) for k, v in pose["targets"].items()}
    for cable in spec["cables"]:
        cable["anchor"] = turn(cable["anchor"])
        cable.pop("anchor_box", None)
        for point in [cable["attach"], *cable.get("guides", [])]:
            point["offset"] = turn(point["offset"])
    return spec


def test_each_alternative_carries_the_rotation_it_would_be_placed_at():
    # The alternatives had listed their database sample's rotation alone (0 or pi), where the
    # pick is placed at it plus the generic template's optimised rotation (method.md §5; audit).
    result = design_spec(_turned_about_the_wire(SPEC, math.radians(50)))
    generic = [slot["values"]["theta"] for slot in result["design_state"]["generic"]["slots"]]
    templates = result["rods"][0]["templates"]
    assert len(generic) == len(templates) and any(abs(math.sin(t)) > 0.1 for t in generic)
    for theta, template in zip(generic, templates, strict=True):
        for alternative in template["alternatives"]:
            assert math.sin(alternative["theta"] - theta) == pytest.approx(0, abs=1e-9), (theta, alternative)
