"""The design job: baseline and stages in order, then the spec-v1 result (method.md §3–6)."""

from __future__ import annotations

import copy
import dataclasses
import functools
import threading
from collections import Counter
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .design_input import prepare_input
from .design_result import assemble_result, design_state
from .fabricable_stage import unmatched_pins
from .fabricable_tries import lost_to_matches, run_tries
from .model_build import BuiltModel, build_model
from .stages import StageOutcome, run_stage
from .template_stages import (
    ShapeOutcome,
    SlotResult,
    generic_without_optimising,
    run_generic,
    template_machine,
)

if TYPE_CHECKING:
    from ..templates.database import Database


def _no_regions(spec: dict[str, Any], material: StageOutcome | None) -> str:
    """Why Stage 1 left no region for a template."""
    if material is None:
        return "Stage 1 did not run"
    if any(material.labelled.values()):
        length = spec["machine"]["template_length"]
        return (f"Stage 1 softened the wire, but no stretch it softened is in a piece long enough for a "
                f"template (template_length {length * 1e3:.4g} mm, between corners, joints and ends)")
    return "Stage 1 softened no part of the wire (the input wire does as well there)"


def run_design(spec: dict[str, Any], progress: Callable | None = None,
               cancel: threading.Event | None = None, threads: int = 2) -> dict[str, Any]:
    notes: list[str] = []
    spec = prepare_input(spec, notes)
    built = build_model(spec)
    requested = spec["options"]["stages"]
    kwargs = {"threads": threads, "progress": progress, "cancel": cancel}
    outcomes: list[StageOutcome] = [run_stage(built, "input", tensions=None, anchors=None, **kwargs)]
    final_built, shape, material, generic = built, None, None, None
    database = functools.cache(lambda: _database(spec, notes, threads, progress, cancel))  # once for both stages

    def go_on() -> bool:  # a cancel between stages (the database build, say) starts no other
        return outcomes[-1].status != "cancelled" and not (cancel is not None and cancel.is_set())

    # Stage 1 starts from the spec's tensions: started on the baseline's optimum, where the yield
    # constraint is active, MMA stalls before the stiffness can move. The template stages start
    # from Stage 1's tensions and anchors, which match the softness their start reproduces.
    if "material" in requested and go_on():
        material = run_stage(built, "material", tensions=None, anchors=None, **kwargs)
        outcomes.append(material)
    if "generic" in requested and go_on() and (material is None or not material.regions or database() is not None):
        if material is None or not material.regions:
            notes.append(f"generic: {_no_regions(spec, material)}, so no templates were placed")
        else:
            stiffness = [np.asarray(p.edge_stiffness) for p in material.evaluation.params]
            shape = generic = _shape_stage(
                lambda: run_generic(built, material.regions, material.tensions, stiffness=stiffness,
                                    anchors=material.anchors, database=database(), **kwargs),
                notes)
            if shape is not None:
                outcomes.append(shape.stage)
                final_built = shape.built
    if "fabricable" in requested and "generic" not in requested and go_on() and (
            material is None or not material.regions or database() is not None):
        if material is None or not material.regions:
            notes.append(f"fabricable: {_no_regions(spec, material)}, so no templates were placed")
        else:  # stages 1 + 3: retrieval from the generic samples that match Stage 1
            stiffness = [np.asarray(p.edge_stiffness) for p in material.evaluation.params]
            generic = generic_without_optimising(built, material.regions, material, stiffness, threads,
                                                 database())
    if "fabricable" in requested and go_on() and generic is not None:
        source = generic
        notes += unmatched_pins(spec, generic.slots)
        fabricable = run_tries(built, source, {**kwargs, "database": database()}, notes,
                                       in_wire=spec["options"]["template_choice"] == "wire")
        if fabricable is not None:
            shape = fabricable
            outcomes.append(shape.stage)
            final_built = shape.built
    final = outcomes[-1]
    if cancel is not None and cancel.is_set():
        final, final_built, shape = _best_when_cancelled(spec, outcomes, built, generic, shape, notes)
    if "fabricable" in requested and go_on() and (shape is None or shape.stage.name != "fabricable"):
        # Nothing fabricable came of the template stages: the wire to make is the input's.
        notes.append("no fabricable templates were placed: the result is the input wire with the input "
                     "stage's tensions and anchors")
        final, final_built, shape = outcomes[0], built, None
    elif final.name == "fabricable" and _worse_than_input(spec, final, outcomes[0], notes):
        final, final_built, shape = outcomes[0], built, None
    elif final.name == "fabricable" and generic is not None and generic.stage.evaluation is not None:
        notes += lost_to_matches(generic.stage, shape)
    if final.name == "fabricable" and shape is not None:
        notes += _unplaced_pins(shape)
    if final.name == "material":
        notes.append("the result is Stage 1's: its per-edge softening is not part of spec, whose wire is "
                     "the input's (simulate and servo on this result use that wire)")
    # Why a stage failed (NLopt's SLSQP refused above 200 variables, say) is in stages[*].message;
    # the notes are what a user reads.
    notes += [f"{o.name}: failed: {o.message}" for o in outcomes if o.status == "failed" and o.message]
    result = assemble_result(spec, final_built, outcomes, material, shape, notes, final)
    result["design_state"] = design_state(spec, generic)
    return result


def _best_when_cancelled(spec: dict[str, Any], outcomes: list[StageOutcome], built: BuiltModel,
                         generic: ShapeOutcome | None, shape: ShapeOutcome | None,
                         notes: list[str]) -> tuple[StageOutcome, BuiltModel, ShapeOutcome | None]:
    """A cancelled design ends at the best wire it has, marked cancelled: the last stage's best
    point, or an earlier stage's where that is within the stress limit and the last is not, or
    misses the targets by less (a stage cancelled after a few evaluations is often far off).
    Stage 1's per-edge softening is no wire: it counts only where it is the stage cancelled."""
    last = outcomes[-1]
    wires: list[tuple[StageOutcome, BuiltModel, ShapeOutcome | None]] = [(outcomes[0], built, None)]
    if last.name == "material" and last.status == "cancelled":
        wires.append((last, built, None))
    for found in (generic, shape):
        if found is not None and found.stage in outcomes and all(found.stage is not w[0] for w in wires):
            wires.append((found.stage, found.built, found))
    limit = spec["options"]["stress_limit"]

    def key(wire: tuple[StageOutcome, BuiltModel, ShapeOutcome | None]) -> tuple[bool, float, int]:
        record = wire[0].record()
        return record["max_stress_ratio"] > limit, record["error_max"], -outcomes.index(wire[0])

    best = min(wires, key=key)
    chosen = dataclasses.replace(best[0], status="cancelled")
    error = f"max error {1e3 * key(best)[1]:.2f} mm"
    if last.status != "cancelled":  # between stages: the template database's build, say
        notes.append(f"cancelled after the {last.name} stage: the result is the {best[0].name} stage's wire "
                     f"({error})")
    elif best[0] is not last:
        notes.append(f"cancelled in the {last.name} stage: the result is the {best[0].name} stage's wire, the "
                     f"best so far ({error}, the {last.name} stage's best point "
                     f"{1e3 * key((last, built, None))[1]:.2f} mm)")
    return chosen, best[1], best[2]


UNPLACED = "none of its database shapes could be placed there"


def _unplaced_pins(shape: ShapeOutcome) -> list[str]:
    """A pinned slot none of whose database shapes could be placed (none retrieved there, or
    none with an equilibrium in the wire) starts from its type's initial values: no score."""
    return [f"rod '{s.rod}': the slot at s = {s.s_start:.2f}–{s.s_end:.2f} is pinned to {s.template}, but "
            f"{UNPLACED}: it was refined from {s.template}'s initial values (no similarity score)"
            for s in shape.slots if s.pinned and s.score is None and s.template != "T0"]


def _worse_than_input(spec: dict[str, Any], final: StageOutcome, baseline: StageOutcome,
                      notes: list[str]) -> bool:
    """Whether the fabricable wire misses the targets by more than the input wire does, in the
    mean and at the worst marker (a repair that found an equilibrium only with slack cables,
    say), so that the input wire is the better one to make; never with template pins (the
    user's choice, kept with a note)."""
    worst = [float(np.max(s.evaluation.error_max, initial=0.0)) for s in (final, baseline)]
    means = [float(s.evaluation.error_mean) for s in (final, baseline)]
    worse_max, worse_mean = worst[0] > worst[1], means[0] > means[1]
    if worse_max != worse_mean:  # better on one count: kept, and said where the figures show it
        kind, other, (ours, theirs) = ("mean", "max", means) if worse_mean else ("max", "mean", worst)
        if f"{1e3 * ours:.2f}" != f"{1e3 * theirs:.2f}":
            notes.append(f"the fabricable design's {kind} error ({1e3 * ours:.2f} mm) is above the input "
                         f"wire's ({1e3 * theirs:.2f} mm); it is kept for its lower {other} error")
    if not (worse_max and worse_mean):
        return False
    if spec["options"]["template_pins"]:  # no fall-back: the pins are the user's choice
        notes.append(f"the pinned fabricable design misses the targets by more than the input wire (max "
                     f"{1e3 * worst[0]:.2f} mm against {1e3 * worst[1]:.2f} mm, mean {1e3 * means[0]:.2f} "
                     f"mm against {1e3 * means[1]:.2f} mm); it is kept, as options.template_pins asks")
        return False
    notes.append(f"the fabricable templates miss the targets by more than the input wire (max "
                 f"{1e3 * worst[0]:.2f} mm against {1e3 * worst[1]:.2f} mm): the result is the input wire "
                 "with the input stage's tensions and anchors")
    return True


def refine_fabricable(result: dict[str, Any], pins: list[dict[str, Any]], progress: Callable | None = None,
                      cancel: threading.Event | None = None, threads: int = 2) -> dict[str, Any]:
    """Stage 3 again from a design result, with slots pinned to chosen types (e.g. an alternative
    picked in Blender): same generic templates, tensions and anchors as the original run."""
    from ..spec import normalize_spec
    from ..templates import templates_registered

    state = result.get("design_state", {})
    if "generic" not in state:
        raise ValueError("the result has no generic stage to refine from")
    spec = copy.deepcopy(state.get("spec", result["spec"]))
    spec["rods"] = copy.deepcopy(state["rods"])
    keep = [p for p in spec["options"].get("template_pins", [])
            if not any(p["rod"] == q["rod"] and p["slot"] == q["slot"] for q in pins)]
    chosen = keep + list(pins)
    # The other slots keep the types the user saw: Stage 3's second try, ranked for the
    # junctions, had swapped a coil for another beside a new pick. Held for this run only.
    spec["options"]["template_pins"] = chosen + _held_types(result, state, chosen)
    spec = normalize_spec(spec)
    with templates_registered(spec["options"]["user_templates"]):
        return _refine(result, spec, state, threads, progress, cancel, chosen)


def _held_types(result: dict[str, Any], state: dict[str, Any],
                chosen: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Pins to the result's own types for the slots not chosen, on rods whose templates are still
    the generic stage's slots one for one."""
    slots = Counter(s["rod"] for s in state["generic"]["slots"])
    held = []
    for rod in result["rods"]:
        templates = rod.get("templates", [])
        if len(templates) != slots[rod["name"]]:
            continue
        held += [{"rod": rod["name"], "slot": i, "type": t["type"]} for i, t in enumerate(templates)
                 if not any(p["rod"] == rod["name"] and p["slot"] == i for p in chosen)]
    return held


def _refine(result: dict[str, Any], spec: dict[str, Any], state: dict[str, Any], threads: int,
            progress: Callable | None, cancel: threading.Event | None,
            chosen: list[dict[str, Any]]) -> dict[str, Any]:
    built = build_model(spec)
    g = state["generic"]
    generic = ShapeOutcome(
        stage=StageOutcome(name="generic", status="converged", seconds=0.0, iterations=0, evaluation=None,
                           tensions=g["tensions"], anchors=g["anchors"], regions=[], labelled={}),
        built=built, shape=None,
        slots=[SlotResult(rod=s["rod"], s_start=s["s_start"], s_end=s["s_end"], template=s["template"],
                          values=s["values"]) for s in g["slots"]])
    notes = unmatched_pins(spec, generic.slots)
    database = _database(spec, notes, threads, progress, cancel)
    if database is None:  # cancelled while the template database was built: the result as it was
        return {**copy.deepcopy(result), "status": "cancelled"}
    options = {"threads": threads, "progress": progress, "cancel": cancel, "database": database}
    shape = run_tries(built, generic, options, notes, raises=True,
                      in_wire=spec["options"]["template_choice"] == "wire")
    if shape is None:  # cancelled before the first try had a start: the result as it was
        return {**copy.deepcopy(result), "status": "cancelled"}
    notes += _unplaced_pins(shape)
    refined = assemble_result(spec, shape.built, [shape.stage], None, shape, notes, shape.stage)
    refined["spec"]["options"]["template_pins"] = copy.deepcopy(chosen)  # not the held ones
    refined["stages"] = [st for st in result["stages"] if st["name"] != "fabricable"] + refined["stages"]
    for new, old in zip(refined["rods"], result["rods"], strict=True):
        new["regions"], new["labelled_edges"] = old.get("regions", []), old.get("labelled_edges", [])
    refined["notes"] = [*(n for n in result.get("notes", []) if UNPLACED not in n), *notes]  # placed now, maybe
    refined["design_state"] = state
    if cancel is not None and cancel.is_set():
        refined["status"] = "cancelled"
    return refined


def _database(spec: dict[str, Any], notes: list[str], threads: int, progress: Callable | None = None,
              cancel: threading.Event | None = None) -> Database | None:
    """The template database for the spec's wire and machine (built and cached if missing, on
    ``threads`` cores, the build's samples reported as stage "templates"; a note where it cannot
    be cached, so the next design builds it again); None if the design is cancelled meanwhile."""
    from ..templates import load_database
    from ..templates.database import BuildCancelled

    def report(done: int, total: int) -> None:
        if progress is not None:
            progress({"stage": "templates", "iteration": done, "total": total, "objective": 0.0,
                      "error_max": 0.0, "stress_ratio": 0.0})

    try:
        db = load_database(spec["material"], template_machine(spec), progress=report, threads=threads,
                           cancel=cancel)
    except BuildCancelled:
        return None
    if db.cache_problem is not None:
        notes.append(f"the template database was built for this design only: it cannot be cached "
                     f"({db.cache_problem}); set BENDIT_CACHE_DIR to a writable directory")
    return db


def _shape_stage(run: Callable[[], ShapeOutcome], notes: list[str]) -> ShapeOutcome | None:
    """A template stage whose equilibrium fails at its start ends the design at the stage before."""
    try:
        return run()
    except RuntimeError as exc:
        notes.append(f"{exc}; the result is the previous stage's")
        return None


