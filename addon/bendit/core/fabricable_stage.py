"""Stage 3, fabricable templates (method.md §5), on a built model after the generic stage.

Per slot, the candidates are the database's best matches for the generic template whose own
instance passes its fabricability check (only the pinned type, if the spec pins the slot),
with ``junctions``, those that can meet the slot's junction bends first (template_ends.py; the
others after the straight T0; the search goes down the scores until one can), then in series
those with strict ends; without, the junctions are left to the repairs (fabricable_tries tries that
first). The picks' tunable parameters are refined
(fixed ones, w and θ held) inside boxes that keep what the pick had, from the generic stage's
tensions and anchors (the retrieved shape behaves like the generic one).

Three repairs keep the result buildable and its reported errors true:
- a pick whose equilibrium fails (a soft coil buckling under a cable's pull along the wire,
  say) is found before refining by probing each slot alone in the wire, and gives way to the
  slot's next candidate; of picks that hold alone but fail together, one steps on if that
  lets the rest hold, else all do; where that does not help, the first picks are refined
  from slack cables; picks that hold but whose wire starts far off the generic one are
  rescued slot by slot from their next candidates (_rescue_start);
  with ``in_wire`` (options.template_choice "wire"), the picks are then swept over every type
  by their wire's start objective (wire_choice.py);
- a refined template that loses what its pick had returns to its retrieved instance;
- bends closer than d_min across a template's ends are straightened out, joined into one or
  pushed d_min apart (close_bends).
After either of the last two, tensions and anchors are optimised again for the final shape.
"""
from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _native
from .design_setup import DESIGN_ITERATIONS, DESIGN_LOAD_STEPS, DESIGN_TOLERANCE, design_poses
from .equilibrium import NEWTON
from .model_build import BuiltModel
from .rest_shape import SHARED_END, Slot, TemplatedShape, chord_scale, placed_limits
from .stages import StageOutcome, run_stage
from .template_ends import end_problems, junction_angles
from .template_stages import (
    CLEARANCE,
    ShapeOutcome,
    SlotResult,
    offset_inside,
    run_shape,
    shaped_model,
    slot_result,
    start_evaluation,
    template_machine,
    templated_model,
)
from .wire_choice import best_of_each_type, buildable_end, sweep

if TYPE_CHECKING:
    from ..templates.database import Database
    from ..templates.definition import TemplateDef
    from ..templates.retrieval import Match

ALTERNATIVES = 6  # L of method.md §5
CANDIDATES = 40  # matches checked at a time (in score order) for one that can meet the junctions
PROBE_ROUNDS = 3  # start-failure repairs before giving up
REPAIR_SHARE = 0.25  # of a stage's iterations kept for re-optimising tensions after a repair
REPAIR_ITERATIONS = 60  # at most
START_LOST = 4.0  # picks whose wire starts this many times the generic error off are rescued


def _repair_reserve(budget: int) -> int:
    return min(REPAIR_ITERATIONS, int(REPAIR_SHARE * budget))


@dataclass
class _Choice:
    generic: SlotResult
    matches: list[Any]  # the L alternatives reported
    candidates: list[Any]  # fabricable instances to try, best first (None: the straight T0)
    pinned: str | None
    in_series: bool  # another template starts or ends where this one does
    machine: dict[str, Any]  # the limits its instances are checked against (slot_machine)
    junctions: tuple[float, float]  # the wire's bend angles at its start and end (template_ends)
    index: int = 0  # into candidates; past the end: T0

    @property
    def pick(self) -> Any:
        return self.candidates[self.index] if self.index < len(self.candidates) else None


def _pinned(spec: dict[str, Any], rod: str, slot_index: int) -> str | None:
    for pin in spec["options"].get("template_pins", []):
        if pin["rod"] == rod and pin["slot"] == slot_index:
            return pin["type"]
    return None


def unmatched_pins(spec: dict[str, Any], slots: list[SlotResult]) -> list[str]:
    """A note per template pin whose rod has no such slot (Stage 1 put fewer templates there)."""
    counts: dict[str, int] = {}
    for slot in slots:
        counts[slot.rod] = counts.get(slot.rod, 0) + 1
    return [f"options.template_pins[{i}]: rod '{pin['rod']}' has {counts.get(pin['rod'], 0)} template slot(s), "
            f"so slot {pin['slot']} was not pinned to {pin['type']}"
            for i, pin in enumerate(spec["options"].get("template_pins", []))
            if pin["slot"] >= counts.get(pin["rod"], 0)]


def slot_machine(built0: BuiltModel, slot: SlotResult) -> dict[str, Any]:
    """The machine limits a template in this slot must meet before it is placed: the slot's
    template is scaled by chord / l where the wire is curved (rest_shape), so its lengths are
    checked against the limits divided by that factor, and the placed shape meets the real ones."""
    machine = template_machine(built0.spec)
    rod = built0.rod_index(slot.rod)
    a = slot.s_start * built0.rod_length(rod)
    return placed_limits(machine, chord_scale(built0.rod_points[rod], a, machine["template_length"]))


def _choices(built0: BuiltModel, generic: ShapeOutcome, db: Database, junctions: bool) -> list[_Choice]:
    from ..templates import best_matches

    spec = built0.spec
    ordered = sorted(generic.slots, key=lambda g: (built0.rod_index(g.rod), g.s_start))
    spans = [(built0.rod_index(g.rod), g.s_start * built0.rod_length(built0.rod_index(g.rod))) for g in ordered]
    if junctions:
        angles = junction_angles(built0, spans, spec["machine"]["template_length"],
                                 CLEARANCE * spec["machine"]["d_min"])
    else:  # as if the wire went on straight: no junction turns a candidate away
        angles = [(0.0, 0.0)] * len(spans)
    out, per_rod = [], {}
    for g, junction in zip(ordered, angles, strict=True):
        machine = slot_machine(built0, g)
        index = per_rod.get(g.rod, 0)
        per_rod[g.rod] = index + 1
        shared = SHARED_END * spec["machine"]["template_length"] / built0.rod_length(built0.rod_index(g.rod))
        series = any(h is not g and h.rod == g.rod
                     and min(abs(h.s_end - g.s_start), abs(h.s_start - g.s_end)) <= shared for h in generic.slots)
        pinned = _pinned(spec, g.rod, index)
        found = best_matches(db, {k: v for k, v in g.values.items() if k != "theta"}, L=len(db.fabricable))
        usable, keys = _usable(found, machine, junction, series, pinned)
        matches = (usable or found)[:ALTERNATIVES]  # reported in score order
        # Buildable at the junctions first, then (in series) strict ends; score order within.
        ranked = sorted(zip(keys, usable, strict=True), key=lambda km: km[0])
        if pinned:
            candidates = [m for _, m in ranked if m.type == pinned]
        else:  # a straight T0 before instances that cannot meet the junctions: buildable first
            candidates = [m for k, m in ranked if not k[0]] + [None] + [m for k, m in ranked if k[0]]
        out.append(_Choice(g, matches, candidates, pinned, series, machine, junction))
    return out  # in the order TemplatedShape keeps its slots, which per-slot lists are indexed by


def _usable(found: list[Any], machine: dict[str, Any], junction: tuple[float, float], series: bool,
            pinned: str | None) -> tuple[list[Any], list[tuple[bool, bool]]]:
    """The matches (in score order) whose instance passes its own check, with their _rank keys:
    CANDIDATES at a time until one (of the pinned type, if pinned) can meet the junctions, so
    a slot at a tight junction gets the best buildable match, however poor, before T0."""
    from ..templates import get_template

    usable: list[Any] = []
    keys: list[tuple[bool, bool]] = []
    for start in range(0, len(found), CANDIDATES):
        chunk = [m for m in found[start:start + CANDIDATES]
                 if get_template(m.type).is_fabricable(dict(m.values), machine)]
        usable += chunk
        keys += [_rank(get_template(m.type), dict(m.values), machine, junction, series) for m in chunk]
        if any(not k[0] and (pinned is None or m.type == pinned) for k, m in zip(keys, usable, strict=True)):
            break
    return usable, keys


def _every_type(db: Database, choices: list[_Choice]) -> None:
    """Each unpinned slot's buildable candidates also get the best buildable instance of every
    type retrieval left out (wire_choice.py)."""
    from ..templates import best_matches

    for c in choices:
        if c.pinned:
            continue
        end = buildable_end(c)
        found = best_matches(db, {k: v for k, v in c.generic.values.items() if k != "theta"}, L=len(db.fabricable))
        meets = partial(_buildable_instance, machine=c.machine, junction=c.junctions, series=c.in_series)
        c.candidates[end:end] = best_of_each_type(found, meets, {m.type for m in c.candidates[:end]})


def _buildable_instance(match: Match, machine: dict[str, Any], junction: tuple[float, float],
                        series: bool) -> bool:
    """Whether a match passes its own check and can meet the slot's junction bends."""
    from ..templates import get_template

    template = get_template(match.type)
    values = dict(match.values)
    return template.is_fabricable(values, machine) and not _rank(template, values, machine, junction, series)[0]


def _rank(template: TemplateDef, values: dict[str, float], machine: dict[str, Any], junction: tuple[float, float],
          series: bool) -> tuple[bool, bool]:
    return (bool(end_problems(template, values, machine, junction)),
            series and template.check(values, machine, strict_ends=True, quick=True) != [])


def _keeps(choice: _Choice, template: TemplateDef, values: dict[str, float]) -> Callable[[dict[str, float]], bool]:
    """What refining this instance must keep: its check (with strict ends if it has them in series),
    and buildable junctions if it has them."""
    machine = choice.machine
    strict = choice.in_series and template.check(values, machine, strict_ends=True, quick=True) == []
    junctions = choice.junctions if not end_problems(template, values, machine, choice.junctions) else None

    def keeps(point: dict[str, float]) -> bool:
        return (not template.check(point, machine, strict_ends=strict, quick=True)
                and (junctions is None or not end_problems(template, point, machine, junctions)))

    return keeps


def _slot(built0: BuiltModel, choice: _Choice, bounded: bool = True) -> tuple[Slot, list[float]]:
    """The slot and the initial tunable values for a choice's current pick; ``bounded=False``
    skips the (costly) fabricable refinement box, for a slot that is only simulated."""
    from ..templates import get_template

    machine = choice.machine
    length = machine["template_length"]
    pick = choice.pick
    name = choice.pinned if choice.pinned and pick is None else (pick.type if pick else "T0")
    template = get_template(name)
    values = dict(pick.values) if pick else template.initial_values(machine)
    theta = choice.generic.values["theta"] + (pick.theta if pick else 0.0)
    tunable = template.tunable_names
    keeps = _keeps(choice, template, values)
    if "w" in values and "w" not in tunable:
        lo, hi = offset_inside(template.bounds(machine)["w"], length)
        inside = {**values, "w": min(max(values["w"], lo), hi)}
        if keeps(inside):
            values = inside
    bounds = (template.tunable_bounds(machine, values, accept=keeps) if bounded
              else {n: (values[n], values[n]) for n in tunable})
    if bounded:  # a box with no room in a parameter holds it (the optimiser needs lo < hi)
        tunable = [n for n in tunable if bounds[n][1] > bounds[n][0]]
    held = {k: v for k, v in values.items() if k not in tunable}
    held["theta"] = float(np.arctan2(np.sin(theta), np.cos(theta)))
    rod = built0.rod_index(choice.generic.rod)
    slot = Slot(rod=rod, a=choice.generic.s_start * built0.rod_length(rod), length=length, template=template.name,
                vertices=template.simulation_polyline, names=list(tunable), held=held,
                bounds=[bounds[n] for n in tunable])
    return slot, [values[n] for n in tunable]


def _equilibria_hold(built0: BuiltModel, slots: list[tuple[Slot, list[float]]], generic: ShapeOutcome) -> bool:
    """Whether every pose's equilibrium converges with these slots (a short solver budget); not
    where the model cannot hold the shape (a template vertex on a kept node)."""
    initial = np.array([v for _, vals in slots for v in vals], float)
    try:
        built, _ = templated_model(built0, [s for s, _ in slots], initial)
    except ValueError:
        return False
    solver = _native.StaticSolver(built.model)
    for pose in design_poses(built, generic.stage.tensions, generic.stage.anchors):
        state = built.model.rest_state()
        if not solver.solve(pose.base, state, DESIGN_ITERATIONS, DESIGN_TOLERANCE,
                            max_load_steps=DESIGN_LOAD_STEPS, **NEWTON).converged:
            return False
    return True


def _next_candidates(built0: BuiltModel, choices: list[_Choice], generic: ShapeOutcome,
                     cancel: threading.Event | None) -> bool:
    """Move every slot whose pick fails alone in the wire to its next candidate that holds
    (T0 at last). False if no slot moved."""
    moved = False
    for choice in choices:
        while (choice.pick is not None and not (cancel is not None and cancel.is_set())
               and not _equilibria_hold(built0, [_slot(built0, choice, False)], generic)):
            choice.index += 1
            moved = True
    return moved


def run_fabricable(built0: BuiltModel, generic: ShapeOutcome, threads: int, progress: Callable | None = None,
                   cancel: threading.Event | None = None, database: Database | None = None,
                   junctions: bool = True, in_wire: bool = False) -> ShapeOutcome:
    """``junctions``: candidates that can meet their slot's junction bends (template_ends.py)
    before those that cannot, and refined so that they still can; else the junctions are left
    to the repairs after refining (polyline_bends), which build most of them. ``in_wire``: the
    picks are swept over every type by their wire's start objective (wire_choice.py)."""
    from ..templates import load_database

    spec = built0.spec
    db = database if database is not None else load_database(spec["material"], template_machine(spec))
    choices = _choices(built0, generic, db, junctions)
    if in_wire:
        _every_type(db, choices)
    _next_candidates(built0, choices, generic, cancel)
    _rescue_start(built0, choices, generic, threads, cancel)
    if in_wire:
        sweep(choices, lambda: _start(built0, choices, generic, threads)[0], cancel)
    start = [c.index for c in choices]
    for round_ in range(PROBE_ROUNDS + 1):
        try:
            return _refine(built0, generic, choices, threads, progress, cancel)
        except RuntimeError:  # only the refinement's start: the repairs never raise
            # The slots hold alone but not together: one pick steps to its next candidate if
            # that lets the rest hold, else every pick does.
            live = [c for c in choices if c.pick is not None]
            if cancel is not None and cancel.is_set():
                raise
            if round_ == PROBE_ROUNDS or not live:
                break
            if not _step_one(built0, choices, live, generic):
                for c in live:
                    c.index += 1
            _next_candidates(built0, choices, generic, cancel)
    # No picks hold together under the generic stage's tensions: the first picks, refined from
    # slack cables (the unloaded templates are at rest), with the tensions found again.
    for c, index in zip(choices, start, strict=True):
        c.index = index
    slack = replace(generic, stage=replace(generic.stage, tensions=_slack(generic.stage.tensions)))
    return _refine(built0, slack, choices, threads, progress, cancel)


def _start(built0: BuiltModel, choices: list[_Choice], generic: ShapeOutcome, threads: int) -> tuple[float, float]:
    """Objective and worst error of the wire with the choices' picks, under the generic stage's
    tensions and anchors."""
    slots = [_slot(built0, c, False) for c in choices]
    initial = np.array([v for _, vals in slots for v in vals], float)
    return start_evaluation(built0, [s for s, _ in slots], initial, generic.stage.tensions,
                            generic.stage.anchors, threads)


def _rescue_start(built0: BuiltModel, choices: list[_Choice], generic: ShapeOutcome, threads: int,
                  cancel: threading.Event | None) -> None:
    """Where the best matches together behave nothing like the generic templates (the wire with
    them misses the targets by START_LOST times the generic stage's worst error, under its
    tensions: soft picks buckling together), each slot in turn takes whichever of its next
    ALTERNATIVES candidates gives the lowest start objective. A bone chain (random seed 13) had
    started at 91 mm against the generic stage's 4.1 mm and ended at 80 mm; rescued, it
    starts at 6.2 mm and ends at 5.6 mm."""
    evaluation = generic.stage.evaluation
    if evaluation is None:
        return
    best, error = _start(built0, choices, generic, threads)
    if error <= START_LOST * float(np.max(evaluation.error_max, initial=0.0)):
        return
    for c in choices:
        first, kept = c.index, c.index
        for k in range(first + 1, min(first + ALTERNATIVES, len(c.candidates))):
            if cancel is not None and cancel.is_set():
                break
            c.index = k
            cost, _ = _start(built0, choices, generic, threads)
            if cost < best:
                best, kept = cost, k
        c.index = kept


def _slack(tensions: list[dict[str, float]]) -> list[dict[str, float]]:
    return [dict.fromkeys(t, 0.0) for t in tensions]


def _step_one(built0: BuiltModel, choices: list[_Choice], live: list[_Choice], generic: ShapeOutcome) -> bool:
    """Step the one pick whose next candidate makes every slot's equilibrium hold together, trying
    the picks whose next candidate scores closest to them first; False if none does."""
    def cost(c: _Choice) -> float:
        nxt = c.candidates[c.index + 1] if c.index + 1 < len(c.candidates) else None
        return float(nxt.score - c.pick.score) if nxt is not None else np.inf

    for c in sorted(live, key=cost):
        c.index += 1
        if _equilibria_hold(built0, [_slot(built0, x) for x in choices], generic):  # as refined
            return True
        c.index -= 1
    return False


def _refine(built0: BuiltModel, generic: ShapeOutcome, choices: list[_Choice], threads: int,
            progress: Callable | None, cancel: threading.Event | None) -> ShapeOutcome:
    from ..templates import get_template

    slots = [_slot(built0, c) for c in choices]
    initial = np.array([v for _, vals in slots for v in vals], float)
    budget = built0.spec["options"]["max_iterations"]
    stage, built, shape, values = run_shape(built0, "fabricable", [s for s, _ in slots], initial,
                                            generic.stage.tensions, generic.stage.anchors,
                                            threads, progress, cancel, budget - _repair_reserve(budget))
    # Each refined template keeps what its start instance had (its check, strict ends, junctions).
    keeps = [_keeps(c, get_template(slot.template), _instance(shape, i, initial))
             for i, (c, (slot, _)) in enumerate(zip(choices, slots, strict=True))]
    values, stage, built = _fabricable_fallback(built0, shape, values, initial, keeps, stage, built,
                                                threads, progress, cancel)
    stage, built = _join_close_bends(built0, shape, stage, built, threads, progress, cancel)
    results = []
    for i, c in enumerate(choices):
        r = slot_result(built, shape, i, values)
        r.score = float(c.pick.score) if c.pick else None
        r.pinned = c.pinned is not None
        # Each as it would be placed: its sample's rotation on the generic template's (method.md §5).
        r.alternatives = [{"type": m.type, "params": dict(m.values),
                           "theta": float(c.generic.values["theta"] + m.theta), "score": float(m.score)}
                          for m in c.matches]
        results.append(r)
    return ShapeOutcome(stage, built, shape, results)


def _instance(shape: TemplatedShape, i: int, values: np.ndarray) -> dict[str, float]:
    return {k: v for k, v in shape.values_of(i, values).items() if k != "theta"}


def _fabricable_fallback(built0: BuiltModel, shape: TemplatedShape, values: np.ndarray, initial: np.ndarray,
                         keeps: list[Callable[[dict[str, float]], bool]], stage: StageOutcome, built: BuiltModel,
                         threads: int, progress: Callable | None,
                         cancel: threading.Event | None) -> tuple[np.ndarray, StageOutcome, BuiltModel]:
    """The refinement box is fabricable only approximately: a template whose refined values fail
    what its start kept goes back to its retrieved (fabricable) instance, and the tensions and
    anchors are optimised again for that shape."""
    failing = [i for i in range(len(shape.slots)) if not keeps[i](_instance(shape, i, values))]
    if not failing or stage.status == "cancelled":
        return values, stage, built
    reset = values.copy()
    for i in failing:
        reset[shape.offsets[i]:shape.offsets[i + 1]] = initial[shape.offsets[i]:shape.offsets[i + 1]]
    repaired = shaped_model(built0.spec, shape, shape.rods(reset))
    note = f"{len(failing)} refined template(s) failed their check and were reset to their retrieved instance"
    redo = _reoptimise(built0, repaired, stage, note, threads, progress, cancel)
    return (reset, redo, repaired) if redo is not None else (values, stage, built)


def _join_close_bends(built0: BuiltModel, shape: TemplatedShape, stage: StageOutcome, built: BuiltModel,
                      threads: int, progress: Callable | None, cancel: threading.Event | None,
                      ) -> tuple[StageOutcome, BuiltModel]:
    """Where a template's end bend and the next bend (the wire's, or the next template's across
    a bent junction) are closer than d_min, join them into one bend (close_bends); the
    tensions and anchors are then optimised again for that shape. Coils are left as they are."""
    from ..fabrication.close_bends import merge_close_bends
    from ..templates import get_template

    machine = built0.spec["machine"]
    alpha_max, d_min = np.radians(machine["alpha_max_deg"]), machine["d_min"]
    coils: dict[int, list[tuple[int, int]]] = {}
    for i, slot in enumerate(shape.slots):
        if get_template(slot.template).coil_exprs is not None:
            coils.setdefault(slot.rod, []).append(shape.slot_nodes(i))
    joined = [merge_close_bends(np.asarray(p, float), alpha_max, d_min, coils.get(r, []))
              for r, p in enumerate(built.rod_points)]
    count = sum(n for _, n in joined)
    if count == 0 or stage.status == "cancelled":
        return stage, built
    repaired = shaped_model(built0.spec, shape, [p for p, _ in joined])
    note = f"{count} pair(s) of bends closer than d_min joined into one"
    redo = _reoptimise(built0, repaired, stage, note, threads, progress, cancel)
    return (redo, repaired) if redo is not None else (stage, built)


def _reoptimise(built0: BuiltModel, built: BuiltModel, stage: StageOutcome, note: str, threads: int,
                progress: Callable | None, cancel: threading.Event | None) -> StageOutcome | None:
    """Tensions and anchors optimised again for a repaired shape, within what is left of the
    stage's iterations: from the stage's tensions, or, where the repaired shape has no
    equilibrium under them (a soft template that buckles a little sooner), from slack cables;
    None (a note on ``stage``) if neither gives a repair. A repair is kept even where it misses
    the targets by more than the shape before it, which the machine cannot make (a wire worse
    than the input wire gives way to that at the end: design_run._worse_than_input)."""
    budget = built0.spec["options"]["max_iterations"] - stage.iterations
    for tensions in (stage.tensions, _slack(stage.tensions)):
        try:
            redo = run_stage(built, "fabricable", tensions=tensions, anchors=stage.anchors,
                             threads=threads, progress=progress, cancel=cancel, max_iterations=budget)
            break
        except RuntimeError:
            continue
    else:
        stage.message = "; ".join(m for m in (stage.message, f"not repaired ({note}: no equilibrium)") if m)
        return None
    redo.seconds += stage.seconds
    redo.iterations += stage.iterations
    redo.message = "; ".join(m for m in (stage.message, f"{note}; tensions and anchors re-optimised") if m)
    return redo
