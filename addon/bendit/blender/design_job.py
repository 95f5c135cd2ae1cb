"""A design run on a worker thread; the main thread polls it (no bpy here at all).

The worker only calls the core with a plain spec dict and puts messages on a queue, so
nothing but Blender's main thread ever touches bpy.
"""

from __future__ import annotations

import math
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

Runner = Callable[..., dict[str, Any]]


@dataclass
class Status:
    """What the panel and status bar show while a job runs."""

    stage: str = "starting"
    iteration: int = 0
    error_max: float = float("nan")  # NaN: nothing measured yet (starting, building the templates)
    fraction: float = 0.0

    def error_text(self) -> str:
        return f"max error {self.error_max * 1e3:.3f} mm" if math.isfinite(self.error_max) else "no error yet"


@dataclass
class DesignJob:
    """``run(spec, progress=, cancel=)`` on a worker; ``spec["options"]`` (stages,
    max_iterations) scales the progress fraction; ``label`` names the job to the user."""

    spec: dict[str, Any]
    run: Runner
    label: str = "Design"
    status: Status = field(default_factory=Status)
    result: dict[str, Any] | None = None
    error: str | None = None
    cancel: threading.Event = field(default_factory=threading.Event)
    _messages: queue.Queue[tuple[str, Any]] = field(default_factory=queue.Queue)
    _thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._work, name="bendit-design", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        try:
            result = self.run(self.spec, progress=lambda p: self._messages.put(("progress", p)),
                              cancel=self.cancel)
            self._messages.put(("done", result))
        except Exception as exc:  # reported to the user on the main thread
            self._messages.put(("error", f"{type(exc).__name__}: {exc}"))

    def poll(self) -> bool:
        """Drain the queue into ``status``/``result``/``error``; True once the run ended."""
        finished = False
        while True:
            try:
                kind, payload = self._messages.get_nowait()
            except queue.Empty:
                return finished
            if kind == "progress":
                self._update(payload)
            elif kind == "done":
                self.result, finished = payload, True
            else:
                self.error, finished = payload, True

    def _update(self, progress: dict[str, Any]) -> None:
        stages = self.spec.get("options", {}).get("stages", []) or ["design"]
        stage = str(progress.get("stage", self.status.stage))
        index = stages.index(stage) if stage in stages else 0
        # A stage's iterations count against the budget; the template database's samples
        # (stage "templates", built once before Stage 2) against their total.
        total = int(progress.get("total") or self.spec.get("options", {}).get("max_iterations", 500))
        within = min(1.0, int(progress.get("iteration", 0)) / max(1, total))
        error = float("nan") if stage == "templates" else float(progress.get("error_max", float("nan")))
        self.status = Status(stage, int(progress.get("iteration", 0)), error, (index + within) / len(stages))

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the core to stop and wait for the thread (threads must end before Blender)."""
        self.cancel.set()
        if self._thread is not None:
            self._thread.join(timeout)


# The job the modal operator is running, read by the panel to draw progress.
ACTIVE: list[DesignJob] = []


def stop_all() -> None:
    """Stop and forget every job (a file load, unregister): an operator whose job is no longer
    in ACTIVE ends without applying anything, so no result reaches another file."""
    jobs = list(ACTIVE)
    ACTIVE.clear()
    for job in jobs:
        job.stop()
