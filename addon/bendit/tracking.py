"""Servo trajectories: the tensions (and cable lengths) that make a designed character follow
an animation, frame by frame (issue 6, spec-v1 "Servo trajectory").

``fit_frames(result, frames)`` rebuilds the native model from ``result["spec"]`` (the design's
final rest shape, anchors and tensions), fixes the rest shape, stiffness and anchors, and for
each frame in order solves the tensions that best match that frame's targets (cable cost
weight ``options.cable_weight``, the yield constraint on), warm-started from the previous
frame. Each frame's ``cable_lengths`` are the route lengths (anchor, guides, attachment) at
its equilibrium, as ``_native.cable_lengths`` gives them. See core/frame_tracking.py.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from .core.frame_tracking import (
    DEFAULT_ALGORITHM,
    CancelLike,
    FrameSolution,
    FrameTracker,
    TrackingInputError,
    parse_frames,
    track,
    validate_frames,
)
from .core.model_build import BuiltModel, build_model
from .spec import SpecError, normalize_spec

__all__ = ["FrameSolution", "TrackingInputError", "fit_frames", "tracking_model", "validate_frames"]


def tracking_model(result: dict[str, Any]) -> BuiltModel:
    """The native model of ``result["spec"]`` with every cable's anchor fixed where it is."""
    spec = result.get("spec") if isinstance(result, dict) else None
    if isinstance(result, dict) and "bendit_spec" in result and "bendit_result" not in result:
        raise TrackingInputError(["(root): this is a design spec, not a result: run simulate or design first"])
    if not isinstance(spec, dict):
        raise TrackingInputError(["spec: the result embeds no spec (run design or simulate first)"])
    try:
        spec = normalize_spec(spec)
    except SpecError as exc:
        raise TrackingInputError([f"spec.{p}" if not p.startswith("(root)") else "spec" + p[6:]
                                  for p in exc.problems]) from None
    spec = copy.deepcopy(spec)
    for cable in spec["cables"]:
        cable["anchor_box"] = [list(cable["anchor"]), list(cable["anchor"])]
    return build_model(spec)


def fit_frames(result: dict[str, Any], frames: list[dict[str, Any]],
               progress: Callable[[int, int], None] | None = None, cancel: CancelLike | None = None,
               threads: int = 1, algorithm: str = DEFAULT_ALGORITHM,
               warm_start: bool = True) -> list[FrameSolution]:
    """One FrameSolution per frame, in order.

    ``frames`` is FRAMES.json's ``frames`` array; invalid frames raise TrackingInputError (all
    problems, each with its JSON path). ``progress(done, total)`` is called after every frame;
    ``cancel`` (anything with ``is_set()``, e.g. a threading.Event) stops between frames and the
    frames solved so far are returned. ``threads`` goes to the optimiser (one pose per frame,
    so it rarely matters); ``algorithm`` is the NLopt method (mma, ccsaq, slsqp). With
    ``warm_start=False`` every frame starts cold, from zero tension and the rest state (for
    comparison only).
    """
    built = tracking_model(result)
    parsed = parse_frames(frames, list(built.marker_nodes))
    tracker = FrameTracker(built, threads=threads, algorithm=algorithm, warm_start=warm_start)
    return track(tracker, parsed, progress=progress, cancel=cancel)
