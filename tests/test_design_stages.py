"""Design stages on cases with known answers: where Stage 1 softens, the yield constraint,
bounds on tensions and anchors, and cancellation from another thread."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from bendit import _native
from bendit.core.design_setup import design_poses, design_settings, optimizer_options
from bendit.core.model_build import build_model
from bendit.pipeline import design_spec, refine_spec, simulate_spec
from bendit.spec import normalize_spec
from design_cases import variant

DATA = Path(__file__).parent / "data"


def _deeper_tip_cantilever(stages):
    spec = variant(cables=False)
    spec["loads"] = [{"rod": "beam", "s": 1.0, "force": [0, 0, -0.05]}]
    stiff = simulate_spec({**spec, "poses": [{"name": "a"}]})
    tip = np.array(stiff["poses"][0]["markers"]["tip"])
    spec["poses"] = [{"name": "a", "targets": {"tip": (tip + [0, 0, 2 * tip[2]]).tolist()}}]
    spec["markers"] = [{"name": "tip", "rod": "beam", "s": 1.0}]
    spec["options"] = {"stages": stages}
    return spec


def test_stage1_softens_near_the_clamp_and_stays_sparse():
    spec = _deeper_tip_cantilever(["material"])
    labelled = {}
    default, heavy = normalize_spec(spec)["options"]["sparsity_weight"], 1.6e-2
    for weight in (default, heavy):
        spec["options"]["sparsity_weight"] = weight
        result = design_spec(spec)
        material = result["stages"][-1]
        assert material["name"] == "material"
        assert result["summary"]["stage"] == "material"
        assert any(note.startswith("the result is Stage 1's") for note in result["notes"])
        # summary.fabricable is false, and a note says why (the input wire itself could be made)
        assert result["summary"]["fabricable"] is False
        assert any(note.startswith("summary.fabricable is false: the design ends at the material stage")
                   for note in result["notes"])
        assert material["error_max"] < 0.25 * result["stages"][0]["error_max"]
        regions = result["rods"][0]["regions"]
        assert regions, "Stage 1 labelled nothing"
        assert regions[0]["s_start"] == pytest.approx(0.0, abs=1e-12)
        edges = len(result["rods"][0]["rest_points"]) - 1
        labelled[weight] = result["rods"][0]["labelled_edges"]
        assert labelled[weight] and max(labelled[weight]) < edges / 2
    # A heavier sparsity prior labels fewer edges, at alpha = 4 under a third of them, all in
    # templates within the clamped half.
    assert len(labelled[heavy]) <= len(labelled[default])
    assert len(labelled[heavy]) < edges / 3
    assert all(r["s_end"] <= 0.5 for r in regions), regions


def test_tensions_and_anchors_respect_their_bounds():
    spec = variant()
    result = design_spec(spec)
    box = np.array(spec["cables"][0]["anchor_box"])
    anchor = np.array(result["anchors"]["flexor"])
    assert np.all(anchor >= box[0] - 1e-12) and np.all(anchor <= box[1] + 1e-12)
    for pose in result["poses"]:
        assert 0.0 <= pose["tensions"]["flexor"] <= spec["cables"][0]["max_tension"] + 1e-12


def test_yield_constraint_holds_where_the_unconstrained_optimum_would_yield():
    spec = json.loads((DATA / "finger.json").read_text())
    spec["options"] = {"stages": []}
    spec["cables"][0]["max_tension"] = 200.0
    built = build_model(normalize_spec(spec))
    settings = design_settings(built, False)
    settings.stress_limit = 100.0  # beyond what the spec allows: the unconstrained optimum
    problem = _native.DesignProblem(built.model, design_poses(built), settings)
    free = _native.optimize_design(problem, problem.initial_point(),
                                   optimizer_options(built, "input", 1))
    assert max(free.best.max_stress_ratio) > 1.0
    held = design_spec(spec)
    assert held["summary"]["max_stress_ratio"] <= 1.0 + 1e-3


def test_cancel_from_another_thread_returns_quickly_with_a_feasible_point():
    spec = json.loads((DATA / "finger.json").read_text())
    spec["options"] = {"stages": ["material"], "max_iterations": 100000, "tolerance": 1e-15,
                       "stall_evaluations": 0}
    cancel = threading.Event()
    timer = threading.Timer(0.3, cancel.set)
    timer.start()
    start = time.perf_counter()
    result = design_spec(spec, cancel=cancel)
    elapsed = time.perf_counter() - start
    assert result["status"] == "cancelled"
    assert elapsed < 0.3 + 1.0
    assert result["summary"]["max_stress_ratio"] <= 1.0


def test_generic_templates_in_the_stage1_regions_reach_the_target():
    result = design_spec(_deeper_tip_cantilever(["material", "generic"]))
    names = [s["name"] for s in result["stages"]]
    assert names == ["input", "material", "generic"]
    generic = result["stages"][-1]
    assert generic["error_max"] < 0.25 * result["stages"][0]["error_max"]
    templates = result["rods"][0]["templates"]
    regions = result["rods"][0]["regions"]
    assert len(templates) == sum(r["templates"] for r in regions)
    assert all(t["type"] == "TG" for t in templates)
    # The rest shape now has the templates' bulges, and the result is a valid spec again.
    rest = np.array(result["rods"][0]["rest_points"])
    assert np.abs(rest[:, 1:]).max() > 1e-3
    again = simulate_spec(result["spec"])
    assert again["status"] == "converged"
    np.testing.assert_allclose(again["poses"][0]["markers"]["tip"], result["poses"][0]["markers"]["tip"],
                               atol=1e-6)


def test_fabricable_templates_are_fabricable_and_keep_the_gain():
    from bendit.templates import get_template

    spec = _deeper_tip_cantilever(["material", "generic", "fabricable"])
    result = design_spec(spec)
    assert [s["name"] for s in result["stages"]] == ["input", "material", "generic", "fabricable"]
    assert result["summary"]["fabricable"], result["notes"]
    assert result["stages"][-1]["error_max"] < 0.25 * result["stages"][0]["error_max"]
    assert result["summary"]["max_stress_ratio"] <= 1 + 1e-3
    machine = normalize_spec(spec)["machine"]
    for t in result["rods"][0]["templates"]:
        assert t["type"] != "TG"
        values = {k: v for k, v in t["params"].items() if k != "theta"}
        assert get_template(t["type"]).check(values, machine) == []
        scores = [a["score"] for a in t["alternatives"]]
        assert 1 <= len(scores) <= 6 and scores == sorted(scores)


def test_a_pinned_slot_gets_the_pinned_type_in_a_design_and_in_a_refinement():
    spec = _deeper_tip_cantilever(["material", "generic", "fabricable"])
    spec["options"]["template_pins"] = [{"rod": "beam", "slot": 0, "type": "T3"}]
    result = design_spec(spec)
    assert result["rods"][0]["templates"][0]["type"] == "T3"
    # Picking another alternative re-runs only Stage 3, from the same generic templates.
    refined = refine_spec(result, [{"rod": "beam", "slot": 0, "type": "T6"}])
    types = [t["type"] for t in refined["rods"][0]["templates"]]
    assert types[0] == "T6" and types[1:] == [t["type"] for t in result["rods"][0]["templates"]][1:]
    # The other slots are held to their types for the refinement only: the result keeps the pick.
    assert refined["spec"]["options"]["template_pins"] == [{"rod": "beam", "slot": 0, "type": "T6"}]
    assert [s["name"] for s in refined["stages"]] == ["input", "material", "generic", "fabricable"]
    assert refined["rods"][0]["regions"] == result["rods"][0]["regions"]
    assert refined["summary"]["max_stress_ratio"] <= 1 + 1e-3
    # Cancelled: marked so (it had said converged, or raised AttributeError before a start).
    stop = threading.Event()
    stop.set()
    assert refine_spec(result, [{"rod": "beam", "slot": 0, "type": "T6"}], cancel=stop)["status"] == "cancelled"


def test_a_pin_for_a_slot_the_rod_does_not_get_is_reported_not_dropped_silently():
    spec = _deeper_tip_cantilever(["material", "generic", "fabricable"])
    spec["options"]["template_pins"] = [{"rod": "beam", "slot": 7, "type": "T9"}]
    result = design_spec(spec)
    count = len(result["rods"][0]["templates"])
    assert 0 < count <= 7
    assert f"options.template_pins[0]: rod 'beam' has {count} template slot(s), so slot 7 was not pinned to T9" \
        in result["notes"]
    assert result["summary"]["fabricable"], result["notes"]
    assert result["summary"]["stage"] == "fabricable"


def test_a_coil_in_a_design_result_spans_its_helix_and_exports_as_a_manual_step():
    from bendit.fabrication.machine import machine_from_result
    from bendit.fabrication.program import bend_program

    spec = _deeper_tip_cantilever(["material", "generic", "fabricable"])
    result = design_spec(spec)
    refined = refine_spec(result, [{"rod": "beam", "slot": 0, "type": "T10"}])
    rod = refined["rods"][0]
    coil = rod["templates"][0]
    assert coil["type"] == "T10"
    # The span is the helix in the final rest shape: its wire length is the coil's.
    rest = np.array(rod["rest_points"])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(rest, axis=0), axis=1))])
    inside = (arc >= coil["s_start"] * arc[-1] - 1e-12) & (arc <= coil["s_end"] * arc[-1] + 1e-12)
    p = coil["params"]
    helix = p["turns"] * np.hypot(2 * np.pi * p["radius"], p["pitch"])
    straight = arc[inside][-1] - arc[inside][0] - helix
    assert 0.0 <= straight <= normalize_spec(spec)["machine"]["template_length"]  # its lead and tail
    program = bend_program(rod, 0, machine_from_result(refined))
    steps = [s for s in program.steps if s.kind == "coil"]  # one manual step per coil, in order
    coils = [t for t in rod["templates"] if t["type"] in ("T9", "T10", "T11")]
    assert len(steps) == len(coils) and steps[0].coil.radius == p["radius"]


def test_stages_one_and_three_retrieve_from_the_samples_that_match_stage1():
    result = design_spec(_deeper_tip_cantilever(["material", "fabricable"]))
    assert [s["name"] for s in result["stages"]] == ["input", "material", "fabricable"]
    templates = result["rods"][0]["templates"]
    assert templates and all(t["type"] != "TG" for t in templates)
    assert result["summary"]["fabricable"], result["notes"]
    assert result["stages"][-1]["error_max"] < 0.25 * result["stages"][0]["error_max"]
    refined = refine_spec(result, [{"rod": "beam", "slot": 0, "type": "T6"}])
    assert refined["rods"][0]["templates"][0]["type"] == "T6"


def _spread_thin_spec(stages: list[str]) -> dict:
    """A curved spatial wire under gravity and a cable, with targets a wire of an eighth of the
    stiffness reaches: every edge pays off a little."""
    import math

    points = [[0.1 * t, 0.02 * math.sin(3 * t), 0.02 * (1 - math.cos(2 * t))] for t in np.linspace(0, 1, 13)]
    spec = {"bendit_spec": 1, "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8e10,
                                           "yield_strength": 1.6e9, "density": 7850, "radius": 0.0005},
            "gravity": [0, 0, -9.81], "rods": [{"name": "arm", "points": points}],
            "supports": [{"rod": "arm", "s": 0.0, "type": "clamp"}],
            "cables": [{"name": "c1", "attach": {"rod": "arm", "s": 1.0, "offset": [0, 0, -0.004]},
                        "guides": [{"rod": "arm", "s": 0.4, "offset": [0, 0, -0.004]}],
                        "anchor": [-0.01, 0, -0.004], "max_tension": 10}],
            "markers": [{"name": "tip", "rod": "arm", "s": 1.0}, {"name": "mid", "rod": "arm", "s": 0.5}],
            "poses": [{"name": "a", "tensions": {"c1": 1.0}}, {"name": "b", "tensions": {"c1": 2.0}}],
            "options": {"stages": stages}}
    soft = json.loads(json.dumps(spec))
    soft["material"]["youngs_modulus"] /= 8
    soft["material"]["shear_modulus"] /= 8
    for pose, solved in zip(spec["poses"], simulate_spec(soft)["poses"], strict=True):
        pose["targets"] = solved["markers"]
    return spec


def test_stage1_softens_a_wire_whose_gain_is_spread_thin():
    """The sparsity prior's steep start alone keeps the round wire; Stage 1's prior-free leg
    gets it moving."""
    spec = _spread_thin_spec(["material"])
    result = design_spec(spec)
    baseline, material = result["stages"][0], result["stages"][1]
    assert material["error_max"] < 0.25 * baseline["error_max"], (baseline, material)
    assert result["rods"][0]["regions"] and material["iterations"] <= 500 + 1


def test_templates_on_a_curved_spatial_wire_end_fabricable():
    """Templates placed on curved stretches are scaled by chord / l: Stage 3 checks them against
    the limits divided by that factor, so the placed wire keeps d_min between its bends."""
    result = design_spec(_spread_thin_spec(["material", "generic", "fabricable"]))
    assert result["summary"]["fabricable"], result["notes"]
    assert result["summary"]["error_max"] < 0.25 * result["stages"][0]["error_max"]


def test_without_templates_the_result_is_the_input_wire_and_it_is_fabricable():
    # A loaded wire whose target is where it already sits: any softening moves it away, so
    # Stage 1 labels nothing, no template is placed, and the wire to make is the input's,
    # reported with the input stage's equilibria.
    spec = variant(cables=False)
    spec["rods"][0]["points"] = [[0, 0, 0], [0.05, 0, 0.01], [0.1, 0, 0.0]]
    reached = simulate_spec({**spec, "poses": [{"name": "a"}]})
    spec["poses"] = [{"name": "a", "targets": {"tip": reached["poses"][0]["markers"]["tip"]}}]
    spec["markers"] = [{"name": "tip", "rod": "beam", "s": 1.0}]
    spec["options"] = {"stages": ["material", "generic", "fabricable"]}
    result = design_spec(spec)
    assert [s["name"] for s in result["stages"]] == ["input", "material"]
    assert result["rods"][0]["templates"] == []
    assert result["summary"]["fabricable"], result["notes"]
    assert any("input wire" in n for n in result["notes"])
    assert result["summary"]["error_max"] == pytest.approx(result["stages"][0]["error_max"])
    assert result["summary"]["error_max"] < 1e-6


def test_a_design_beyond_its_stress_limit_says_so():
    # Its self-weight alone stresses the wire past the limit: no tensions can bring it within.
    spec = _deeper_tip_cantilever([])
    spec["options"]["stress_limit"] = 1e-6
    result = design_spec(spec)
    ratio = result["poses"][0]["max_stress_ratio"]
    assert ratio > 1e-6
    expected = f"pose 'a': max stress ratio {ratio:.3g} exceeds options.stress_limit 1e-06"
    assert expected in " ".join(result["notes"])
    spec["options"]["stress_limit"] = 1.0
    assert not any("stress_limit" in note for note in design_spec(spec)["notes"])


_STEEL = {"youngs_modulus": 2.09e11, "shear_modulus": 8.0e10, "yield_strength": 1.6e9, "density": 7850,
          "radius": 0.0005}


def _tail(points: list, supports: list, poses: list, stages: list[str]) -> dict:
    offset = [0, 0, 0.004]
    return {"bendit_spec": 1, "material": _STEEL, "rods": [{"name": "tail", "points": points}],
            "supports": supports,
            "cables": [{"name": "up", "attach": {"rod": "tail", "s": 1.0, "offset": offset},
                        "guides": [{"rod": "tail", "s": 0.3, "offset": offset}],
                        "anchor": [-0.004, 0, 0.004], "max_tension": 10.0}],
            "markers": [{"name": "tip", "rod": "tail", "s": 1.0}], "poses": poses,
            "options": {"stages": stages, "max_iterations": 60}}


def test_a_design_whose_wire_turns_freely_about_its_pins_says_so():
    # Between two pins the wire turns about their line at no cost: the optimiser had parked it at
    # some turn the result called stable and not neutral, and simulate then found another.
    spec = _tail([[0, 0, 0], [0.04, 0.01, 0], [0.07, 0.03, 0], [0.09, 0.05, 0]],
                 [{"rod": "tail", "s": 0.0, "type": "pin"}, {"rod": "tail", "s": 0.2, "type": "pin"}],
                 [{"name": "t1", "tensions": {"up": 0.5}, "targets": {"tip": [0.0909, 0.0457, -0.022]}}], [])
    result = design_spec(spec)
    assert [(p["stable"], p["neutral"]) for p in result["poses"]] == [(True, True)]
    assert any("pose 't1': the wire can move at no cost here" in note for note in result["notes"])


def test_a_wire_too_short_for_a_template_says_why_no_template_was_placed():
    spec = _tail([[0, 0, 0], [0.008, 0.002, 0], [0.015, 0.004, 0]], [{"rod": "tail", "s": 0.0, "type": "clamp"}],
                 [{"name": "t1", "tensions": {"up": 5.0}, "targets": {"tip": [0.01498, 0.00402, 0.0007]}}],
                 ["material", "generic"])
    result = design_spec(spec)
    assert result["rods"][0]["labelled_edges"]  # Stage 1 softened it
    (note,) = [n for n in result["notes"] if n.startswith("generic:")]
    assert "no stretch it softened is in a piece long enough for a template (template_length 20 mm" in note


def test_a_design_whose_pose_is_past_buckling_says_it_is_not_stable():
    # A straight column loaded 1.5 times past its Euler load stays straight by symmetry: the
    # design's poses had all been reported stable, whatever their equilibrium.
    length, radius = 0.1, 0.0005
    ei = _STEEL["youngs_modulus"] * np.pi * radius**4 / 4
    push = 1.5 * np.pi**2 * ei / (4 * length**2)
    spec = {"bendit_spec": 1, "material": {**_STEEL, "density": 0.0},
            "rods": [{"name": "w", "points": [[0, 0, 0], [length, 0, 0]]}],
            "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
            "markers": [{"name": "tip", "rod": "w", "s": 1.0}],
            "poses": [{"name": "past", "loads": [{"rod": "w", "s": 1.0, "force": [-push, 0, 0]}],
                       "targets": {"tip": [length, 0, 0]}}], "options": {"stages": []}}
    result = design_spec(spec)
    assert [(p["stable"], p["neutral"]) for p in result["poses"]] == [(False, False)]
    assert any(note.startswith("pose 'past': the equilibrium found is not stable") for note in result["notes"])


def test_a_pinned_slot_refined_from_its_initial_values_is_noted():
    # A pin whose database shapes all failed in the wire had come back at the type's initial
    # values with a null score and no word (templates audit).
    from types import SimpleNamespace

    from bendit.core.design_run import _unplaced_pins
    from bendit.core.template_stages import SlotResult

    slots = [SlotResult("arm", 0.0, 0.2, "ZZ", {"theta": 0.0}, pinned=True),
             SlotResult("arm", 0.2, 0.4, "T3", {"theta": 0.0}, score=0.1, pinned=True),
             SlotResult("arm", 0.4, 0.6, "T0", {"theta": 0.0}, pinned=True),
             SlotResult("arm", 0.6, 0.8, "T4", {"theta": 0.0})]  # not pinned: no note
    assert _unplaced_pins(SimpleNamespace(slots=slots)) == [
        "rod 'arm': the slot at s = 0.00–0.20 is pinned to ZZ, but none of its database shapes could be "
        "placed there: it was refined from ZZ's initial values (no similarity score)"]


def _cancelled_when(stage: str, iteration: int):
    """A progress callback that sets the returned event once ``stage`` reports ``iteration``."""
    cancel = threading.Event()

    def progress(p: dict) -> None:
        if p["stage"] == stage and p["iteration"] >= iteration:
            cancel.set()
    return cancel, progress


def test_a_cancel_while_the_template_database_builds_stops_it_and_keeps_the_input_wire(tmp_path, monkeypatch):
    # The build had gone on to its end (18 s) and the generic stage had run once after it.
    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path))
    cancel, progress = _cancelled_when("templates", 1)
    start = time.perf_counter()
    result = design_spec(json.loads((DATA / "finger.json").read_text()), progress=progress, cancel=cancel)
    assert time.perf_counter() - start < 8.0  # the finger's build alone takes longer on two cores
    assert result["status"] == "cancelled"
    assert [s["name"] for s in result["stages"]] == ["input", "material"]
    assert result["summary"]["stage"] == "input"  # Stage 1's softening is no wire
    assert any(n.startswith("cancelled after the material stage: the result is the input stage's wire")
               for n in result["notes"])
    assert not any(n.startswith("cancelled in the") for n in result["notes"])  # Stage 1 had finished
    assert list(tmp_path.iterdir()) == []  # nothing cached


def test_a_design_cancelled_early_in_a_stage_keeps_the_better_wire_before_it():
    # Cancelled at its first evaluation, the generic stage's best point had been the result,
    # 12 mm off and beyond yield while the input wire was within it.
    cancel, progress = _cancelled_when("generic", 1)
    result = design_spec(json.loads((DATA / "finger.json").read_text()), progress=progress, cancel=cancel)
    stages = {s["name"]: s for s in result["stages"]}
    assert result["status"] == "cancelled" and stages["generic"]["status"] == "cancelled"
    wires = [s for s in (stages["input"], stages["generic"])]
    best = min(wires, key=lambda s: (s["max_stress_ratio"] > 1.0, s["error_max"]))
    assert result["summary"]["stage"] == best["name"]
    assert result["summary"]["error_max"] == pytest.approx(best["error_max"], rel=1e-9)
    if best["name"] == "input":
        assert any(n.startswith("cancelled in the generic stage: the result is the input stage's wire")
                   for n in result["notes"])


def test_an_exception_in_the_progress_loop_stops_the_optimiser_thread_first():
    # SIGTERM raises SystemExit there: the process had ended under a running native optimiser
    # and aborted ("terminate called without an active exception", exit 134) in 2 of 14 runs.
    def progress(p: dict) -> None:
        if p["stage"] == "material" and p["iteration"] > 0:
            raise SystemExit(143)

    with pytest.raises(SystemExit):
        design_spec(json.loads((DATA / "finger.json").read_text()), progress=progress)
    assert not [t for t in threading.enumerate() if t.name.startswith("bendit-") and t.is_alive()]


def test_use_alternative_cancelled_while_the_template_database_builds_returns_the_result_as_it_was(
        tmp_path, monkeypatch):
    # Its database build had ignored the cancel and run to its end (diff review).
    result = design_spec(json.loads((DATA / "finger.json").read_text()))
    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path))  # a refinement elsewhere: no database yet
    cancel, progress = _cancelled_when("templates", 1)
    start = time.perf_counter()
    refined = refine_spec(result, [{"rod": result["rods"][0]["name"], "slot": 0, "type": "T9"}],
                          progress=progress, cancel=cancel)
    assert time.perf_counter() - start < 8.0  # the build alone takes longer on two cores
    assert refined["status"] == "cancelled"
    assert refined["rods"] == result["rods"] and list(tmp_path.iterdir()) == []
