"""Run inside a real Blender window: drive ``bendit.design`` (modal) with window events.

``blender --factory-startup --enable-event-simulate --python-exit-code 1 --python
modal_design.py -- ROOT PKGS REPORT``. The core is replaced by stand-ins (a slow one that
runs until cancelled, then a quick one) so the timing does not depend on the solver. Esc
and Design's shortcut are real window events (``Window.event_simulate``), handled by
Blender's event loop like key presses. Writes REPORT (JSON).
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
from harness import guarded, invoke_by_shortcut, press_esc, window_context  # noqa: E402

bpy.context.preferences.view.show_splash = False
bendit.register()

report: dict = {"bendit": bendit.__file__, "version": bpy.app.version_string}
seen = {"cancel_seen": False, "slow_iterations": 0, "worker_touched_main": False}
main_thread = threading.get_ident()


def slow_core(spec, progress=None, cancel=None):
    """Reports progress until cancelled (a minute at most)."""
    for i in range(12000):
        seen["worker_touched_main"] |= threading.get_ident() == main_thread
        progress({"stage": "material", "iteration": i, "error_max": 0.01 / (i + 1)})
        seen["slow_iterations"] = i
        if cancel.is_set():
            seen["cancel_seen"] = True
            return {"bendit_result": 1, "status": "cancelled"}
        time.sleep(0.005)
    return {"bendit_result": 1, "status": "failed"}


def quick_core(spec, progress=None, cancel=None):
    progress({"stage": "material", "iteration": 1, "error_max": 0.001})
    rods = [{"name": r["name"], "rest_points": r["points"], "templates": []} for r in spec["rods"]]
    poses = [{"name": p["name"], "converged": True, "tensions": p["tensions"],
              "points": {r["name"]: r["points"] for r in spec["rods"]}, "markers": {},
              "error": {}} for p in spec["poses"]]
    return {"bendit_result": 1, "status": "converged", "spec": spec, "poses": poses,
            "rods": rods, "anchors": {}, "summary": {}, "stages": []}


def _state():
    from bendit import blender as bb

    scene = bpy.context.scene
    return [bb.scene_to_spec(scene), sorted(bpy.data.objects.keys()), scene.frame_current,
            scene.bendit.result_json]


def _use_core(run):
    from bendit.blender import core

    core.pipeline = lambda: types.SimpleNamespace(design_spec=run)


def _guarded(step):
    return guarded(step, report, _finish)


def _finish():
    with open(report_path, "w") as f:
        json.dump(report, f)
    bpy.ops.wm.quit_blender()


def _start():
    import example_scenes

    example_scenes.finger(fresh=False)
    window, _ = window_context()
    max(window.screen.areas, key=lambda a: a.width * a.height).type = "VIEW_3D"
    report["before"] = _state()
    _use_core(slow_core)
    invoke_by_shortcut("bendit.design")
    bpy.app.timers.register(_guarded(_press_esc), first_interval=1.5)


def _press_esc():
    from bendit.blender import design_job

    report["running"] = bool(design_job.ACTIVE)
    report["polled_iteration"] = design_job.ACTIVE[0].status.iteration if design_job.ACTIVE else -1
    press_esc()
    bpy.app.timers.register(_guarded(_after_cancel), first_interval=1.0)


def _after_cancel():
    from bendit.blender import design_job

    report["after_cancel"] = _state()
    report["active_after_cancel"] = len(design_job.ACTIVE)
    report.update(seen)
    _use_core(quick_core)
    invoke_by_shortcut("bendit.design")
    bpy.app.timers.register(_guarded(_after_finish), first_interval=1.5)


def _after_finish():
    from bendit.blender import design_job

    report["active_after_finish"] = len(design_job.ACTIVE)
    report["results"] = sorted(ob.name for ob in bpy.context.scene.objects if ob.bendit.result_of)
    _finish()


bpy.app.timers.register(_guarded(_start), first_interval=1.0)
