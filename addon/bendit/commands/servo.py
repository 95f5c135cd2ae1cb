"""``servo RESULT --frames FRAMES -o TRAJ.csv``: servo pulses for every animation frame.

FRAMES.json is ``{"fps": 24, "frames": [{"frame": 1, "targets": {"tip": [x, y, z]}}, ...]}``.
Each frame's equilibrium comes from ``bendit.tracking.fit_frames``; servo/mapping.py turns its
cable lengths into pulses. Exit 2 on invalid input (every problem of the frames file on its own
line, with its JSON path: ``frames[3].targets.tip: unknown marker``), 1 when some frame did not converge (the
file is still written, those rows flagged ``not_converged``) or the solver is unavailable.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

from ..io_atomic import write_text_atomic
from ..servo.mapping import ServoConfigError, map_frames, servos_from_spec
from ..servo.trajectory_csv import trajectory_csv_text
from .common import output_problem


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("servo", help="per-frame servo trajectory (CSV)")
    parser.add_argument("result", help="result file (JSON) from design")
    parser.add_argument("--frames", required=True, help="FRAMES.json: fps and marker targets")
    parser.add_argument("-o", "--output", required=True, help="trajectory file (CSV)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.set_defaults(func=run)


def _load_json(path: str) -> Any:
    try:
        with open(path, encoding="utf-8") as handle:
            return json.load(handle)
    except OSError as exc:
        raise ValueError(f"{path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from None


def _frames(document: Any) -> tuple[float, list[dict[str, Any]]]:
    if not isinstance(document, dict):
        raise ValueError("(root): FRAMES.json must be an object with fps and frames")
    unknown = sorted(set(document) - {"fps", "frames"})
    if unknown:  # a misspelt fps would otherwise be missed only if fps is absent too
        raise ValueError(f"{unknown[0]}: unknown field (expected fps, frames)")
    fps = document.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, int | float) or fps <= 0:
        raise ValueError("fps: must be a number > 0")
    frames = document.get("frames")
    if not isinstance(frames, list):
        raise ValueError("frames: must be an array of {frame, targets}")
    if not frames:
        raise ValueError("frames: needs at least 1 frame")
    for i, frame in enumerate(frames):
        if not isinstance(frame, dict) or not isinstance(frame.get("frame"), int):
            raise ValueError(f"frames[{i}].frame: must be an integer")
    return float(fps), frames


def _printer(quiet: bool) -> Callable[[int, int], None] | None:
    if quiet:
        return None

    def report(done: int, total: int) -> None:
        if done == total or done % 24 == 0:
            print(f"fitting frames: {done}/{total}", file=sys.stderr)

    return report


def run(args: argparse.Namespace) -> int:
    try:
        result = _load_json(args.result)
        fps, frames = _frames(_load_json(args.frames))
        spec = result.get("spec", {}) if isinstance(result, dict) else {}
        cables = [cable["name"] for cable in spec.get("cables", [])]
        if not cables:
            raise ValueError("spec.cables: the result has no cables to drive")
        servos = servos_from_spec(spec, cables)
    except (ValueError, ServoConfigError) as exc:
        print(exc, file=sys.stderr)
        return 2
    problem = output_problem(args.output)
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    try:
        from ..core.frame_tracking import TrackingInputError
        from ..tracking import fit_frames
    except ImportError:
        print("servo: the per-frame solver (bendit.tracking.fit_frames) is not available in "
              "this build", file=sys.stderr)
        return 1
    try:
        solutions = fit_frames(result, frames, progress=_printer(args.quiet))
    except TrackingInputError as exc:
        for problem in exc.problems:
            print(problem, file=sys.stderr)
        return 2
    samples = map_frames(solutions, servos, fps)
    try:
        write_text_atomic(args.output, trajectory_csv_text(samples))
    except OSError as exc:
        print(f"{args.output}: cannot write the trajectory ({exc.strerror or exc})", file=sys.stderr)
        return 2
    flagged = sorted({flag for sample in samples for flag in sample.flags})
    if not args.quiet:
        print(f"{len(solutions)} frames x {len(servos)} cables -> {args.output}"
              + (f" (flags: {', '.join(flagged)})" if flagged else ""), file=sys.stderr)
    return 0 if all(solution.converged for solution in solutions) else 1
