"""``bendit.design`` and ``bendit.choose_template_alternative``: core runs on a worker thread
with progress; Esc cancels; the scene changes only when a run ends well.

A file load stops the running job (a ``load_pre`` handler) and Blender cancels the modal
operator (``cancel``), so a result is never applied to the file opened meanwhile.
"""

from __future__ import annotations

from typing import Any

import bpy
from bpy.app.handlers import persistent
from bpy.props import IntProperty

from . import core, design_job, results, templates
from .reporting import USER_ERRORS, guarded, redraw_3d


class JobModal:
    """Runs a :class:`~.design_job.DesignJob` under a window: a timer polls it, Esc cancels.

    Subclasses start it with :meth:`_launch` and write a good result with ``_apply`` into the
    scene it was started on (the user may switch scenes while it runs).
    """

    _timer: Any = None
    _job: design_job.DesignJob | None = None
    # The scene the job was started on, by pointer: a Python reference to a deleted scene is unsafe.
    # A scene made after it was deleted can take its address: its session_uid (Blender 4.x+) or,
    # without one, its name tells them apart.
    _scene_pointer: int = 0
    _scene_uid: int | None = None
    _scene_name: str = ""

    def _apply(self, scene: Any, result: dict[str, Any]) -> str:
        raise NotImplementedError

    def _launch(self, context: Any, job: design_job.DesignJob) -> set[str]:
        self._job = job
        scene = context.scene
        self._scene_pointer, self._scene_name = scene.as_pointer(), scene.name
        self._scene_uid = getattr(scene, "session_uid", None)
        design_job.ACTIVE.append(job)
        job.start()
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context: Any, event: Any) -> set[str]:
        job = self._job
        assert job is not None
        if job not in design_job.ACTIVE:  # stopped by a file load or unregister
            self._finish(context)
            return {"CANCELLED"}
        if event.type == "ESC":
            job.stop()
            return self._cancelled(context, job)
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        done = job.poll()
        s = job.status
        context.workspace.status_text_set(
            f"Bend-It {job.label}: {s.stage}, iteration {s.iteration}, {s.error_text()} "
            f"({s.fraction:.0%}) — Esc to cancel")
        redraw_3d(context)
        return self._ended(context, job) if done else {"RUNNING_MODAL"}

    def _ended(self, context: Any, job: design_job.DesignJob) -> set[str]:
        if job.cancel.is_set() or (job.result or {}).get("status") == "cancelled":
            return self._cancelled(context, job)
        self._finish(context)
        if job.error is not None or job.result is None:
            self.report({"ERROR"}, job.error or "The core returned nothing")
            return {"CANCELLED"}
        scene = self._started_scene()
        if scene is None:
            self.report({"WARNING"}, f"Scene {self._scene_name} was deleted while the {job.label.lower()} "
                                     "ran; its result is dropped")
            return {"CANCELLED"}
        try:
            message = self._apply(scene, job.result)
        except USER_ERRORS as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, message)
        return {"FINISHED"}

    def _started_scene(self) -> Any:
        """The scene the job was started on, or None if it was deleted since (a new scene at its
        address is another scene: the audit's result had landed in one)."""
        def same(s: Any) -> bool:
            if s.as_pointer() != self._scene_pointer:
                return False
            uid = getattr(s, "session_uid", None)
            return uid == self._scene_uid if uid is not None else s.name == self._scene_name

        return next((s for s in bpy.data.scenes if same(s)), None)

    def _cancelled(self, context: Any, job: design_job.DesignJob) -> set[str]:
        self._finish(context)
        self.report({"WARNING"}, f"{job.label} cancelled; the scene is unchanged")
        return {"CANCELLED"}

    def cancel(self, context: Any) -> None:
        """Blender ends the operator (a file load, the window closing): stop, change nothing."""
        if self._job is not None:
            self._job.stop()
        self._finish(context)

    def _finish(self, context: Any) -> None:
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        if context.workspace is not None:
            context.workspace.status_text_set(None)
        if self._job in design_job.ACTIVE:
            design_job.ACTIVE.remove(self._job)
        redraw_3d(context)


def _busy(op: bpy.types.Operator) -> bool:
    if design_job.ACTIVE:
        op.report({"WARNING"}, f"A {design_job.ACTIVE[0].label.lower()} is already running")
        return True
    return False


class BENDIT_OT_design(JobModal, bpy.types.Operator):
    """Optimise the wire's rest shape, cable anchors and tensions to reach the target poses"""

    bl_idname = "bendit.design"
    bl_label = "Design"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context: Any) -> set[str]:
        # Without a window (scripts, ``blender -b``) timers never fire, so run synchronously.
        def run() -> str:
            result = core.design(context.scene)
            results.apply_result(context.scene, result)
            return design_message(result)

        return guarded(self, run)

    def invoke(self, context: Any, _event: Any) -> set[str]:
        if context.window is None:
            return self.execute(context)
        if _busy(self):
            return {"CANCELLED"}
        try:
            spec = core.design_spec_for(context.scene)
            run = core.pipeline().design_spec
        except USER_ERRORS as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return self._launch(context, design_job.DesignJob(spec, run))

    def _apply(self, scene: Any, result: dict[str, Any]) -> str:
        results.apply_result(scene, result)
        return design_message(result)


def design_message(result: dict[str, Any]) -> str:
    """What the status bar says when a design is in: its status in words, and its worst error."""
    status = result.get("status", "finished")
    words = {"converged": "Design converged",
             "max_iterations": "Design done (its last stage used all its iterations)",
             "failed": "Design failed"}.get(status, f"Design {status}")
    error = result.get("summary", {}).get("error_max")
    return words + (f": max error {error * 1e3:.2f} mm" if isinstance(error, int | float) else "")


def refine_job(choice: templates.Choice) -> design_job.DesignJob:
    """A job re-running Stage 3 for ``choice`` (its progress scaled as one fabricable stage)."""
    stored = choice.refine_from or {}
    iterations = stored.get("spec", {}).get("options", {}).get("max_iterations", 500)
    options = {"stages": ["fabricable"], "max_iterations": iterations}
    return design_job.DesignJob({"options": options},
                                lambda _spec, progress, cancel: templates.refine(choice, progress, cancel),
                                label="Refinement")


class BENDIT_OT_choose_template_alternative(JobModal, bpy.types.Operator):
    """Use the chosen alternative bending template for the active wire section (after a full
    design, Stage 3 runs again with it: progress in the panel, Esc cancels)"""

    bl_idname = "bendit.choose_template_alternative"
    bl_label = "Use Alternative"
    bl_options = {"REGISTER", "UNDO"}

    template: IntProperty(name="Template", default=-1)
    alternative: IntProperty(name="Alternative", default=-1)

    _choice: templates.Choice | None = None

    def _plan(self, context: Any) -> templates.Choice:
        settings = context.scene.bendit
        template = self.template if self.template >= 0 else settings.template_index
        alternative = self.alternative
        if alternative < 0 and 0 <= template < len(settings.templates):
            alternative = settings.templates[template].alternative_index
        return templates.plan_choice(context.scene, template, alternative)

    def execute(self, context: Any) -> set[str]:
        def run() -> str:
            choice = self._plan(context)
            refined = templates.refine(choice) if choice.refine_from is not None else None
            return _chosen_message(templates.apply_choice(context.scene, choice, refined), choice)

        return guarded(self, run)

    def invoke(self, context: Any, _event: Any) -> set[str]:
        if context.window is None:
            return self.execute(context)
        if _busy(self):
            return {"CANCELLED"}
        try:
            self._choice = self._plan(context)
            if self._choice.refine_from is not None:
                core.pipeline()  # say the core is missing now, not after a start
        except USER_ERRORS as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if self._choice.refine_from is None:
            return self.execute(context)
        return self._launch(context, refine_job(self._choice))

    def _apply(self, scene: Any, result: dict[str, Any]) -> str:
        assert self._choice is not None
        return _chosen_message(templates.apply_choice(scene, self._choice, result) + " (refined)", self._choice)


def _chosen_message(chosen: str, choice: templates.Choice) -> str:
    return f"Template {chosen}" + (f"; {choice.note}" if choice.note else "")


CLASSES = (BENDIT_OT_design, BENDIT_OT_choose_template_alternative)


@persistent
def _stop_on_load(*_args: Any) -> None:
    """A file load stops the running job; its result belongs to the file being closed."""
    design_job.stop_all()


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    if _stop_on_load not in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.append(_stop_on_load)


def unregister() -> None:
    design_job.stop_all()
    while _stop_on_load in bpy.app.handlers.load_pre:
        bpy.app.handlers.load_pre.remove(_stop_on_load)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
