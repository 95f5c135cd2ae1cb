"""The design stages on a built model: input baseline and Stage 1 (material).

Each stage runs the native optimiser on its own thread of control; the caller's progress
callback is fed by polling the native monitor, and a cancel event requests a stop.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _native
from .design_setup import design_poses, design_settings, optimizer_options
from .model_build import BuiltModel
from .regions import Region, corner_nodes, grow_regions, labelled_edges

FREE_LEG_SHARE = 0.3  # of Stage 1's iterations, spent without the sparsity prior


class NoEquilibrium(RuntimeError):
    """A stage found no equilibrium at its starting point: it has nothing to optimise from."""


@dataclass
class StageOutcome:
    name: str
    status: str
    seconds: float
    iterations: int
    evaluation: Any  # _native.DesignEvaluation at the returned point
    tensions: list[dict[str, float]]
    anchors: dict[str, list[float]]
    regions: list[Region]
    labelled: dict[str, list[int]]  # labelled edge indices per rod (Stage 1)
    message: str = ""
    algorithm: str = ""  # the NLopt algorithm that ran ("auto" resolved)

    def record(self) -> dict[str, Any]:
        ev = self.evaluation
        entry = {"name": self.name, "status": self.status, "seconds": self.seconds,
                 "iterations": self.iterations, "error_mean": float(ev.error_mean),
                 "error_max": float(np.max(ev.error_max, initial=0.0)),
                 "max_stress_ratio": float(np.max(ev.max_stress_ratio, initial=0.0))}
        if self.algorithm:
            entry["algorithm"] = self.algorithm
        if self.message:
            entry["message"] = self.message
        return entry


def _run_native(problem: Any, z0: np.ndarray, options: Any, progress: Callable | None,
                cancel: threading.Event | None, done: int = 0) -> Any:
    """One optimiser run; ``done``: the evaluations of the stage's legs before it, so the
    progress counts the stage's evaluations on from there rather than from 1 again."""
    monitor = _native.DesignMonitor()
    box: dict[str, Any] = {}

    def work() -> None:
        box["result"] = _native.optimize_design(problem, z0, options, monitor)

    worker = threading.Thread(target=work, name=f"bendit-{options.stage}")
    worker.start()
    last = -1
    try:
        while worker.is_alive():
            worker.join(0.05)
            if cancel is not None and cancel.is_set():
                monitor.request_cancel()
            snap = monitor.snapshot()
            # A later leg's monitor reads zeros until its first evaluation: nothing to show yet.
            if progress and snap.iteration != last and (snap.iteration > 0 or done == 0):
                last = snap.iteration
                progress({"stage": options.stage, "iteration": done + snap.iteration,
                          "objective": snap.objective, "error_max": snap.error_max,
                          "stress_ratio": snap.stress_ratio})
    except BaseException:  # SIGTERM's SystemExit, say: the optimiser stops before the process does
        monitor.request_cancel()  # (ended under a running native thread, it had aborted, exit 134)
        worker.join()
        raise
    return box["result"]


def run_stage(built: BuiltModel, name: str, *, tensions: list[dict[str, float]] | None,
              anchors: dict[str, list[float]] | None, threads: int,
              progress: Callable | None = None, cancel: threading.Event | None = None,
              max_iterations: int | None = None) -> StageOutcome:
    """``max_iterations`` overrides the spec's (a stage's repair run gets what its first left)."""
    start = time.perf_counter()
    material = name == "material"
    options = optimizer_options(built, name, threads)
    if max_iterations is not None:
        options.max_iterations = max(1, max_iterations)
    if material:
        result, used = _run_material(built, tensions, anchors, options, progress, cancel)
    else:
        problem = _native.DesignProblem(built.model, design_poses(built, tensions, anchors),
                                        design_settings(built, False))
        result = _run_native(problem, problem.initial_point(), options, progress, cancel)
        used = result.iterations
    if result.status == "failed" and not result.z.size:
        raise NoEquilibrium(f"stage {name}: {result.message or 'equilibrium failed'}")
    params = result.best.params
    cables = built.cable_names
    out_tensions = [dict(zip(cables, map(float, p.tensions), strict=True)) for p in params]
    out_anchors = {c: list(map(float, params[0].anchors[i])) for i, c in enumerate(cables)} if params else {}
    regions, labelled = _regions(built, params) if material else ([], {})
    return StageOutcome(name=name, status=result.status, seconds=time.perf_counter() - start,
                        iterations=used, evaluation=result.best,
                        tensions=out_tensions, anchors=out_anchors, regions=regions, labelled=labelled,
                        message=result.message, algorithm=result.algorithm)


def _run_material(built: BuiltModel, tensions: list[dict[str, float]] | None,
                  anchors: dict[str, list[float]] | None, options: Any, progress: Callable | None,
                  cancel: threading.Event | None) -> tuple[Any, int]:
    """Stage 1 in two legs: without the sparsity prior, then with it from where the first ended.

    The prior (Σ‖p/p̂ − 1‖²)^(1/α), α > 2, is steepest next to p̂, where every edge starts: an
    edge the first steps do not soften never softens, so the prior alone keeps whichever edges
    the start happened to pick (on the finger: only the first bone, none of its other joints).
    Softened first, the prior then pushes back what does not earn its softening. The legs share
    the objective's normalisation and the iteration budget. The second leg stops when it stalls
    (``stall_evaluations``), not on one step that changes the objective by less than
    ``tolerance``: next to the round wire the prior is steep, so MMA's first steps from the
    first leg's point are tiny, and a heavier prior stopped there with more edges labelled.
    """
    poses = design_poses(built, tensions, anchors)
    settings = design_settings(built, True)
    weight, total = settings.sparsity_weight, options.max_iterations
    if weight == 0 or total < 2:
        problem = _native.DesignProblem(built.model, poses, settings)
        result = _run_native(problem, problem.initial_point(), options, progress, cancel)
        return result, result.iterations
    settings.sparsity_weight = 0.0
    free = _native.DesignProblem(built.model, poses, settings)
    options.max_iterations = max(1, int(FREE_LEG_SHARE * total))
    first = _run_native(free, free.initial_point(), options, progress, cancel)
    if not first.z.size or first.status == "cancelled":
        return first, first.iterations
    settings.sparsity_weight = weight
    sparse = _native.DesignProblem(built.model, poses, settings)
    sparse.objective_scale = free.objective_scale
    sparse.set_warm_states(list(first.best.states))
    options.max_iterations = max(1, total - first.iterations)
    options.tolerance = 0.0  # its first steps are small by design: it stops on stalling
    second = _run_native(sparse, first.z, options, progress, cancel, done=first.iterations)
    if not second.z.size:
        return first, first.iterations
    return second, first.iterations + second.iterations


def _cable_points(built: BuiltModel, rod: str) -> tuple[float, ...]:
    """Arc positions (m) of the cable guides and attachments on a rod."""
    length = built.rod_length(built.rod_index(rod))
    points = [p for c in built.spec["cables"] for p in (c["attach"], *c.get("guides", []))]
    return tuple(p["s"] * length for p in points if p["rod"] == rod)


def _regions(built: BuiltModel, params: list[Any]) -> tuple[list[Region], dict[str, list[int]]]:
    reference = built.model.default_stiffness()
    ratio = np.stack([p.edge_stiffness / reference for p in params])  # (poses, edges, 4)
    threshold = built.spec["options"]["label_threshold"]
    template_length = built.spec["machine"]["template_length"]
    regions, labelled = [], {}
    for r, name in enumerate(built.rod_names):
        edges = built.model.rod_edges(r)
        lengths = built.model.rest_edge_length[edges]
        mask = labelled_edges(ratio[:, edges], threshold)
        labelled[name] = np.flatnonzero(mask).tolist()
        regions += grow_regions(name, lengths, mask, template_length, _cable_points(built, name),
                                corner_nodes(built.rod_points[r], template_length))
    return regions, labelled
