"""Stages 2 (generic templates) and 3 (fabricable templates) on a built model (method.md §4–5).

Stage 2 places one generic template T_G per slot of the Stage-1 regions and optimises its
(w, h1, h2, θ) with tensions and anchors. Stage 3 retrieves, per slot, the L best fabricable
matches from the similarity database (or the type the spec pins), then refines their tunable
parameters (fixed ones, w and θ held) inside fabricable bounds, starting from the generic
stage's tensions and anchors (the retrieved shape behaves like the generic one).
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
from .model_build import BuiltModel, build_model
from .regions import Region
from .rest_shape import Slot, TemplatedShape
from .stages import StageOutcome, _run_native, run_stage

GENERIC = "TG"
ALTERNATIVES = 6  # L of method.md §5
CLEARANCE = 1.0  # original nodes kept at least this many d_min from a template's ends
CANDIDATES = 40  # retrieved before dropping instances that fail their own check
THETA = (-np.pi, np.pi)
# The offset stays this fraction of l away from its bounds: at w = 0 (or l - 2b) a straight of
# the template vanishes, and the rod would get zero-length edges.
OFFSET_MARGIN = 0.05


def _offset_inside(bounds: tuple[float, float], length: float) -> tuple[float, float]:
    lo, hi = bounds
    return min(lo + OFFSET_MARGIN * length, hi), max(hi - OFFSET_MARGIN * length, lo)


@dataclass
class SlotResult:
    rod: str
    s_start: float
    s_end: float
    template: str
    values: dict[str, float]  # including "theta"
    score: float | None = None
    alternatives: list[dict[str, Any]] | None = None


@dataclass
class ShapeOutcome:
    stage: StageOutcome
    built: BuiltModel
    shape: TemplatedShape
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
        total = float(np.linalg.norm(np.diff(built.rod_points[rod], axis=0), axis=1).sum())
        starts += [(rod, region.s_start * total + k * length) for k in range(region.templates)]
    return starts


def _run_shape(built0: BuiltModel, name: str, slots: list[Slot], initial: np.ndarray,
               tensions: list[dict[str, float]] | None, anchors: dict[str, list[float]] | None,
               threads: int, progress: Callable | None,
               cancel: threading.Event | None) -> tuple[StageOutcome, BuiltModel, TemplatedShape, np.ndarray]:
    start = time.perf_counter()
    spec = built0.spec
    segment = min(r["segment_length"] for r in spec["rods"])
    clearance = CLEARANCE * spec["machine"]["d_min"]
    shape = TemplatedShape(built0.rod_points, slots, segment, initial, clearance=clearance)
    built = build_model(spec, polylines=shape.rods(initial), locate=shape.locate)
    settings = design_settings(built, False)
    bounds = [b for s in slots for b in s.bounds]
    settings.shape_lo = np.array([b[0] for b in bounds])
    settings.shape_hi = np.array([b[1] for b in bounds])
    settings.shape_initial = np.clip(initial, settings.shape_lo, settings.shape_hi)
    settings.shape_rods = shape.rods
    settings.shape_jacobian = shape.jacobian
    problem = _native.DesignProblem(built.model, design_poses(built, tensions, anchors), settings)
    result = _run_native(problem, problem.initial_point(), optimizer_options(built, name, threads),
                         progress, cancel)
    if not result.z.size:
        raise RuntimeError(f"stage {name}: {result.message or 'equilibrium failed'}")
    values = np.asarray(problem.shape_values(result.z))
    final = build_model(spec, polylines=shape.rods(values), locate=shape.locate)
    params = result.best.params
    out = StageOutcome(
        name=name, status=result.status, seconds=time.perf_counter() - start,
        iterations=result.iterations, evaluation=result.best,
        tensions=[dict(zip(built.cable_names, map(float, p.tensions), strict=True)) for p in params],
        anchors={c: list(map(float, params[0].anchors[i])) for i, c in enumerate(built.cable_names)},
        regions=[], labelled={}, message=result.message)
    return out, final, shape, values


def _slot_result(built: BuiltModel, shape: TemplatedShape, i: int, values: np.ndarray) -> SlotResult:
    slot = shape.slots[i]
    total = shape.arc[slot.rod][-1]
    return SlotResult(rod=built.rod_names[slot.rod], s_start=slot.a / total,
                      s_end=min(1.0, (slot.a + slot.length) / total), template=slot.template,
                      values=shape.values_of(i, values))


def run_generic(built0: BuiltModel, regions: list[Region], tensions: list[dict[str, float]] | None,
                threads: int, progress: Callable | None = None,
                cancel: threading.Event | None = None) -> ShapeOutcome:
    from ..templates import get_template

    tg = get_template(GENERIC)
    machine = template_machine(built0.spec)
    length = machine["template_length"]
    names = [*tg.param_names, "theta"]
    box = {**tg.bounds(machine), "theta": THETA}
    box["w"] = _offset_inside(box["w"], length)
    start_values = {**tg.initial_values(machine), "theta": 0.0}
    slots = [Slot(rod=rod, a=a, length=length, template=GENERIC, vertices=tg.vertices, names=names,
                  bounds=[box[n] for n in names]) for rod, a in slot_starts(built0, regions)]
    initial = np.array([start_values[n] for _ in slots for n in names])
    stage, built, shape, values = _run_shape(built0, "generic", slots, initial, tensions, None, threads,
                                             progress, cancel)
    return ShapeOutcome(stage, built, shape,
                        [_slot_result(built, shape, i, values) for i in range(len(slots))])


def _pinned(spec: dict[str, Any], rod: str, slot_index: int) -> str | None:
    for pin in spec["options"].get("template_pins", []):
        if pin["rod"] == rod and pin["slot"] == slot_index:
            return pin["type"]
    return None


def run_fabricable(built0: BuiltModel, generic: ShapeOutcome, threads: int, progress: Callable | None = None,
                   cancel: threading.Event | None = None, database: Any = None) -> ShapeOutcome:
    from ..templates import best_matches, get_template, load_database

    spec = built0.spec
    machine = template_machine(spec)
    length = machine["template_length"]
    db = database if database is not None else load_database(spec["material"], machine)
    slots, initial, chosen = [], [], []
    per_rod: dict[str, int] = {}
    for g in generic.slots:
        index = per_rod.get(g.rod, 0)
        per_rod[g.rod] = index + 1
        generic_values = {k: v for k, v in g.values.items() if k != "theta"}
        candidates = best_matches(db, generic_values, L=CANDIDATES)
        pinned = _pinned(spec, g.rod, index)
        # The best matches whose own instances pass the fabricability check (the refinement box
        # is built around the pick); a pinned type takes its best such instance, if any.
        usable = [m for m in candidates if get_template(m.type).check(dict(m.values), machine) == []]
        matches = (usable or candidates)[:ALTERNATIVES]
        if pinned:
            usable = [m for m in usable if m.type == pinned]
        pick = usable[0] if usable else (None if pinned else matches[0])
        template = get_template(pinned or pick.type)
        values = dict(pick.values) if pick else template.initial_values(machine)
        theta = g.values["theta"] + (pick.theta if pick else 0.0)
        tunable = template.tunable_names
        bounds = template.tunable_bounds(machine, values)
        if "w" in values and "w" not in tunable:
            lo, hi = _offset_inside(template.bounds(machine)["w"], length)
            inside = {**values, "w": min(max(values["w"], lo), hi)}
            if template.check(inside, machine) == []:  # keep the instance fabricable
                values = inside
        held = {k: v for k, v in values.items() if k not in tunable}
        held["theta"] = float(np.arctan2(np.sin(theta), np.cos(theta)))
        rod = built0.rod_index(g.rod)
        total = float(np.linalg.norm(np.diff(built0.rod_points[rod], axis=0), axis=1).sum())
        slots.append(Slot(rod=rod, a=g.s_start * total, length=length, template=template.name,
                          vertices=template.simulation_polyline, names=list(tunable), held=held,
                          bounds=[bounds[n] for n in tunable]))
        initial += [values[n] for n in tunable]
        chosen.append((pick, matches))
    initial_shape = np.array(initial, float)
    stage, built, shape, values = _run_shape(built0, "fabricable", slots, initial_shape,
                                             generic.stage.tensions, generic.stage.anchors,
                                             threads, progress, cancel)
    values, stage, built = _fabricable_fallback(built0, shape, values, initial_shape, stage, built,
                                                threads, progress, cancel)
    results = []
    for i, (pick, matches) in enumerate(chosen):
        r = _slot_result(built, shape, i, values)
        r.score = float(pick.score) if pick else None
        r.alternatives = [{"type": m.type, "params": dict(m.values), "theta": float(m.theta),
                           "score": float(m.score)} for m in matches]
        results.append(r)
    return ShapeOutcome(stage, built, shape, results)


def _fabricable_fallback(built0: BuiltModel, shape: TemplatedShape, values: np.ndarray,
                         initial: np.ndarray, stage: StageOutcome, built: BuiltModel, threads: int,
                         progress: Callable | None, cancel: threading.Event | None,
                         ) -> tuple[np.ndarray, StageOutcome, BuiltModel]:
    """The refinement box is fabricable only approximately: a template whose refined values fail
    its check goes back to its retrieved (fabricable) instance, and the tensions and anchors are
    optimised again for that shape."""
    from ..templates import get_template

    machine = template_machine(built0.spec)
    failing = [i for i, slot in enumerate(shape.slots)
               if get_template(slot.template).check(
                   {k: v for k, v in shape.values_of(i, values).items() if k != "theta"}, machine)]
    if not failing:
        return values, stage, built
    values = values.copy()
    for i in failing:
        values[shape.offsets[i]:shape.offsets[i + 1]] = initial[shape.offsets[i]:shape.offsets[i + 1]]
    built = build_model(built0.spec, polylines=shape.rods(values), locate=shape.locate)
    redo = run_stage(built, "fabricable", tensions=stage.tensions, anchors=stage.anchors,
                     threads=threads, progress=progress, cancel=cancel)
    redo.seconds += stage.seconds
    redo.iterations += stage.iterations
    redo.message = (f"{len(failing)} refined template(s) failed their check and were reset to their "
                    "retrieved instance; tensions and anchors re-optimised")
    return values, redo, built
