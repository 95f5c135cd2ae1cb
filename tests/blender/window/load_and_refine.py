"""Run inside a real Blender window: a file load during a modal design, then Use Alternative's
modal refinement (progress, Esc, a finished run).

``blender --factory-startup --enable-event-simulate --python-exit-code 1 --python
load_and_refine.py -- ROOT PKGS REPORT``. The core is replaced by stand-ins (slow ones that run
until cancelled, then quick ones). Timers that span the file load are persistent (a load
drops the others). Writes REPORT (JSON).
"""

import json
import sys
import threading
import time
import types

import bpy

root, pkgs, report_path = sys.argv[sys.argv.index("--") + 1:][:3]
sys.path[:0] = [pkgs, f"{root}/scripts", f"{root}/tests/blender/window"]

import bendit  # noqa: E402
from harness import guarded, invoke_by_shortcut, press_esc  # noqa: E402

bpy.context.preferences.view.show_splash = False
bendit.register()

report: dict = {"bendit": bendit.__file__, "version": bpy.app.version_string}


def slow(spec_or_result, *_args, progress=None, cancel=None):
    """Reports progress until cancelled (a minute at most), then a result it must not apply."""
    for i in range(12000):
        progress({"stage": "fabricable", "iteration": i, "error_max": 0.01})
        if cancel.is_set():
            break
        time.sleep(0.005)
    return quick_design(spec_or_result.get("spec", spec_or_result))


def quick_design(spec, progress=None, cancel=None):
    rods = [{"name": r["name"], "rest_points": r["points"], "templates": []} for r in spec["rods"]]
    poses = [{"name": p["name"], "converged": True, "tensions": p["tensions"],
              "points": {r["name"]: r["points"] for r in spec["rods"]}, "markers": {},
              "error": {}} for p in spec["poses"]]
    return {"bendit_result": 1, "status": "converged", "spec": spec, "poses": poses,
            "rods": rods, "anchors": {}, "summary": {}, "stages": []}


def designed(spec, template, alternative):
    """A full design's result: one template with one alternative, and its generic stage."""
    result = quick_design(spec)
    result["rods"][0]["templates"] = [{"type": template, "s_start": 0.2, "s_end": 0.4,
                                       "params": {}, "score": 0.01,
                                       "alternatives": [{"type": alternative, "params": {}}]}]
    result["design_state"] = {"generic": {"slots": []}, "spec": spec, "rods": spec["rods"]}
    return result


def quick_refine(result, pins, progress=None, cancel=None):
    progress({"stage": "fabricable", "iteration": 1, "error_max": 0.001})
    return designed(result["spec"], pins[0]["type"], "T3")


def _use_core(**functions):
    from bendit.blender import core

    core.pipeline = lambda: types.SimpleNamespace(**functions)


def _state():
    settings = bpy.context.scene.bendit
    return [sorted(bpy.data.objects.keys()), settings.result_json,
            [(t.type, [a.type for a in t.alternatives]) for t in settings.templates],
            [(p.rod, p.slot, p.type) for p in settings.template_pins]]


def _active():
    from bendit.blender import design_job

    return design_job.ACTIVE


def _later(step, seconds, persistent=False):
    bpy.app.timers.register(guarded(step, report, _finish), first_interval=seconds,
                            persistent=persistent)


def _finish():
    with open(report_path, "w") as f:
        json.dump(report, f)
    bpy.ops.wm.quit_blender()


def _start():
    import example_scenes

    example_scenes.finger(fresh=False)
    _use_core(design_spec=slow)
    invoke_by_shortcut("bendit.design")
    _later(_load, 1.0, persistent=True)


def _load():
    report["active_before_load"] = len(_active())
    bpy.ops.wm.read_homefile(use_empty=True)
    _later(_after_load, 1.0, persistent=True)


def _after_load():
    import example_scenes

    report["active_after_load"] = len(_active())
    report["worker_alive"] = any(t.name == "bendit-design" for t in threading.enumerate())
    report["objects_after_load"] = sorted(bpy.data.objects.keys())
    example_scenes.finger(fresh=False)
    _use_core(design_spec=quick_design)
    invoke_by_shortcut("bendit.design")
    _later(_refine, 1.5)


def _refine():
    from bendit import blender as bb

    report["designed_after_load"] = len(_active()) == 0 and "finger.finger.0.wire" in bpy.data.objects
    bb.apply_result(bpy.context.scene, designed(bb.scene_to_spec(bpy.context.scene), "T3", "T7"))
    report["before_refine"] = _state()
    _use_core(refine_spec=slow)
    invoke_by_shortcut("bendit.choose_template_alternative", template=0, alternative=0)
    _later(_esc_refine, 1.5)


def _esc_refine():
    active = _active()
    report["refine_label"] = active[0].label if active else None
    report["refine_iteration"] = active[0].status.iteration if active else -1
    report["while_refining"] = _state()
    press_esc()
    _later(_after_esc, 1.0)


def _after_esc():
    report["active_after_esc"] = len(_active())
    report["after_esc"] = _state()
    _use_core(refine_spec=quick_refine)
    invoke_by_shortcut("bendit.choose_template_alternative", template=0, alternative=0)
    _later(_after_refine, 1.5)


def _after_refine():
    report["active_after_refine"] = len(_active())
    report["after_refine"] = _state()
    _finish()


_later(_start, 1.0)
