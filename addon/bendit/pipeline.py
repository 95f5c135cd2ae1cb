"""The two jobs of Bend-It as plain functions on spec dictionaries (no bpy, no files).

``simulate_spec`` solves every pose of the given rest shape; ``design_spec`` runs the
optimisation stages. Both accept a raw or normalised spec and return a spec-v1 result.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable
from typing import Any

import numpy as np

from .core.equilibrium import solve_poses
from .core.model_build import build_model
from .core.result import pose_entry, rods_entry, summary, unstable_notes
from .spec import normalize_spec

Progress = Callable[[dict[str, Any]], None]


def job_threads(spec: dict[str, Any], threads: int | None) -> int:
    """The threads a job uses: the caller's, else the spec's ``options.threads``, else all cores."""
    if threads is not None:
        return threads
    return int(spec.get("options", {}).get("threads") or os.cpu_count() or 1)


def simulate_spec(spec: dict[str, Any], progress: Progress | None = None, cancel: Any = None,
                  threads: int | None = None) -> dict[str, Any]:
    spec = normalize_spec(spec)
    threads = job_threads(spec, threads)
    built = build_model(spec)
    params = [built.pose_params(p) for p in spec["poses"]]
    def report(solved: int) -> None:
        if progress:
            progress({"stage": "simulate", "iteration": solved, "total": len(params), "objective": 0.0,
                      "error_max": 0.0, "stress_ratio": 0.0})

    report(0)
    solutions = solve_poses(built, params, threads=threads, solved=report)
    poses = [pose_entry(built, p, s) for p, s in zip(spec["poses"], solutions, strict=True)]
    converged = all(p["converged"] for p in poses)
    result_spec = copy.deepcopy(spec)
    notes = unstable_notes([p for p in poses if p["converged"]])
    notes += [failed_pose_note(p["name"], s.report) for p, s in zip(poses, solutions, strict=True)
              if not p["converged"]]
    notes += yield_notes([p for p in poses if p["converged"]])  # the others have their own note
    from .core.design_result import wire_fabricable

    fabricable = wire_fabricable(built, [], notes)  # the rest wire as given, corners and all
    rods = rods_entry(built)
    for rod, given in zip(rods, spec["rods"], strict=True):
        rod["templates"] = copy.deepcopy(given.get("coils", []))  # export makes them as coils
    return {
        "bendit_result": 1,
        "status": "converged" if converged else "failed",
        "rods": rods,
        "poses": poses,
        "anchors": {c["name"]: list(c["anchor"]) for c in spec["cables"]},
        "summary": {**summary(poses), "fabricable": fabricable},
        "stages": [],
        "notes": notes,
        "spec": result_spec,
    }


def failed_pose_note(name: str, report: Any) -> str:
    """What a pose without an equilibrium shows (the rest shape: a failed solve keeps its start)
    and how far the load steps got, which tells a wire that gives way partway (buckling, a
    cable pulling it through itself) from one that cannot start."""
    reached = report.load_reached
    how_far = (f"equilibria were found up to {100 * reached:.3g} % of its loads" if reached > 0
               else "none was found at any fraction of its loads")
    return (f"pose '{name}': no equilibrium found ({report.message}); {how_far}; its markers and stresses "
            "are the rest shape's, under the full loads")


def yield_notes(poses: list[dict[str, Any]]) -> list[str]:
    """A note per pose whose stress passes the yield strength: the wire would keep a bend there,
    and the elastic model's answer no longer holds."""
    notes = []
    for pose in poses:
        ratio = pose["max_stress_ratio"]
        if ratio > 1:
            rod = max(pose["stress_ratio"], key=lambda name: max(pose["stress_ratio"][name], default=0.0))
            notes.append(f"pose '{pose['name']}': the stress reaches {ratio:.3g} times the yield strength "
                         f"(on rod '{rod}'): the wire would bend for good there, and this elastic answer "
                         "no longer holds")
    return notes


def design_spec(spec: dict[str, Any], progress: Progress | None = None, cancel: Any = None,
                threads: int | None = None) -> dict[str, Any]:
    """Input baseline, then the stages of ``options.stages`` (material, generic, fabricable)."""
    from .core.design_run import run_design
    from .core.stages import NoEquilibrium
    from .templates import templates_registered

    spec = normalize_spec(spec)
    with templates_registered(spec["options"]["user_templates"]):
        try:
            result = run_design(spec, progress=progress, cancel=cancel, threads=job_threads(spec, threads))
            result["notes"] += unreproduced_notes(result, threads)
            return result
        except NoEquilibrium as exc:  # spec-v1: a failed result, still written and marked
            result = simulate_spec(spec, threads=threads)
            result["status"] = "failed"
            result["notes"].append(f"design: {exc}: no stage ran; the poses are the input wire's at the "
                                   "spec's tensions")
            return result


# Markers of a pose simulated again from rest this far from the design's are another equilibrium.
REPRODUCED_M = 1e-6


def unreproduced_notes(result: dict[str, Any], threads: int | None = None) -> list[str]:
    """A note per pose that ``simulate`` on the result's spec, solving from rest, does not find
    where the design left it: the design's solves are warm-started along its path and can follow
    a branch a cold solve misses (a pinned arch the design held above its pins, unstable, fell
    through them). A Stage-1 result's spec is the input wire (docs/spec.md): not checked."""
    if result.get("status") == "cancelled" or result["summary"].get("stage") in (None, "input", "material"):
        return []
    again = simulate_spec(result["spec"], threads=threads)["poses"]
    notes = []
    for pose, redo in zip(result["poses"], again, strict=True):
        moved = max((float(np.linalg.norm(np.subtract(redo["markers"][m], x)))
                     for m, x in pose["markers"].items()), default=0.0)
        if not redo["converged"]:
            notes.append(f"pose '{pose['name']}': simulated again from rest (`simulate` on the result's spec), "
                         "the designed wire finds no equilibrium")
        elif moved > REPRODUCED_M:
            notes.append(f"pose '{pose['name']}': simulated again from rest (`simulate` on the result's spec), "
                         f"the designed wire settles {moved * 1e3:.2f} mm from the design's equilibrium "
                         "(another equilibrium of the same wire)")
    return notes


def refine_spec(result: dict[str, Any], pins: list[dict[str, Any]], progress: Progress | None = None,
                cancel: Any = None, threads: int | None = None) -> dict[str, Any]:
    """Stage 3 alone, from a design result, with ``pins`` ({rod, slot, type}) choosing templates."""
    from .core.design_run import refine_fabricable

    threads = job_threads(result.get("spec", {}), threads)
    return refine_fabricable(result, pins, progress=progress, cancel=cancel, threads=threads)
