"""Template stages on a built model: the shared shape optimisation and Stage 2 (method.md §4).

Stage 2 places one generic template T_G per slot of the Stage-1 regions and optimises its
(w, h1, h2, θ) with tensions and anchors, each slot starting from the generic sample that
behaves most like Stage 1's softened wire there (generic_start.py). Stage 3 is in
fabricable_stage.py.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _native
from ..fabrication.geometry import arc_lengths
from .design_setup import design_poses, design_settings, optimizer_options
from .generic_start import generic_starts
from .model_build import BuiltModel, build_model
from .regions import Region
from .rest_shape import Slot, TemplatedShape
from .stages import StageOutcome, _run_native

if TYPE_CHECKING:
    from ..templates.database import Database

GENERIC = "TG"
CLEARANCE = 1.0  # original nodes kept at least this many d_min from a template's ends
THETA = (-np.pi, np.pi)
# The offset stays this fraction of l away from its bounds: at w = 0 (or l - 2b) a straight of
# the template vanishes, and the rod would get zero-length edges.
OFFSET_MARGIN = 0.05
MMA_SHARE = 0.1  # of a template stage's budget run on MMA before SLSQP (algorithm by_stage)
SLSQP_MAX_VARIABLES = 200  # native/design/optimizer.cpp refuses SLSQP above


def offset_inside(bounds: tuple[float, float], length: float) -> tuple[float, float]:
    lo, hi = bounds
    return min(lo + OFFSET_MARGIN * length, hi), max(hi - OFFSET_MARGIN * length, lo)


@dataclass
class SlotResult:
    rod: str
    s_start: float  # arc-length fractions of the rod before templates (where the slot was put)
    s_end: float
    template: str
    values: dict[str, float]  # including "theta"
    score: float | None = None
    alternatives: list[dict[str, Any]] | None = None
    rest_span: tuple[float, float] | None = None  # the same span as fractions of the final rest shape
    scale: float = 1.0  # chord / l: the template's size as placed on a curved stretch
    pinned: bool = False  # its type forced by options.template_pins


@dataclass
class ShapeOutcome:
    stage: StageOutcome
    built: BuiltModel
    shape: TemplatedShape | None  # None: no optimised shape (generic_without_optimising, a stored result)
    slots: list[SlotResult]


def template_machine(spec: dict[str, Any]) -> dict[str, Any]:
    """The machine settings as the template library reads them (with the wire radius)."""
    return {**spec["machine"], "wire_radius": spec["material"]["radius"]}


def slot_starts(built: BuiltModel, regions: list[Region]) -> list[tuple[int, float]]:
    """(rod index, arc-length start) of every template slot of the regions."""
    length = built.spec["machine"]["template_length"]
    starts = []
    for region in regions:
        rod = built.rod_index(region.rod)
        starts += [(rod, region.s_start * built.rod_length(rod) + k * length) for k in range(region.templates)]
    return starts


def templated_model(built0: BuiltModel, slots: list[Slot],
                    initial: np.ndarray) -> tuple[BuiltModel, TemplatedShape]:
    """The model with the slots' templates at ``initial``, and the shape that places them."""
    spec = built0.spec
    segment = min(r["segment_length"] for r in spec["rods"])
    clearance = CLEARANCE * spec["machine"]["d_min"]
    shape = TemplatedShape(built0.rod_points, slots, segment, initial, clearance=clearance)
    return shaped_model(spec, shape, shape.rods(initial)), shape


def shaped_model(spec: dict[str, Any], shape: TemplatedShape, polylines: list[np.ndarray]) -> BuiltModel:
    """The model of a templated wire: the spec's markers, supports and cable points placed by
    the shape (``locate``; markers inside a template on its chord)."""
    return build_model(spec, polylines=polylines, locate=shape.locate, chord=shape.chord)


def _shape_problem(built0: BuiltModel, slots: list[Slot], initial: np.ndarray,
                   tensions: list[dict[str, float]] | None,
                   anchors: dict[str, list[float]] | None) -> tuple[Any, BuiltModel, TemplatedShape]:
    """The design problem over the slots' parameters (with tensions and anchors), from ``initial``."""
    built, shape = templated_model(built0, slots, initial)
    settings = design_settings(built, False)
    bounds = [b for s in slots for b in s.bounds]
    settings.shape_lo = np.array([b[0] for b in bounds])
    settings.shape_hi = np.array([b[1] for b in bounds])
    settings.shape_initial = np.clip(initial, settings.shape_lo, settings.shape_hi)
    settings.shape_rods = shape.rods
    settings.shape_jacobian = shape.jacobian
    return _native.DesignProblem(built.model, design_poses(built, tensions, anchors), settings), built, shape


def start_evaluation(built0: BuiltModel, slots: list[Slot], initial: np.ndarray,
                     tensions: list[dict[str, float]] | None, anchors: dict[str, list[float]] | None,
                     threads: int) -> tuple[float, float]:
    """The design objective (unnormalised) and the worst marker error of the templated wire at
    ``initial`` with these tensions and anchors; both inf where an equilibrium fails or the
    model cannot hold the shape (a template vertex on a kept node: a zero-length edge)."""
    try:
        built, _ = templated_model(built0, slots, initial)
    except ValueError:
        return float("inf"), float("inf")
    poses = design_poses(built, tensions, anchors)
    problem = _native.DesignProblem(built.model, poses, design_settings(built, False, probe=True))
    problem.objective_scale = 1.0
    evaluation = problem.evaluate(problem.initial_point(), threads)
    if not evaluation.ok:
        return float("inf"), float("inf")
    return float(evaluation.objective), float(np.max(evaluation.error_max, initial=0.0))


def run_shape(built0: BuiltModel, name: str, slots: list[Slot], initial: np.ndarray,
               tensions: list[dict[str, float]] | None, anchors: dict[str, list[float]] | None,
               threads: int, progress: Callable | None, cancel: threading.Event | None,
               max_iterations: int | None = None) -> tuple[StageOutcome, BuiltModel, TemplatedShape, np.ndarray]:
    start = time.perf_counter()
    spec = built0.spec
    problem, built, shape = _shape_problem(built0, slots, initial, tensions, anchors)
    options = optimizer_options(built, name, threads)
    if max_iterations is not None:
        options.max_iterations = max(1, max_iterations)
    result, used, algorithm, message = _two_legs(problem, options, built.spec["options"]["algorithm"], progress,
                                                 cancel)
    if not result.z.size:
        raise RuntimeError(f"stage {name}: {result.message or 'equilibrium failed'}")
    values = np.asarray(problem.shape_values(result.z))
    final = shaped_model(spec, shape, shape.rods(values))
    params = result.best.params
    out = StageOutcome(
        name=name, status=result.status, seconds=time.perf_counter() - start,
        iterations=used, evaluation=result.best,
        tensions=[dict(zip(built.cable_names, map(float, p.tensions), strict=True)) for p in params],
        anchors={c: list(map(float, params[0].anchors[i])) for i, c in enumerate(built.cable_names)},
        regions=[], labelled={}, message=message, algorithm=algorithm)
    return out, final, shape, values


def _two_legs(problem: Any, options: Any, algorithm: str, progress: Callable | None,
              cancel: threading.Event | None) -> tuple[Any, int, str, str]:
    """The stage's run: its result, evaluations, the algorithms that ran and why it stopped. ``by_stage`` runs
    MMA for MMA_SHARE of the budget, then SLSQP from its best point for the rest (MMA throughout
    above SLSQP's 200 variables). SLSQP's quasi-Newton steps converge in a fraction of MMA's
    evaluations (the finger's generic stage: 116 against 500, still improving), but from a flat
    start its first steps can leave for another basin (2.5 mm from a known answer that MMA, and
    SLSQP after 30 MMA steps, reach: tests/test_generic_stage_known_answer.py). Where SLSQP fails
    on its own, MMA finishes the budget from SLSQP's best point."""
    if algorithm != "by_stage" or problem.num_variables > SLSQP_MAX_VARIABLES:
        first = _run_native(problem, problem.initial_point(), options, progress, cancel)
        return first, first.iterations, first.algorithm, first.message
    total = options.max_iterations
    options.algorithm, options.max_iterations = "mma", max(1, round(MMA_SHARE * total))
    first = _run_native(problem, problem.initial_point(), options, progress, cancel)
    left = total - first.iterations
    if first.status in ("cancelled", "failed") or not first.z.size or left < 1:
        return first, first.iterations, first.algorithm, first.message
    problem.set_warm_states(list(first.best.states))
    options.algorithm, options.max_iterations = "slsqp", left
    second = _run_native(problem, first.z, options, progress, cancel, done=first.iterations)
    if not second.z.size:
        return first, first.iterations, first.algorithm, first.message
    used, algorithm = first.iterations + second.iterations, f"{first.algorithm}, then {second.algorithm}"
    if second.status != "failed" or total - used < 1:
        return second, used, algorithm, second.message
    # NLopt's SLSQP can give up on its own ("bug: more than iter SQP iterations") at a good point:
    # MMA goes on from it, where the stage, and the design, had ended "failed" (design audit).
    problem.set_warm_states(list(second.best.states))
    options.algorithm, options.max_iterations = "mma", total - used
    third = _run_native(problem, second.z, options, progress, cancel, done=used)
    if not third.z.size:
        return second, used, algorithm, second.message
    why = f"SLSQP stopped ({second.message}); MMA went on from its best point"
    return third, used + third.iterations, f"{algorithm}, then {third.algorithm}", (
        f"{why}: {third.message}" if third.message else why)


def slot_result(built: BuiltModel, shape: TemplatedShape, i: int, values: np.ndarray) -> SlotResult:
    slot = shape.slots[i]
    total = shape.arc[slot.rod][-1]
    first, last = shape.slot_nodes(i)
    pts = np.asarray(built.rod_points[slot.rod], float)
    arc = arc_lengths(pts)
    return SlotResult(rod=built.rod_names[slot.rod], s_start=slot.a / total,
                      s_end=min(1.0, (slot.a + slot.length) / total), template=slot.template,
                      values=shape.values_of(i, values),
                      rest_span=(float(arc[first] / arc[-1]), float(arc[last] / arc[-1])),
                      scale=shape.scale(i))


def _generic_start(built0: BuiltModel, regions: list[Region], stiffness: list[np.ndarray] | None,
                   database: Database,
                   tensions: list[dict[str, float]] | None, anchors: dict[str, list[float]] | None,
                   threads: int) -> tuple[list[Slot], np.ndarray]:
    """One T_G slot per template of the regions and their start: with Stage 1's ``stiffness``,
    per slot the generic sample closest to it (generic_start.py), else the straight T_G."""
    from ..templates import get_template, load_database

    tg = get_template(GENERIC)
    machine = template_machine(built0.spec)
    length = machine["template_length"]
    names = [*tg.param_names, "theta"]
    box = {**tg.bounds(machine), "theta": THETA}
    box["w"] = offset_inside(box["w"], length)
    starts = slot_starts(built0, regions)
    if stiffness is not None:
        db = database if database is not None else load_database(built0.spec["material"], machine)
        candidates = generic_starts(built0, stiffness, starts, db)
    else:
        candidates = [[] for _ in starts]
    slots = [Slot(rod=rod, a=a, length=length, template=GENERIC, vertices=tg.vertices, names=names,
                  bounds=[box[n] for n in names]) for rod, a in starts]

    def vector(chosen: list[dict[str, float]]) -> np.ndarray:
        return np.array([min(max({**v, "theta": 0.0}[n], box[n][0]), box[n][1]) for v in chosen for n in names])

    chosen = [c[0] if c else tg.initial_values(machine) for c in candidates]
    for i, tied in enumerate(candidates):  # tied samples: the one that does best in the wire
        if len(tied) > 1:
            cost = [start_evaluation(built0, slots, vector([*chosen[:i], c, *chosen[i + 1:]]), tensions, anchors,
                                     threads)[0] for c in tied]
            chosen[i] = tied[int(np.argmin(cost))]
    return slots, vector(chosen)


def run_generic(built0: BuiltModel, regions: list[Region], tensions: list[dict[str, float]] | None,
                threads: int, progress: Callable | None = None,
                cancel: threading.Event | None = None, stiffness: list[np.ndarray] | None = None,
                database: Database | None = None, anchors: dict[str, list[float]] | None = None) -> ShapeOutcome:
    """``stiffness``: Stage 1's per-pose edge stiffness; with it each slot starts from the generic
    sample that behaves most like it (generic_start.py), else from the straight T_G. Where the
    samples' wire has no equilibrium under the tensions (a soft start buckling), it starts from
    the straight T_G, the input wire."""
    slots, initial = _generic_start(built0, regions, stiffness, database, tensions, anchors, threads)
    try:
        stage, built, shape, values = run_shape(built0, "generic", slots, initial, tensions, anchors, threads,
                                                progress, cancel)
    except RuntimeError:
        if stiffness is None or (cancel is not None and cancel.is_set()):
            raise
        return run_generic(built0, regions, tensions, threads, progress, cancel, None, database, anchors)
    return ShapeOutcome(stage, built, shape,
                        [slot_result(built, shape, i, values) for i in range(len(slots))])


def generic_without_optimising(built0: BuiltModel, regions: list[Region], stage1: StageOutcome,
                               stiffness: list[np.ndarray], threads: int,
                               database: Database | None = None) -> ShapeOutcome:
    """Stage 3's input when the generic stage is skipped (the paper's "stages 1 + 3"): per slot
    the generic sample that matches Stage 1's softened wire (generic_start.py), θ = 0, with
    Stage 1's tensions and anchors."""
    slots, initial = _generic_start(built0, regions, stiffness, database, stage1.tensions, stage1.anchors,
                                    threads)
    out, k = [], 0
    for slot in slots:
        total = built0.rod_length(slot.rod)
        values = dict(zip(slot.names, map(float, initial[k:k + len(slot.names)]), strict=True))
        k += len(slot.names)
        out.append(SlotResult(rod=built0.rod_names[slot.rod], s_start=slot.a / total,
                              s_end=min(1.0, (slot.a + slot.length) / total), template=GENERIC, values=values))
    return ShapeOutcome(stage1, built0, None, out)
