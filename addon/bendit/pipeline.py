"""The two jobs of Bend-It as plain functions on spec dictionaries (no bpy, no files).

``simulate_spec`` solves every pose of the given rest shape; ``design_spec`` runs the
optimisation stages. Both accept a raw or normalised spec and return a spec-v1 result.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from .core.equilibrium import PoseSolution, solve_poses
from .core.model_build import build_model
from .core.result import pose_entry, rods_entry, summary
from .core.stages import run_stage
from .spec import normalize_spec

Progress = Callable[[dict[str, Any]], None]


def simulate_spec(spec: dict[str, Any], progress: Progress | None = None, cancel: Any = None,
                  threads: int = 2) -> dict[str, Any]:
    spec = normalize_spec(spec)
    built = build_model(spec)
    params = [built.pose_params(p) for p in spec["poses"]]
    if progress:
        progress({"stage": "simulate", "iteration": 0, "objective": 0.0, "error_max": 0.0,
                  "stress_ratio": 0.0})
    solutions = solve_poses(built, params, threads=threads)
    poses = [pose_entry(built, p, s) for p, s in zip(spec["poses"], solutions, strict=True)]
    converged = all(p["converged"] for p in poses)
    result_spec = copy.deepcopy(spec)
    return {
        "bendit_result": 1,
        "status": "converged" if converged else "failed",
        "rods": rods_entry(built),
        "poses": poses,
        "anchors": {c["name"]: list(c["anchor"]) for c in spec["cables"]},
        "summary": {**summary(poses), "fabricable": False},
        "stages": [],
        "spec": result_spec,
    }


IMPLEMENTED_STAGES = ("material",)


def design_spec(spec: dict[str, Any], progress: Progress | None = None, cancel: Any = None,
                threads: int = 2) -> dict[str, Any]:
    """Input baseline, then the stages of ``options.stages`` that exist (Stage 1 so far)."""
    spec = normalize_spec(spec)
    built = build_model(spec)
    requested = spec["options"]["stages"]
    outcomes = [run_stage(built, "input", tensions=None, anchors=None, threads=threads,
                          progress=progress, cancel=cancel)]
    notes = [f"stage '{s}' is not implemented yet and was skipped"
             for s in requested if s not in IMPLEMENTED_STAGES]
    for name in requested:
        if name not in IMPLEMENTED_STAGES or outcomes[-1].status == "cancelled":
            continue
        # Each stage starts from the spec's tensions: started on the baseline's optimum, where
        # the yield constraint is active, MMA stalls before the stiffness can move.
        outcomes.append(run_stage(built, name, tensions=None, anchors=None,
                                  threads=threads, progress=progress, cancel=cancel))
    final = outcomes[-1]
    ev = final.evaluation
    poses = []
    for t, pose in enumerate(spec["poses"]):
        sol = PoseSolution(state=ev.states[t], params=ev.params[t], report=_Converged(),
                           positions=ev.states[t].positions(built.model.num_nodes),
                           stress_ratio=_native_stress(built, ev.states[t], ev.params[t]))
        poses.append(pose_entry(built, pose, sol))
    rods = rods_entry(built)
    for rod in rods:
        rod["regions"] = [{"s_start": r.s_start, "s_end": r.s_end, "templates": r.templates}
                          for r in final.regions if r.rod == rod["name"]]
        rod["labelled_edges"] = final.labelled.get(rod["name"], [])
    result_spec = copy.deepcopy(spec)
    for cable in result_spec["cables"]:
        cable["anchor"] = final.anchors.get(cable["name"], cable["anchor"])
    for pose, tensions in zip(result_spec["poses"], final.tensions, strict=True):
        pose["tensions"] = tensions
    return {
        "bendit_result": 1,
        "status": final.status,
        "rods": rods,
        "poses": poses,
        "anchors": final.anchors,
        "summary": {**summary(poses), "fabricable": False},
        "stages": [o.record() for o in outcomes],
        "notes": notes,
        "spec": result_spec,
    }


class _Converged:
    """Report of an equilibrium the optimiser accepted (it only keeps converged ones)."""

    converged = True
    stable = True
    iterations = 0
    residual = 0.0


def _native_stress(built: Any, state: Any, params: Any) -> Any:
    from . import _native

    return _native.node_stress_ratio(built.model, state, params)
