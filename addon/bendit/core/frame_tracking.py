"""Per-frame tension fits on a finished design: the solver behind servo trajectories.

Every frame is a one-pose, tensions-only design problem (method.md §2 with the rest shape, the
stiffness and the anchors fixed): minimise 1/2 Σ|x_m − x̂_m|² + w_c/2 |τ|² over the frame's
listed markers m, subject to equilibrium and the yield constraint, with 0 ≤ τ ≤ max_tension.
Markers a frame does not list are unconstrained in it. Frames are solved in order; each starts
from the previous frame's tensions and equilibrium (``DesignProblem.set_warm_states``), so a
smooth animation costs a few equilibrium solves per frame. The first frame starts from the
spec pose whose targets are nearest to it.

Frames are validated up front (``validate_frames``): every problem is reported with its JSON
path, e.g. ``frames[3].targets.tip: unknown marker``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .. import _native
from ..spec.errors import index_path, key_path
from ..spec.schema import MAX_COORDINATE_M
from .design_setup import design_settings, optimizer_options
from .equilibrium import solve_pose
from .model_build import BuiltModel

FRAME_KEYS = ("frame", "targets")
MAX_FRAME = 2**31 - 1  # a 32-bit frame number: frame differences stay exact in a float
# The tracking problem has one variable per cable (never near SLSQP's dense limit of 200), and
# SLSQP's quasi-Newton steps need about half the equilibrium solves of MMA per frame.
DEFAULT_ALGORITHM = "slsqp"
# Each frame first searches tensions in [0, min(max_tension, GROWTH·τ_prev + MARGIN·max_tension)]:
# the optimiser works on variables normalised to their bounds, and a range fitted to the motion
# keeps its trial steps near the previous equilibrium (fewer, cheaper Newton solves). A tension
# that ends on this window, below its real limit, is solved again with the full range.
WINDOW_GROWTH = 1.5
WINDOW_MARGIN = 0.05
# SLSQP can end "converged" where a step it tried had no equilibrium: the optimiser hands it the
# last good point's gradient with a worse objective, and its line search gives up. Such an end
# is checked: a step of STATIONARY_STEP of the box along the projected gradient must not gain
# more than STATIONARY_GAIN of the objective, unless the yield constraint is within
# ACTIVE_CONSTRAINT of binding (it may hold the optimum off a zero gradient). A frame of the
# minimal finger had kept the previous frame's tension, 22 mm off, exit 0; MMA then finishes it.
STATIONARY_STEP = 0.01
STATIONARY_GAIN = 1e-3
ACTIVE_CONSTRAINT = -5e-3
# A frame's fit has at least this many evaluations, whatever options.max_iterations (a design
# stage's budget) says: a result designed at 10 iterations a stage had left its slack rest frame
# unconverged, its tension 5e-8 N still creeping to 0 (the Blender audit).
FRAME_ITERATIONS = 100


class TrackingInputError(ValueError):
    """Frames (or a result) that cannot be tracked; ``problems`` holds ``"<path>: <message>"``."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))

    def __str__(self) -> str:
        return "\n".join(self.problems)


class CancelLike(Protocol):
    def is_set(self) -> bool: ...


@dataclass
class FrameSolution:
    """The fitted equilibrium of one frame (lengths in m, tensions in N)."""

    frame: int
    tensions: dict[str, float]
    cable_lengths: dict[str, float]
    converged: bool
    error_max: float  # m, over the frame's listed markers
    iterations: int = 0  # equilibrium evaluations of the optimiser
    status: str = ""  # the optimiser's: converged | max_iterations | failed
    errors: dict[str, float] = field(default_factory=dict)  # per listed marker, m
    markers: dict[str, list[float]] = field(default_factory=dict)  # every marker's position
    max_stress_ratio: float = 0.0
    seconds: float = 0.0
    message: str = ""


@dataclass(frozen=True)
class Frame:
    frame: int
    targets: dict[str, np.ndarray]


def validate_frames(frames: object, markers: Collection[str], path: str = "frames") -> list[str]:
    """Problems with a FRAMES.json ``frames`` array, one ``"<path>: <message>"`` each."""
    if not isinstance(frames, list) or not frames:
        return [f"{path}: needs at least 1 frame"]
    problems: list[str] = []
    known = ", ".join(markers) if markers else "none"
    previous: int | None = None
    for i, entry in enumerate(frames):
        here = index_path(path, i)
        if not isinstance(entry, dict):
            problems.append(f"{here}: must be an object with frame and targets")
            continue
        for key in entry:
            if key not in FRAME_KEYS:
                problems.append(f"{key_path(here, key)}: unknown field (expected frame, targets)")
        number = entry.get("frame")
        if "frame" not in entry:
            problems.append(f"{here}.frame: missing")
        elif isinstance(number, bool) or not isinstance(number, int):
            problems.append(f"{here}.frame: must be an integer")
        elif abs(number) > MAX_FRAME:  # 10**400 had passed, and its time overflowed after the fits
            problems.append(f"{here}.frame: must be within ±{MAX_FRAME}")
        else:
            if previous is not None and number <= previous:
                problems.append(f"{here}.frame: must be greater than the previous frame ({previous})")
            previous = number
        if "targets" not in entry:
            problems.append(f"{here}.targets: missing (use {{}} for a frame without targets)")
            continue
        targets = entry["targets"]
        if not isinstance(targets, dict):
            problems.append(f"{here}.targets: must be an object of marker name -> [x, y, z]")
            continue
        for name, point in targets.items():
            where = key_path(f"{here}.targets", name)
            if name not in markers:
                problems.append(f"{where}: unknown marker (markers: {known})")
            elif not _is_point(point):
                problems.append(f"{where}: must be [x, y, z], three finite numbers (m)")
            elif max(abs(v) for v in point) > MAX_COORDINATE_M:  # as a spec's targets
                problems.append(f"{where}: must be within ±{MAX_COORDINATE_M:g} m of the origin")
    return problems


def parse_frames(frames: object, markers: Collection[str]) -> list[Frame]:
    problems = validate_frames(frames, markers)
    if problems:
        raise TrackingInputError(problems)
    assert isinstance(frames, list)
    return [Frame(int(f["frame"]), {n: np.asarray(p, float) for n, p in f["targets"].items()})
            for f in frames]


def _is_point(value: object) -> bool:
    return (isinstance(value, list | tuple) and len(value) == 3
            and all(isinstance(v, int | float) and not isinstance(v, bool) and _finite(v) for v in value))


def _finite(v: float) -> bool:
    """A float, or an int within double range (math.isfinite raises for a 400-digit int)."""
    return abs(v) < 1e308 if isinstance(v, int) else math.isfinite(v)


class FrameTracker:
    """Solves frames one after the other on a built model whose anchors are fixed.

    ``built.spec`` must give every cable ``anchor_box == [anchor, anchor]`` (bendit.tracking
    does this), so the design problem's only variables are the frame's tensions.
    """

    def __init__(self, built: BuiltModel, threads: int = 1, algorithm: str = DEFAULT_ALGORITHM,
                 warm_start: bool = True) -> None:
        self.built = built
        self.warm_start = warm_start
        self._scale: float | None = None  # the objective scale of the frame's first try (solve)
        self.settings = design_settings(built, optimize_stiffness=False)
        self.options = optimizer_options(built, "servo", max(1, threads))
        self.options.algorithm = algorithm
        self.options.max_iterations = max(self.options.max_iterations, FRAME_ITERATIONS)
        self.tensions: dict[str, float] | None = None
        self.state: Any | None = None  # previous frame's equilibrium
        self.previous: FrameSolution | None = None
        self.max_tension = np.array(self.settings.max_tension, float)

    def start_from(self, tensions: dict[str, float], state: Any | None) -> None:
        """Sets the warm start of the next frame (tensions, and an equilibrium or None)."""
        self.tensions = dict(tensions)
        self.state = state

    def start_near(self, frame: Frame, solve: bool = True) -> None:
        """Start from the spec pose whose targets are nearest to ``frame``'s: its tensions and,
        with ``solve``, its equilibrium (else the rest state)."""
        poses = self.built.spec["poses"]

        def distance(pose: dict[str, Any]) -> float:
            targets = pose.get("targets", {})
            shared = [n for n in frame.targets if n in targets]
            if not shared:
                return math.inf
            return float(sum(np.sum((frame.targets[n] - np.asarray(targets[n])) ** 2) for n in shared))

        pose = min(poses, key=distance)
        state = None
        if solve:
            solution = solve_pose(self.built, self.built.pose_params(pose))
            state = solution.state if solution.report.converged else None
        self.start_from(pose["tensions"], state)

    def solve(self, frame: Frame) -> FrameSolution:
        start = time.perf_counter()
        self._scale = None  # every try at this frame shares its first's objective scale
        if not self.warm_start:
            self.start_from({}, None)  # cold: no tension, the rest state
        elif self.tensions is None:
            self.start_near(frame)
        assert self.tensions is not None
        tensions = self.tensions
        window = np.minimum(self.max_tension, WINDOW_GROWTH * self._vector(tensions)
                            + WINDOW_MARGIN * self.max_tension)
        result = self._optimise(frame, tensions, self.state, window)
        iterations = int(result.iterations)
        if _usable(result) and np.any(_on_window(result, window, self.max_tension)):
            # A tension ended on the window, below its real limit: widen, start from there.
            result = self._optimise(frame, self._tensions_of(result), result.best.states[0],
                                    self.max_tension)
            iterations += int(result.iterations)
        if not _usable(result) and self.state is not None:
            result = self._optimise(frame, tensions, None, self.max_tension)  # cold, from rest
            iterations += int(result.iterations)
        if _converged(result) and not _stationary(result):
            result, used = self._finished_by_mma(frame, result)
            iterations += used
        if self.warm_start and not _converged(result):
            # From the nearest spec pose instead: a frame that went slack (a pinned wire free to
            # spin) had been every later frame's start, and none of them converged.
            self.start_near(frame)
            assert self.tensions is not None
            retry = self._optimise(frame, self.tensions, self.state, self.max_tension)
            iterations += int(retry.iterations)
            result = retry if _converged(retry) or not _usable(result) else result
        if _usable(result) and not _converged(result):
            # SLSQP's own failures (NLopt's "more than iter SQP iterations" on a slack pinned wire).
            result, used = self._finished_by_mma(frame, result)
            iterations += used
        solution = self._solution(frame, result)
        solution.iterations = iterations
        solution.seconds = time.perf_counter() - start
        if _converged(result):  # only a converged frame starts the next one
            self.start_from(solution.tensions, result.best.states[0])
        self.previous = solution
        return solution

    def _finished_by_mma(self, frame: Frame, result: Any) -> tuple[Any, int]:
        """MMA from ``result``'s point over the full range: its result where it converges and
        ends no worse, else ``result``; and MMA's evaluations."""
        finished = self._optimise(frame, self._tensions_of(result), result.best.states[0],
                                  self.max_tension, "mma")
        better = _converged(finished) and (not _converged(result)
                                           or finished.best.objective <= result.best.objective)
        return (finished if better else result), int(finished.iterations)

    def _vector(self, tensions: dict[str, float]) -> np.ndarray:
        return np.array([float(tensions.get(c, 0.0)) for c in self.built.cable_names])

    def _tensions_of(self, result: Any) -> dict[str, float]:
        return dict(zip(self.built.cable_names, map(float, result.best.params[0].tensions), strict=True))

    def _optimise(self, frame: Frame, tensions: dict[str, float], state: Any | None,
                  upper: np.ndarray, algorithm: str | None = None) -> Any:
        built = self.built
        pose = _native.DesignPose()
        pose.base = built.pose_params({}, tensions)
        names = list(frame.targets)
        built.set_markers(pose, names)
        pose.targets = np.array([frame.targets[n] for n in names], float).reshape(-1, 3)
        self.settings.max_tension = upper  # DesignProblem keeps its own copy of the settings
        problem = _native.DesignProblem(built.model, [pose], self.settings)
        if state is not None:
            problem.set_warm_states([state])
        # A problem scales its objective by its first evaluation: tries from different starts
        # only compare on one scale (a frame after a slack one had kept SLSQP's 4.5 mm over
        # MMA's 2.0 mm, whose own scale read 130 times larger).
        if self._scale is not None:
            problem.objective_scale = self._scale
        default = self.options.algorithm
        self.options.algorithm = algorithm or default
        try:
            result = _native.optimize_design(problem, problem.initial_point(), self.options, None)
        finally:
            self.options.algorithm = default
        if self._scale is None and _usable(result):
            self._scale = problem.objective_scale
        return result

    def _solution(self, frame: Frame, result: Any) -> FrameSolution:
        built = self.built
        cables = built.cable_names
        if not _usable(result):
            # No equilibrium at all: repeat the previous frame, flagged.
            before = self.previous
            tensions = dict(before.tensions) if before else dict(self.tensions or {})
            lengths = dict(before.cable_lengths) if before else self._rest_lengths(tensions)
            return FrameSolution(frame=frame.frame, tensions=tensions, cable_lengths=lengths,
                                 converged=False, error_max=math.inf, iterations=result.iterations,
                                 status="failed", message=result.message or "equilibrium failed")
        best = result.best
        state, params = best.states[0], best.params[0]
        positions = state.positions(built.model.num_nodes)
        lengths = _native.cable_lengths(built.model, state, params)
        errors = {n: float(np.linalg.norm(built.marker_position(positions, n) - t))
                  for n, t in frame.targets.items()}
        return FrameSolution(
            frame=frame.frame,
            tensions=dict(zip(cables, map(float, params.tensions), strict=True)),
            cable_lengths=dict(zip(cables, map(float, lengths), strict=True)),
            converged=result.status == "converged" and bool(result.feasible),
            error_max=max(errors.values(), default=0.0),
            iterations=int(result.iterations),
            status=result.status,
            errors=errors,
            markers={n: built.marker_position(positions, n).tolist() for n in built.marker_nodes},
            max_stress_ratio=float(np.max(best.max_stress_ratio, initial=0.0)),
            message=result.message,
        )

    def _rest_lengths(self, tensions: dict[str, float]) -> dict[str, float]:
        built = self.built
        params = built.pose_params({}, tensions)
        lengths = _native.cable_lengths(built.model, built.model.rest_state(), params)
        return dict(zip(built.cable_names, map(float, lengths), strict=True))


def _usable(result: Any) -> bool:
    """The optimiser returned an equilibrium with finite tensions."""
    if not result.z.size or not result.best.params:
        return False
    return bool(np.all(np.isfinite(result.best.params[0].tensions)))


def _converged(result: Any) -> bool:
    return _usable(result) and result.status == "converged" and bool(result.feasible)


def _stationary(result: Any) -> bool:
    """No first-order gain left inside the box (variables normalised to [0, 1]) at the result,
    or the yield constraint close to binding (see STATIONARY_STEP)."""
    best = result.best
    constraints = np.asarray(best.constraints, float)
    if constraints.size and constraints.max() > ACTIVE_CONSTRAINT:
        return True
    z, gradient = np.asarray(result.z, float), np.asarray(best.objective_gradient, float)
    room = np.where(gradient < 0, 1.0 - z, z)  # to the bound the descent heads for
    gain = float(np.sum(np.abs(gradient) * np.clip(room, 0.0, STATIONARY_STEP)))
    return gain <= STATIONARY_GAIN * abs(float(best.objective))


def _on_window(result: Any, window: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """Cables whose tension sits on a window bound that is below the cable's real limit."""
    tensions = np.asarray(result.best.params[0].tensions, float)
    return (tensions >= window * (1 - 1e-6)) & (window < limit)


def track(tracker: FrameTracker, frames: Sequence[Frame],
          progress: Callable[[int, int], None] | None = None,
          cancel: CancelLike | None = None) -> list[FrameSolution]:
    """Solves ``frames`` in order; stops early (returning the frames done) when cancelled."""
    solutions: list[FrameSolution] = []
    for k, frame in enumerate(frames):
        if cancel is not None and cancel.is_set():
            break
        solutions.append(tracker.solve(frame))
        if progress is not None:
            progress(k + 1, len(frames))
    return solutions
