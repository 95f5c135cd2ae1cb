"""``servo RESULT --frames FRAMES -o TRAJ.csv``: servo pulses for every animation frame.

RESULT is a result of ``simulate`` or ``design`` (its embedded spec is the wire to drive);
FRAMES.json is ``{"fps": 24, "frames": [{"frame": 1, "targets": {"tip": [x, y, z]}}, ...]}``.
Each frame's equilibrium comes from ``bendit.tracking.fit_frames``; servo/mapping.py turns its
cable lengths into pulses. A cable without a servo in the spec's ``servos`` gets its rows with
pulse_us empty, and a note says so. Exit 2 on invalid input (every problem of both files on its
own line, with its JSON path: ``frames[3].targets.tip: unknown marker``), 1 when some frame did
not converge (the file is still written, those rows flagged ``not_converged``) or the solver is
unavailable.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..io_atomic import write_text_atomic
from ..servo.mapping import ServoConfig, ServoConfigError, ServoSample, map_frames, servos_from_spec
from ..servo.trajectory_csv import trajectory_csv_text
from ..spec import SpecError, normalize_spec
from ..spec.errors import ROOT, index_path, key_path
from .common import output_problem, read_json, thread_count

if TYPE_CHECKING:
    from ..core.frame_tracking import FrameSolution

FRAMES_KEYS = ("fps", "frames")
FPS_RANGE = (1e-3, 1e4)  # time_s is written to the microsecond


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("servo", help="per-frame servo trajectory (CSV)")
    parser.add_argument("result", help="result file (JSON) from design or simulate")
    parser.add_argument("--frames", required=True, help="FRAMES.json: fps and marker targets")
    parser.add_argument("-o", "--output", required=True, help="trajectory file (CSV)")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    # Frames are solved in order, each from the previous one's equilibrium, and each is a
    # one-pose problem: the optimiser's pose parallelism has one pose to run.
    parser.add_argument("--threads", type=thread_count, default=None,
                        help="threads for each frame's solve (default 1; a frame is one pose, "
                             "so more do not make it faster)")
    parser.set_defaults(func=run)


@dataclass(frozen=True)
class _Job:
    result: dict[str, Any]
    fps: float
    frames: list[Any]
    servos: dict[str, ServoConfig | None]


def _duplicate_keys(value: Any, path: str) -> list[str]:
    """A problem for every key repeated in one object, anywhere in ``value``."""
    problems = [f"{key_path(path, key)}: duplicate key (JSON keeps only the last value)"
                for key in getattr(value, "duplicate_keys", ())]
    if isinstance(value, dict):
        children = [(key_path(path, key), item) for key, item in value.items()]
    elif isinstance(value, list):
        children = [(index_path(path, i), item) for i, item in enumerate(value)]
    else:
        children = []
    for child_path, item in children:
        problems += _duplicate_keys(item, child_path)
    return problems


def _in_result(problem: str) -> str:
    """A problem of the embedded spec with its path in the result, ``spec.rods[0]...``: the
    result has rods and poses of its own. Only the spec has servos, so their paths stay
    ``servos.<cable>.<field>``, as docs/spec.md writes them."""
    if problem.startswith(("servos.", "servos:", "servos[")):
        return problem
    if problem.startswith(ROOT):
        return "spec" + problem[len(ROOT):]
    return "spec." + problem


def _embedded_spec(result: Any, path: str) -> tuple[dict[str, Any] | None, list[str]]:
    """The result's spec, normalised, or None and why it cannot be driven."""
    if not isinstance(result, dict) or "bendit_result" not in result:
        hint = ("; it is a design spec: run design (or simulate) on it and pass the result"
                if isinstance(result, dict) and "bendit_spec" in result else "")
        return None, [f"{path}: not a result of simulate or design (no bendit_result field){hint}"]
    if isinstance(result["bendit_result"], bool) or result["bendit_result"] != 1:
        return None, [f"bendit_result: must be 1, got {_describe(result['bendit_result'])}"]
    if not isinstance(result.get("spec"), dict):
        problem = "must be an object" if "spec" in result else "missing"
        return None, [f"spec: {problem} (a result of simulate or design embeds its spec)"]
    try:
        spec = normalize_spec(result["spec"])
    except SpecError as exc:
        return None, [_in_result(problem) for problem in exc.problems]
    if not spec["cables"]:
        return None, ["spec.cables: the result has no cables to drive"]
    return spec, []


def _describe(value: Any) -> str:
    """A value as the JSON it was written as (NaN, Infinity, "24", true), or its kind."""
    if isinstance(value, dict | list):
        return "an object" if isinstance(value, dict) else "an array"
    return json.dumps(value)


def _fps_problem(document: dict[str, Any]) -> str | None:
    if "fps" not in document:
        return "fps: missing"
    fps = document["fps"]
    try:
        usable = (isinstance(fps, int | float) and not isinstance(fps, bool)
                  and math.isfinite(fps) and fps > 0)
    except OverflowError:  # an integer beyond float range
        usable = False
    if not usable:
        return f"fps: must be a finite number > 0, got {_describe(fps)}"
    if not FPS_RANGE[0] <= fps <= FPS_RANGE[1]:  # a subnormal fps made time_s infinite
        return f"fps: must be from {FPS_RANGE[0]:g} to {FPS_RANGE[1]:g} frames a second, got {_describe(fps)}"
    return None


def _frames_document(document: Any) -> tuple[float, list[Any] | None, list[str]]:
    """FRAMES.json's fps and frames array, and the problems of its top level and repeated keys
    (validate_frames checks each frame)."""
    if not isinstance(document, dict):
        return 0.0, None, ["(root): FRAMES.json must be an object with fps and frames"]
    problems = [f"{key_path(ROOT, key)}: unknown field (expected fps, frames)"
                for key in document if key not in FRAMES_KEYS]
    problems += _duplicate_keys(document, ROOT)
    fps_problem = _fps_problem(document)
    if fps_problem is not None:
        problems.append(fps_problem)
    frames = document.get("frames")
    if not isinstance(frames, list):
        problems.append("frames: " + ("missing" if "frames" not in document
                                      else "must be an array of {frame, targets}"))
        frames = None
    return (0.0 if fps_problem else float(document["fps"])), frames, problems


def _marker_names(spec: Any) -> list[str] | None:
    """The marker names of a spec, normalised or not; None where it has no readable list."""
    markers = spec.get("markers", []) if isinstance(spec, dict) else None
    if not isinstance(markers, list) or not all(isinstance(m, dict) and isinstance(m.get("name"), str)
                                                 for m in markers):
        return None
    return [m["name"] for m in markers]


def _frame_problems(frames: list[Any], markers: list[str]) -> list[str]:
    try:
        from ..core.frame_tracking import validate_frames
    except ImportError:
        return []  # without the solver the command stops later, saying so
    return validate_frames(frames, markers)


def _job(args: argparse.Namespace) -> tuple[_Job | None, list[str]]:
    """What to track, or every problem of the two input files."""
    try:
        result, document = read_json(args.result), read_json(args.frames)
    except ValueError as exc:
        return None, [str(exc)]
    spec, problems = _embedded_spec(result, args.result)
    fps, frames, frame_problems = _frames_document(document)
    problems += frame_problems
    raw = result.get("spec") if isinstance(result, dict) else None
    markers = _marker_names(spec if spec is not None else raw)
    if frames is not None and markers is not None:  # also when the spec has problems of its own
        problems += _frame_problems(frames, markers)
    if spec is None:
        return None, problems
    try:
        servos = servos_from_spec(spec, [cable["name"] for cable in spec["cables"]])
    except ServoConfigError as exc:
        problems += str(exc).splitlines()
    if problems or frames is None:
        return None, problems
    return _Job(result, fps, frames, servos), []


def _printer(quiet: bool) -> Callable[[int, int], None] | None:
    if quiet:
        return None

    def report(done: int, total: int) -> None:
        if done == total or done % 24 == 0:
            print(f"fitting frames: {done}/{total}", file=sys.stderr)

    return report


def ended_at_stage1(result: dict[str, Any]) -> bool:
    """Whether the result's poses are Stage 1's (summary.stage): their per-edge softening is not
    in result.spec, whose wire is the input's, stiffer one."""
    summary = result.get("summary")
    return isinstance(summary, dict) and summary.get("stage") == "material"


def run(args: argparse.Namespace) -> int:
    job, problems = _job(args)
    if job is not None:  # checked before the long fit, so that its trajectory is not lost
        problem = output_problem(args.output)
        problems = [] if problem is None else [problem]
    if job is None or problems:
        print("\n".join(problems), file=sys.stderr)
        return 2
    try:
        from ..core.frame_tracking import TrackingInputError
        from ..tracking import fit_frames
    except ImportError:
        print("servo: the per-frame solver (bendit.tracking.fit_frames) is not available in "
              "this build", file=sys.stderr)
        return 1
    if not args.quiet:
        for cable in (c for c, servo in job.servos.items() if servo is None):
            print(f"note: cable {cable!r} has no servo in spec.servos: pulse_us left empty",
                  file=sys.stderr)
        if ended_at_stage1(job.result):
            print("note: the design ended at Stage 1 (material), whose per-edge softening is not part of "
                  "the wire: these frames are for result.spec's wire, which misses the design's targets "
                  "by more", file=sys.stderr)
    try:
        solutions = fit_frames(job.result, job.frames, progress=_printer(args.quiet),
                               threads=args.threads or 1)
    except TrackingInputError as exc:
        print("\n".join(exc.problems), file=sys.stderr)
        return 2
    samples = map_frames(solutions, job.servos, job.fps)
    try:
        write_text_atomic(args.output, trajectory_csv_text(samples))
    except OSError as exc:
        print(f"{args.output}: cannot write the trajectory ({exc.strerror or exc})", file=sys.stderr)
        return 2
    flagged = sorted({flag for sample in samples for flag in sample.flags})
    for warning in clamp_warnings(samples):  # the motion is not the fitted one: said even --quiet
        print(warning, file=sys.stderr)
    if not args.quiet:
        print(f"{len(solutions)} frames x {len(job.servos)} cables -> {args.output}"
              + (f" (flags: {', '.join(flagged)})" if flagged else ""), file=sys.stderr)
        print(accuracy_line(solutions), file=sys.stderr)
    return 0 if all(solution.converged for solution in solutions) else 1


def clamp_warnings(samples: list[ServoSample]) -> list[str]:
    """Per cable whose pulse was clamped: in how many frames, at which limit, first and last."""
    warnings = []
    for cable in dict.fromkeys(s.cable for s in samples):
        rows = [s for s in samples if s.cable == cable]
        for flag, limit, side in (("clamped_min", "min_us", "low"), ("clamped_max", "max_us", "high")):
            hit = [s for s in rows if flag in s.flags]
            if hit:
                value = getattr(hit[0], limit)
                span = (f"frame {hit[0].frame}" if len(hit) == 1
                        else f"frames {hit[0].frame} to {hit[-1].frame}")
                warnings.append(f"warning: cable {cable}: {len(hit)} of {len(rows)} frames ask a pulse "
                                f"too {side} and are held at {limit} {value:g} ({span}): the servo cannot "
                                "follow the cable there")
    return warnings


def accuracy_line(solutions: list[FrameSolution]) -> str:
    """How far the fitted frames miss their targets: the largest miss and where, and the mean."""
    scored = [s for s in solutions if s.errors]
    if not scored:
        return "no frame has targets: the tensions are the least that hold the wire"
    worst = max(scored, key=lambda s: s.error_max)
    marker = max(worst.errors, key=lambda m: worst.errors[m])
    mean = sum(e for s in scored for e in s.errors.values()) / sum(len(s.errors) for s in scored)
    return (f"targets missed by {worst.error_max * 1e3:.2f} mm at most (frame {worst.frame}, marker "
            f"{marker}), {mean * 1e3:.2f} mm on average")
