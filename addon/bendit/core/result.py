"""Assembling spec-v1 result dictionaries from pose solutions."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _native
from .equilibrium import PoseSolution
from .model_build import BuiltModel


def marker_positions(built: BuiltModel, positions: np.ndarray) -> dict[str, list[float]]:
    return {name: built.marker_position(positions, name).tolist() for name in built.marker_nodes}


def marker_errors(built: BuiltModel, positions: np.ndarray, targets: dict[str, Any]) -> dict[str, float]:
    return {name: float(np.linalg.norm(built.marker_position(positions, name) - np.asarray(t, float)))
            for name, t in targets.items()}


def pose_entry(built: BuiltModel, pose: dict[str, Any], sol: PoseSolution) -> dict[str, Any]:
    tensions = dict(zip(built.cable_names, map(float, sol.params.tensions), strict=True))
    lengths = _native.cable_lengths(built.model, sol.state, sol.params)
    return {
        "name": pose["name"],
        "converged": bool(sol.report.converged),
        "load_reached": float(sol.report.load_reached),
        # A zero-energy motion (a spin about the line through two pins) is no instability.
        "stable": bool(sol.report.stable or sol.report.neutral),
        "neutral": bool(sol.report.neutral),
        "turns_about_supports": bool(sol.report.turns),
        "iterations": int(sol.report.iterations),
        "residual": float(sol.report.residual),
        "tensions": tensions,
        "cable_lengths": dict(zip(built.cable_names, map(float, lengths), strict=True)),
        "points": built.rod_positions(sol.positions),
        "markers": marker_positions(built, sol.positions),
        "error": marker_errors(built, sol.positions, pose.get("targets", {})),
        "max_stress_ratio": sol.max_stress_ratio,
        "stress_ratio": {name: sol.stress_ratio[built.model.rod_nodes(i)].tolist()
                         for i, name in enumerate(built.rod_names)},
    }


def unstable_notes(poses: list[dict[str, Any]]) -> list[str]:
    """A note for each pose entry whose equilibrium is not stable."""
    return [f"pose '{p['name']}': the equilibrium found is not stable ({_why_unstable(p)}); a slightly "
            "imperfect rest shape or load finds the stable one" for p in poses if not p["stable"]]


def _why_unstable(pose: dict[str, Any]) -> str:
    if pose.get("turns_about_supports"):
        return ("the wire would turn about its supports, which leave that motion free: an arch between "
                "two pins pushed over at its crown, say")
    return "a wire under compression past its buckling load, say, held straight by symmetry"


def summary(poses: list[dict[str, Any]]) -> dict[str, Any]:
    errors = [e for p in poses for e in p["error"].values()]
    return {
        "error_mean": float(np.mean(errors)) if errors else 0.0,
        "error_max": float(np.max(errors)) if errors else 0.0,
        "max_stress_ratio": max((p["max_stress_ratio"] for p in poses), default=0.0),
    }


def rods_entry(built: BuiltModel) -> list[dict[str, Any]]:
    return [{"name": name, "rest_points": built.rod_points[i].tolist(), "templates": []}
            for i, name in enumerate(built.rod_names)]
