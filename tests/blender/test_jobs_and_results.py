"""Background jobs (design, refinement) against file loads and failures; re-applied results."""

from __future__ import annotations

import copy
import json
import sys
import threading
import time
import types
from typing import Any

import bendit
import bpy
import example_scenes as ex
import pytest
from bendit import blender as bb
from bendit.blender import design_job, design_op, templates


def _wait_for_cancel(started: threading.Event) -> Any:
    def run(spec: dict, progress: Any = None, cancel: Any = None) -> dict:
        started.set()
        for _ in range(2000):  # ten seconds at most
            if cancel.is_set():
                return {"bendit_result": 1, "status": "cancelled"}
            time.sleep(0.005)
        return {"bendit_result": 1, "status": "converged", "rods": [], "poses": []}
    return run


@pytest.fixture
def running_job():
    """A job started the way the Design operator starts one, stopped whatever the test does."""
    started = threading.Event()
    job = design_job.DesignJob({"options": {}}, _wait_for_cancel(started))
    design_job.ACTIVE.append(job)
    job.start()
    assert started.wait(5)
    yield job
    design_job.stop_all()


def test_loading_a_file_stops_the_running_job_and_forgets_it(running_job):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert design_job.ACTIVE == []
    assert running_job.cancel.is_set() and not running_job._thread.is_alive()


class _Probe(design_op.JobModal):
    """The modal machinery without an operator: records what it reports and applies."""

    def __init__(self, job: design_job.DesignJob) -> None:
        self._job, self.reports, self.applied = job, [], []

    def report(self, kind: set[str], message: str) -> None:
        self.reports.append((kind, message))

    def _apply(self, context: Any, result: dict) -> str:
        self.applied.append(result)
        return "applied"


def test_a_job_stopped_by_a_file_load_is_never_applied(running_job):
    probe = _Probe(running_job)
    design_job.stop_all()  # what the load_pre handler does
    running_job.poll()  # its "cancelled" result is in, as a finished run's would be
    assert probe.modal(bpy.context, types.SimpleNamespace(type="TIMER")) == {"CANCELLED"}
    assert probe.applied == []


def test_blender_cancelling_the_operator_stops_its_job(running_job):
    probe = _Probe(running_job)
    probe.cancel(bpy.context)  # Blender calls this when it drops the modal handler
    assert design_job.ACTIVE == [] and running_job.cancel.is_set()
    assert not running_job._thread.is_alive() and probe.applied == []


class _DesignProbe(_Probe):
    """The Design operator's end path: its own ``_apply`` writes the result."""

    _apply = design_op.BENDIT_OT_design._apply


def _window_context(scene: bpy.types.Scene) -> Any:
    """A context as the modal operator sees one, its timer and handler calls doing nothing."""
    wm = types.SimpleNamespace(event_timer_add=lambda *_a, **_k: None, modal_handler_add=lambda _op: None)
    return types.SimpleNamespace(scene=scene, window=None, window_manager=wm, workspace=None, screen=None)


def _finished_design(scene: bpy.types.Scene) -> _DesignProbe:
    """A Design started on ``scene`` whose job has finished (its end path not run yet)."""
    result = _simulated(scene)
    job = design_job.DesignJob({"options": {}}, lambda *_a, **_k: result)
    probe = _DesignProbe(job)
    probe._launch(_window_context(scene), job)
    job._thread.join(5)
    assert job.poll()
    return probe


def test_a_design_lands_on_the_scene_it_started_on_not_the_one_showing():
    scene = ex.finger()
    probe = _finished_design(scene)
    other = bpy.data.scenes.new("other")  # the user switched to it while the design ran
    assert probe._ended(_window_context(other), probe._job) == {"FINISHED"}
    assert json.loads(scene.bendit.result_json)["status"] == "converged"
    assert other.bendit.result_json == "" and len(other.objects) == 0


def test_a_design_whose_scene_was_deleted_meanwhile_is_dropped_with_a_warning():
    scene = ex.finger()
    probe = _finished_design(scene)
    other = bpy.data.scenes.new("other")
    name = scene.name
    bpy.data.scenes.remove(scene)
    assert probe._ended(_window_context(other), probe._job) == {"CANCELLED"}
    assert probe.reports == [({"WARNING"}, f"Scene {name} was deleted while the design ran; "
                                           "its result is dropped")]
    assert other.bendit.result_json == "" and len(other.objects) == 0 and design_job.ACTIVE == []


def test_a_design_whose_scene_was_deleted_and_a_new_one_took_its_address_is_dropped():
    """Blender can give a scene made after one was deleted its address: the result had been
    applied to the new scene (the UI audit; a pointer alone named the scene the job started on)."""
    scene = ex.finger()
    probe = _finished_design(scene)
    bpy.data.scenes.new("other")  # a file keeps one scene at least
    name = scene.name
    bpy.data.scenes.remove(scene)
    newcomer = bpy.data.scenes.new("newcomer")
    # The audit saw the newcomer at the deleted scene's address (bpy 5.0 and Blender 3.4); the
    # allocator does not always do so here, so the job is told the address it would have seen.
    probe._scene_pointer = newcomer.as_pointer()
    assert probe._ended(_window_context(newcomer), probe._job) == {"CANCELLED"}
    assert probe.reports == [({"WARNING"}, f"Scene {name} was deleted while the design ran; "
                                           "its result is dropped")]
    assert all(s.bendit.result_json == "" for s in bpy.data.scenes)


# ---- Use Alternative after a full design: refinement first, the scene changed only after it.

def _result(spec: dict, template: str, alternative: str, lift: float) -> dict:
    rod = spec["rods"][0]
    rest = [[x, y, z + lift] for x, y, z in rod["points"]]
    poses = [{"name": p["name"], "converged": True, "tensions": {"flexor": 1.0},
              "points": {rod["name"]: rest}, "markers": {}, "error": {}} for p in spec["poses"]]
    entry = {"type": template, "s_start": 0.2, "s_end": 0.4, "params": {"a": 1}, "score": 0.01,
             "alternatives": [{"type": alternative, "params": {"b": 2}, "score": 0.02}]}
    return {"bendit_result": 1, "status": "converged", "spec": spec, "poses": poses,
            "rods": [{"name": rod["name"], "rest_points": rest, "templates": [entry]}],
            "anchors": {}, "summary": {}, "stages": [],
            "design_state": {"generic": {"slots": []}, "spec": spec, "rods": spec["rods"]}}


@pytest.fixture
def designed():
    """The finger with a stored full-design result (T3, alternative T7) in the scene."""
    scene = ex.finger()
    bb.apply_result(scene, _result(bb.scene_to_spec(scene), "T3", "T7", 0.001))
    scene.bendit.template_index = 0
    return scene


def _fake_pipeline(monkeypatch: pytest.MonkeyPatch, refine_spec: Any) -> None:
    """``bendit.pipeline`` replaced (also where imported as ``from ..pipeline import``)."""
    fake = types.SimpleNamespace(refine_spec=refine_spec)
    monkeypatch.setitem(sys.modules, "bendit.pipeline", fake)
    monkeypatch.setattr(bendit, "pipeline", fake, raising=False)


def _state(scene: bpy.types.Scene) -> list:
    settings = scene.bendit
    wire = bpy.data.objects["finger.finger.0.wire"]
    return [[(t.type, t.params_json, [a.type for a in t.alternatives]) for t in settings.templates],
            [(p.rod, p.slot, p.type) for p in settings.template_pins], settings.result_json,
            [tuple(p.co) for p in wire.data.splines[0].points], sorted(bpy.data.objects.keys())]


@pytest.mark.parametrize("error, message", [
    (ImportError("libbendit_native.so: cannot open shared object file"), "core is not available"),
    (RuntimeError("the fabricable stage could not start"), "could not start")])
def test_a_failed_refinement_leaves_the_scene_unchanged(designed, monkeypatch, error, message):
    def refine_spec(*_args: Any, **_kwargs: Any) -> dict:
        raise error
    _fake_pipeline(monkeypatch, refine_spec)
    before = _state(designed)
    with pytest.raises(RuntimeError, match=message) as raised:
        bpy.ops.bendit.choose_template_alternative(template=0, alternative=0)
    assert "Traceback" not in str(raised.value)  # reported, not a Python error
    assert _state(designed) == before
    with pytest.raises(RuntimeError, match=message):
        bb.choose_template_alternative(designed, 0, 0)
    assert _state(designed) == before


def test_a_stored_spec_the_core_refuses_is_reported_and_changes_nothing(designed, monkeypatch):
    # The core's SpecError is not the scene reader's: Use Alternative had let it out as a Python error.
    from bendit.spec import SpecError

    def refine_spec(*_args: Any, **_kwargs: Any) -> dict:
        raise SpecError(["rods[0].points: needs at least 2 points"])
    _fake_pipeline(monkeypatch, refine_spec)
    before = _state(designed)
    with pytest.raises(RuntimeError, match=r"rods\[0\].points: needs at least 2 points") as raised:
        bpy.ops.bendit.choose_template_alternative(template=0, alternative=0)
    assert "Traceback" not in str(raised.value)
    assert _state(designed) == before


@pytest.mark.parametrize("stored, message", [
    ("[1, 2]", "not a Bend-It result"), ("null", "not a Bend-It result"),
    ('{"design_state": 5}', "not a Bend-It result"), ("not json", "not a Bend-It result"),
    ('{"bendit_result": 1, "rods": []}', "has no alternative 0 of template 0")])
def test_a_stored_result_that_cannot_take_the_pick_is_reported_and_changes_nothing(designed, stored, message):
    # Its errors had escaped as Python errors, some after the template list was swapped.
    designed.bendit.result_json = stored
    before = _state(designed)
    with pytest.raises(RuntimeError, match=message) as raised:
        bpy.ops.bendit.choose_template_alternative(template=0, alternative=0)
    assert "Traceback" not in str(raised.value)
    assert _state(designed) == before
    with pytest.raises(ValueError, match=message):
        bb.choose_template_alternative(designed, 0, 0)
    assert _state(designed) == before


def test_the_refinement_runs_as_a_job_and_the_scene_changes_only_when_applied(designed, monkeypatch):
    calls = []

    def refine_spec(result: dict, pins: list, progress: Any = None, cancel: Any = None) -> dict:
        calls.append(pins)
        progress({"stage": "fabricable", "iteration": 7, "error_max": 0.002})
        return _result(copy.deepcopy(result["spec"]), "T7", "T3", 0.002)
    _fake_pipeline(monkeypatch, refine_spec)
    choice = templates.plan_choice(designed, 0, 0)
    before = _state(designed)
    job = design_op.refine_job(choice)
    job.start()
    job._thread.join(5)
    assert job.poll() and job.error is None and job.label == "Refinement"
    assert job.status.stage == "fabricable" and job.status.iteration == 7
    assert calls == [[{"rod": "finger.finger.0", "slot": 0, "type": "T7"}]]
    assert _state(designed) == before  # nothing written while it ran
    assert templates.apply_choice(designed, choice, job.result) == "T7"
    assert [t.type for t in designed.bendit.templates] == ["T7"]
    assert json.loads(designed.bendit.result_json)["rods"][0]["templates"][0]["type"] == "T7"
    assert [(p.rod, p.slot, p.type) for p in designed.bendit.template_pins] == \
        [("finger.finger.0", 0, "T7")]


@pytest.fixture
def repeated_types():
    """The finger designed with template T3 whose alternatives are itself (the core lists the
    pick's own instance too), two T7s and another T3."""
    scene = ex.finger()
    result = _result(bb.scene_to_spec(scene), "T3", "T7", 0.001)
    result["rods"][0]["templates"][0]["alternatives"] = [
        {"type": "T3", "params": {"a": 1}, "score": 0.01}, {"type": "T7", "params": {"w": 0.002}, "score": 0.02},
        {"type": "T7", "params": {"w": 0.004}, "score": 0.03}, {"type": "T3", "params": {"a": 0.5}, "score": 0.04}]
    bb.apply_result(scene, result)
    return scene


def test_alternatives_show_their_parameters_and_leave_out_the_template_itself(repeated_types):
    item = repeated_types.bendit.templates[0]
    assert [templates.is_itself(item, a) for a in item.alternatives] == [True, False, False, False]
    assert [templates.params_text(a.params_json) for a in item.alternatives] == \
        ["a 57.3°", "w 2 mm", "w 4 mm", "a 28.6°"]


@pytest.mark.parametrize("alternative, message", [
    (0, "Alternative 0 of template .* is the template itself: pick another"),
    (3, "Template .* is a T3 already, and Use Alternative re-runs Stage 3 with the slot pinned to a type, "
        "not to one T3's parameters: pick another type")])
def test_a_pick_the_refinement_cannot_honour_is_refused_and_changes_nothing(repeated_types, alternative, message):
    # The refinement pins a type, not parameters: these picks had silently given back the same template.
    before = _state(repeated_types)
    with pytest.raises(ValueError, match=message):
        bb.choose_template_alternative(repeated_types, 0, alternative)
    assert _state(repeated_types) == before


def test_a_pick_whose_type_another_alternative_has_says_they_refine_alike(repeated_types):
    choice = templates.plan_choice(repeated_types, 0, 2)
    assert choice.type == "T7"
    assert choice.note == ("Stage 3 fitted the best T7 it could: alternatives 1, 2 are all T7, and give the "
                           "same refinement")


class _AlternativeProbe(_Probe):
    """Use Alternative's end path: its own ``_apply`` writes the refined pick."""

    _apply = design_op.BENDIT_OT_choose_template_alternative._apply


def test_a_refined_alternative_lands_on_the_scene_it_was_picked_on(designed, monkeypatch):
    _fake_pipeline(monkeypatch, lambda result, _pins, **_kw: _result(copy.deepcopy(result["spec"]), "T7",
                                                                     "T3", 0.002))
    probe = _AlternativeProbe(None)  # type: ignore[arg-type]
    probe._choice = templates.plan_choice(designed, 0, 0)
    job = design_op.refine_job(probe._choice)
    probe._launch(_window_context(designed), job)
    job._thread.join(5)
    assert job.poll()
    other = bpy.data.scenes.new("other")
    assert probe._ended(_window_context(other), job) == {"FINISHED"}
    assert [t.type for t in designed.bendit.templates] == ["T7"]
    assert len(other.bendit.templates) == 0 and len(other.bendit.template_pins) == 0


# ---- Results written into the scene.

def _simulated(scene: bpy.types.Scene) -> dict:
    spec = bb.scene_to_spec(scene)
    rod = spec["rods"][0]
    poses = [{"name": p["name"], "converged": True, "tensions": {},
              "points": {rod["name"]: [[x, y, z + 0.001 * i] for x, y, z in rod["points"]]},
              "markers": {"finger.2": [0.1, 0.0, 0.001 * i]}, "error": {"finger.2": 0.0}}
             for i, p in enumerate(spec["poses"])]
    return {"bendit_result": 1, "status": "converged", "spec": spec, "poses": poses,
            "rods": [{"name": rod["name"], "rest_points": rod["points"], "templates": []}],
            "anchors": {}, "summary": {}, "stages": []}


def test_reapplying_a_result_leaves_no_unused_actions():
    scene = ex.finger()
    result = _simulated(scene)
    bb.apply_result(scene, result)
    first = sorted(bpy.data.actions.keys())
    bb.apply_result(scene, result)
    bb.apply_result(scene, result)
    assert len(bpy.data.actions) == len(first)
    assert [a.name for a in bpy.data.actions if a.users == 0] == []


def test_poses_sharing_a_frame_show_one_shape_key_there():
    scene = ex.finger()
    poses = scene.bendit.poses
    poses[1].frame = poses[0].frame  # e.g. a trajectory pose on a keyframe pose's frame
    wire = bb.apply_result(scene, _simulated(scene))["finger.finger.0"]
    keys = wire.data.shape_keys.key_blocks
    for pose in poses:
        scene.frame_set(pose.frame)
        shown = [k.name for k in keys[1:] if k.value > 0.5]
        assert shown == [poses[0].name if pose.frame == poses[0].frame else pose.name]


@pytest.mark.parametrize("status, words", [
    ("converged", "Design converged"), ("failed", "Design failed"),
    ("max_iterations", "Design done (its last stage used all its iterations)")])
def test_the_status_bar_says_how_a_design_ended_and_its_error(status, words):
    from bendit.blender.design_op import design_message

    result = {"status": status, "summary": {"error_max": 0.00255}}
    assert design_message(result) == f"{words}: max error 2.55 mm"


def test_a_jobs_status_while_the_templates_build_counts_samples_and_shows_no_error():
    from bendit.blender.design_job import DesignJob

    job = DesignJob({"options": {"stages": ["material", "generic", "fabricable"], "max_iterations": 500}},
                    lambda spec, progress=None, cancel=None: {})
    job._update({"stage": "templates", "iteration": 50, "total": 200, "error_max": 0.0})
    assert job.status.fraction == pytest.approx(0.25 / 3) and job.status.error_text() == "no error yet"
    job._update({"stage": "generic", "iteration": 250, "error_max": 0.002})
    assert job.status.fraction == pytest.approx(1.5 / 3) and job.status.error_text() == "max error 2.000 mm"
