"""``bendit.design``: runs the design on a worker thread with progress; Esc cancels."""

from __future__ import annotations

from typing import Any

import bpy

from . import core, design_job, results
from .scene_to_spec import SpecError


def _redraw(context: Any) -> None:
    for area in context.screen.areas if context.screen else ():
        if area.type == "VIEW_3D":
            area.tag_redraw()


class BENDIT_OT_design(bpy.types.Operator):
    """Optimise the wire's rest shape, cable anchors and tensions to reach the target poses"""

    bl_idname = "bendit.design"
    bl_label = "Design"
    bl_options = {"REGISTER", "UNDO"}

    _timer: Any = None
    _job: design_job.DesignJob | None = None

    def execute(self, context: Any) -> set[str]:
        # Without a window (scripts, ``blender -b``) timers never fire, so run synchronously.
        try:
            results.apply_result(context.scene, core.design(context.scene))
        except (SpecError, core.CoreMissing, RuntimeError, ValueError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, "Design finished")
        return {"FINISHED"}

    def invoke(self, context: Any, _event: Any) -> set[str]:
        if design_job.ACTIVE:
            self.report({"WARNING"}, "A design is already running")
            return {"CANCELLED"}
        try:
            spec = core.design_spec_for(context.scene)
            run = core.pipeline().design_spec
        except (SpecError, core.CoreMissing, ValueError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._job = design_job.DesignJob(spec, run)
        design_job.ACTIVE.append(self._job)
        self._job.start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context: Any, event: Any) -> set[str]:
        job = self._job
        assert job is not None
        if event.type == "ESC":
            job.stop()
            self._finish(context)
            self.report({"WARNING"}, "Design cancelled; the scene is unchanged")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        done = job.poll()
        s = job.status
        context.workspace.status_text_set(
            f"Bend-It: {s.stage}, iteration {s.iteration}, max error "
            f"{s.error_max * 1e3:.3f} mm ({s.fraction:.0%}) — Esc to cancel")
        _redraw(context)
        if not done:
            return {"RUNNING_MODAL"}
        self._finish(context)
        if job.error is not None or job.result is None:
            self.report({"ERROR"}, job.error or "The core returned nothing")
            return {"CANCELLED"}
        if job.result.get("status") == "cancelled":
            self.report({"WARNING"}, "Design cancelled; the scene is unchanged")
            return {"CANCELLED"}
        results.apply_result(context.scene, job.result)
        self.report({"INFO"}, f"Design {job.result.get('status', 'finished')}")
        return {"FINISHED"}

    def _finish(self, context: Any) -> None:
        context.window_manager.event_timer_remove(self._timer)
        context.workspace.status_text_set(None)
        design_job.ACTIVE.clear()
        _redraw(context)
