"""The design job: baseline and stages in order, then the spec-v1 result (method.md §3–6)."""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import threading
from collections import Counter
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import _native
from .equilibrium import PoseSolution, solve_pose
from .fabricable_stage import run_fabricable, unmatched_pins
from .model_build import BuiltModel, build_model
from .rest_locations import keep_locations
from .rest_shape import placed_limits
from .result import pose_entry, rods_entry, summary, unstable_notes
from .result_spec import designed_spec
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


@dataclasses.dataclass
class _Accepted:
    """Report of an equilibrium the optimiser accepted (it keeps converged ones only), with
    its stability as a solve from it finds."""

    stable: bool = True
    neutral: bool = False
    turns: bool = False
    converged: bool = True
    iterations: int = 0
    residual: float = 0.0
    checked: bool = True  # the solve from it converged, so stable and neutral are known


def _accepted(built: BuiltModel, state: Any, params: Any) -> _Accepted:
    """The report of a pose the optimiser accepted: its equilibrium's stability, found by a
    solve from it (the optimiser's own solves keep no report); its shape stays the accepted one.
    Where that solve fails, nothing is known of it: not stable, and a note says why."""
    report = solve_pose(built, params, state=state).report
    return _Accepted(stable=bool(report.stable) and report.converged, neutral=bool(report.neutral),
                     turns=bool(report.turns), iterations=int(report.iterations),
                     residual=float(report.residual), checked=bool(report.converged))


def _space_bends(points: np.ndarray, d_min: float) -> np.ndarray:
    """Drop vertices closer than d_min (along the chord) to the last kept one, so a densely
    sampled curve becomes bends a machine can make; the end points stay."""
    kept = [0]
    for i in range(1, len(points) - 1):
        if (np.linalg.norm(points[i] - points[kept[-1]]) >= d_min - 1e-12
                and np.linalg.norm(points[-1] - points[i]) >= d_min - 1e-12):
            kept.append(i)
    kept.append(len(points) - 1)
    return points[kept]


def _prepare_input(spec: dict[str, Any], notes: list[str]) -> dict[str, Any]:
    """The rest shape a bender can make (method.md §6): corners sharper than alpha_max become
    chains of d_min segments, vertices of densely sampled curves are thinned to d_min apart, and
    only those vertices bend. Markers, supports, loads and cable points keep their places."""
    from ..fabrication.errors import FabricationError
    from ..fabrication.polyline_bends import round_corners

    machine = spec["machine"]
    out = copy.deepcopy(spec)
    for rod in out["rods"]:
        before = pts = np.asarray(rod["points"], float)
        try:
            pts, _ = round_corners(pts, math.radians(machine["alpha_max_deg"]), machine["d_min"])
        except FabricationError as exc:
            notes.append(f"rod '{rod['name']}': corners left unrounded: {exc}")
        after = _space_bends(np.asarray(pts, float), machine["d_min"])
        rod["points"] = after.tolist()
        keep_locations(out, rod["name"], before, after)  # a cut corner shortens the wire
        # Bends only at these vertices: resampling keeps every one and subdivides the straights
        # (cutting corners would put bends at every node, closer than d_min).
        rod["corner_angle_deg"] = 0.0
    return out


def template_problems(spec: dict[str, Any], slots: list[SlotResult]) -> list[str]:
    """Each template checked at its size before placing, against the limits its placing scale
    divides (so the placed shape meets the machine's own)."""
    from ..templates import get_template

    machine = template_machine(spec)
    return [f"rod '{slot.rod}' template {slot.template} at s={slot.s_start:.3f}: {p}" for slot in slots
            for p in get_template(slot.template).check(
                {k: v for k, v in slot.values.items() if k != "theta"}, placed_limits(machine, slot.scale))]


def _fabricable(built: BuiltModel, shape: ShapeOutcome | None, final: StageOutcome, notes: list[str]) -> bool:
    """Whether the final wire can be made: the fabricable stage's, or the input's as it is (a
    material or generic result softens the wire in ways no bender makes)."""
    unmade = {"material": "Stage 1's per-edge softening", "generic": "its generic templates"}
    if final.name in unmade:
        notes.append(f"summary.fabricable is false: the design ends at the {final.name} stage, and no "
                     f"bender makes {unmade[final.name]}; add the fabricable stage for a wire that can be made")
        return False
    if final.name == "fabricable" and shape is None:
        return False
    return wire_fabricable(built, shape.slots if shape is not None else [], notes)


def spec_coils(spec: dict[str, Any], rod: int) -> list[dict[str, Any]]:
    """The hand-wound coils a spec lists on its rod (a design result's spec: rods[*].coils)."""
    return list(spec["rods"][rod].get("coils", []))


def wire_fabricable(built: BuiltModel, slots: list[SlotResult], notes: list[str]) -> bool:
    """Whether a bender makes the model's rest wire with these templates in it (or, without
    any, the coils its spec lists): every template's own checks, then every bend and straight
    against the machine (a coil's stretch as its chord); each problem goes to ``notes``."""
    from ..fabrication.coils import collapse_coils, rod_coils
    from ..fabrication.errors import FabricationError
    from ..fabrication.polyline_bends import check_fabricable, merge_collinear

    machine = template_machine(built.spec)
    problems = template_problems(built.spec, slots)
    notes += problems
    ok = not problems
    for r, (name, pts) in enumerate(zip(built.rod_names, built.rod_points, strict=True)):
        # The machine bends a coil's stretch as its straight chord; the helix is wound by hand.
        listed = [_template_entry(built.spec, s) for s in slots if s.rod == name] or spec_coils(built.spec, r)
        coils = rod_coils({"templates": listed}, r)
        chords, _ = collapse_coils(np.asarray(pts, float), coils)
        merged, _ = merge_collinear(chords)
        try:
            check_fabricable(merged, math.radians(machine["alpha_max_deg"]), machine["d_min"])
        except FabricationError as exc:
            notes.append(f"rod '{name}': {exc}")
            ok = False
    return ok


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
    spec = _prepare_input(spec, notes)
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
        fabricable = _fabricable_stage(built, source, {**kwargs, "database": database()}, notes,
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
        notes += _lost_to_matches(generic.stage, shape)
    if final.name == "fabricable" and shape is not None:
        notes += _unplaced_pins(shape)
    if final.name == "material":
        notes.append("the result is Stage 1's: its per-edge softening is not part of spec, whose wire is "
                     "the input's (simulate and servo on this result use that wire)")
    # Why a stage failed (NLopt's SLSQP refused above 200 variables, say) is in stages[*].message;
    # the notes are what a user reads.
    notes += [f"{o.name}: failed: {o.message}" for o in outcomes if o.status == "failed" and o.message]
    result = _result(spec, final_built, outcomes, material, shape, notes, final)
    result["design_state"] = _design_state(spec, generic)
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
    if best[0] is not last:
        notes.append(f"cancelled in the {last.name} stage: the result is the {best[0].name} stage's wire, the "
                     f"best so far (max error {1e3 * key(best)[1]:.2f} mm, the {last.name} stage's best point "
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
    say), so that the input wire is the better one to make; never with template pins."""
    if spec["options"]["template_pins"]:
        return False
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
    notes.append(f"the fabricable templates miss the targets by more than the input wire (max "
                 f"{1e3 * worst[0]:.2f} mm against {1e3 * worst[1]:.2f} mm): the result is the input wire "
                 "with the input stage's tensions and anchors")
    return True


LOST_FACTOR = 2.0  # a fabricable stage this many times the generic stage's max error gets a note


def _lost_to_matches(generic: StageOutcome, fabricable: ShapeOutcome) -> list[str]:
    """A note where the fabricable templates lose most of what the generic ones reached (on
    large motions their best matches, scoring 0.2-0.3, can behave unlike them), pointing to the
    alternatives the result lists and the pins that choose them."""
    reached = float(np.max(generic.evaluation.error_max, initial=0.0))
    missed = float(np.max(fabricable.stage.evaluation.error_max, initial=0.0))
    if missed <= LOST_FACTOR * reached or missed - reached < 1e-3:
        return []
    scores = [s.score for s in fabricable.slots if s.score is not None]
    worst = f" (best-match scores up to {max(scores):.2f})" if scores else ""
    return [f"the fabricable templates miss the targets by {1e3 * missed:.2f} mm where the generic ones reached "
            f"{1e3 * reached:.2f} mm{worst}: each template lists its alternatives, and options.template_pins "
            "can pin a slot to another type"]


def _design_state(spec: dict[str, Any], generic: ShapeOutcome | None) -> dict[str, Any]:
    """What refine_fabricable needs to redo Stage 3 alone: the spec of the wire before templates
    (the result's own spec places everything on the designed wire) and the generic stage's
    templates, tensions and anchors."""
    state: dict[str, Any] = {"rods": copy.deepcopy(spec["rods"]), "spec": copy.deepcopy(spec)}
    if generic is not None:
        state["generic"] = {
            "tensions": generic.stage.tensions, "anchors": generic.stage.anchors,
            "slots": [{"rod": s.rod, "s_start": s.s_start, "s_end": s.s_end, "template": s.template,
                       "values": s.values} for s in generic.slots],
        }
    return state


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
    options = {"threads": threads, "progress": progress, "cancel": cancel,
               "database": _database(spec, notes, threads, progress)}
    shape = _fabricable_stage(built, generic, options, notes, raises=True,
                              in_wire=spec["options"]["template_choice"] == "wire")
    if shape is None:  # cancelled before the first try had a start: the result as it was
        return {**copy.deepcopy(result), "status": "cancelled"}
    notes += _unplaced_pins(shape)
    refined = _result(spec, shape.built, [shape.stage], None, shape, notes, shape.stage)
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


def _fabricable_stage(built: BuiltModel, generic: ShapeOutcome, kwargs: dict[str, Any], notes: list[str],
                      raises: bool = False, in_wire: bool = False) -> ShapeOutcome | None:
    """Stage 3 from the retrieved matches (_retrieved_stage); ``in_wire`` (options.template_choice
    "wire") also from picks swept over every type in the wire (wire_choice.py), keeping the
    better: fabricable first, then the lower worst error."""
    retrieved = _retrieved_stage(built, generic, kwargs, notes, raises)
    cancel = kwargs.get("cancel")
    if not in_wire or retrieved is None or (cancel is not None and cancel.is_set()):
        return retrieved
    try:
        wire = run_fabricable(built, generic, junctions=False, in_wire=True, **kwargs)
    except RuntimeError:
        return retrieved
    better = min((retrieved, wire), key=lambda s: (not _buildable(s), _worst(s)))
    better.stage.seconds = retrieved.stage.seconds + wire.stage.seconds
    kept = "the picks chosen in the wire" if better is wire else "the retrieved picks"
    notes.append(f"fabricable: {kept} were kept (max error {_worst(wire) * 1e3:.2f} mm chosen in the wire, "
                 f"{_worst(retrieved) * 1e3:.2f} mm retrieved)")
    return better


def _retrieved_stage(built: BuiltModel, generic: ShapeOutcome, kwargs: dict[str, Any], notes: list[str],
                     raises: bool = False) -> ShapeOutcome | None:
    """Stage 3 with the best matches in score order first; where that wire cannot be made, its
    start fails, or it loses most of what the generic templates reached (_lost_to_matches),
    again with the matches that meet their junction bends first (fabricable_stage), keeping
    the better: fabricable first, then the lower worst error. The repairs build most tight
    junctions the up-front rule turns away: on the 18 reachable wires the first try ends
    fabricable on every one (seed 13 5.7 mm against 13.3 with the rule, seed 1 2.8 against 7.1);
    one of 12 jointed chains needs the second try. Where the first is lost the second often
    does better: bone chains 15, 28, 30, 32 end at 5.4, 1.9, 2.9, 1.2 mm instead of 15.3, 4.1,
    5.0, 3.7 mm. A start that fails in both raises if ``raises``, else ends the design at the
    stage before (a note)."""
    try:
        first: ShapeOutcome | None = run_fabricable(built, generic, junctions=False, **kwargs)
    except RuntimeError:
        first = None
    cancel = kwargs.get("cancel")
    if (first is not None and _buildable(first) and not _lost(generic, first)) or (
            cancel is not None and cancel.is_set()):
        return first
    try:
        second = run_fabricable(built, generic, junctions=True, **kwargs)
    except RuntimeError as exc:
        if first is None and raises:
            raise
        if first is None:
            notes.append(f"{exc}; the result is the previous stage's")
        return first
    if first is None:
        return second
    better = min((first, second), key=lambda s: (not _buildable(s), _worst(s)))
    better.stage.seconds = first.stage.seconds + second.stage.seconds
    if _buildable(better) or (cancel is not None and cancel.is_set()):
        return better
    return _straightened(built, generic, better, kwargs, notes)


def _straightened(built: BuiltModel, generic: ShapeOutcome, unbuildable: ShapeOutcome,
                  kwargs: dict[str, Any], notes: list[str]) -> ShapeOutcome:
    """Stage 3 once more with the templates at the bends the machine cannot make pinned to the
    straight T0 (a junction the repairs could not space, next to a coil they leave as it is):
    the buildable wire that gives, else ``unbuildable``. Random wire 13 had ended with a 3.5 mm
    straight between a twin trapezoid's last bend and its junction with the next template."""
    pins = _pins_at_problems(unbuildable)
    if not pins:
        return unbuildable
    spec = copy.deepcopy(built.spec)
    spec["options"]["template_pins"] = [*spec["options"]["template_pins"], *pins]
    try:
        third = run_fabricable(dataclasses.replace(built, spec=spec), generic, junctions=False, **kwargs)
    except RuntimeError:
        return unbuildable
    if not _buildable(third):
        unbuildable.stage.seconds += third.stage.seconds
        return unbuildable
    third.stage.seconds += unbuildable.stage.seconds
    where = ", ".join(f"rod '{p['rod']}' slot {p['slot']}" for p in pins)
    notes.append(f"fabricable: no picks could be bent at {where}, which were made straight (T0)")
    return third


def _pins_at_problems(shape: ShapeOutcome) -> list[dict[str, Any]]:
    """T0 pins ({rod, slot, type}) for the slots within d_min of a bend that breaks a limit."""
    from ..fabrication.coils import collapse_coils, rod_coils
    from ..fabrication.polyline_bends import fabrication_problems, merge_collinear

    built, machine = shape.built, template_machine(shape.built.spec)
    pins = []
    for r, (name, pts) in enumerate(zip(built.rod_names, built.rod_points, strict=True)):
        slots = [s for s in shape.slots if s.rod == name]
        coils = rod_coils({"templates": [_template_entry(built.spec, s) for s in slots]}, r)
        merged, _ = merge_collinear(collapse_coils(np.asarray(pts, float), coils)[0])
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        reach = machine["d_min"] / arc[-1]
        where = [arc[int(np.argmin(np.linalg.norm(pts - merged[k], axis=1)))] / arc[-1]
                 for vertices, _ in fabrication_problems(merged, math.radians(machine["alpha_max_deg"]),
                                                         machine["d_min"]) for k in vertices]
        for index, slot in enumerate(slots):
            a, b = slot.rest_span or (slot.s_start, slot.s_end)
            if slot.template != "T0" and any(a - reach <= s <= b + reach for s in where):
                pins.append({"rod": name, "slot": index, "type": "T0"})
    return pins


def _buildable(shape: ShapeOutcome) -> bool:
    return _fabricable(shape.built, shape, shape.stage, [])


def _worst(shape: ShapeOutcome) -> float:
    return float(np.max(shape.stage.evaluation.error_max, initial=0.0))


def _lost(generic: ShapeOutcome, fabricable: ShapeOutcome) -> bool:
    """Whether the fabricable templates lose most of what the generic ones reached (_lost_to_matches)."""
    return generic.stage.evaluation is not None and bool(_lost_to_matches(generic.stage, fabricable))


def _template_entry(spec: dict[str, Any], slot: SlotResult) -> dict[str, Any]:
    """A result's template: its span as fractions of the final rest_points, and for a coil the
    radius, turns and pitch the bend program's manual step needs (docs/fabrication.md), as
    placed (a template on a curved stretch is scaled by chord / l, `scale`)."""
    from ..templates import get_template

    s_start, s_end = slot.rest_span or (slot.s_start, slot.s_end)
    params = dict(slot.values)
    coil = get_template(slot.template).coil(params, spec["machine"]["template_length"])
    if coil is not None:
        params.update(radius=coil["radius"] * slot.scale, turns=coil["turns"], pitch=coil["pitch"] * slot.scale)
    return {"type": slot.template, "s_start": s_start, "s_end": s_end, "params": params,
            "scale": slot.scale, "score": slot.score, "alternatives": slot.alternatives or []}


def _over_stress_limit(spec: dict[str, Any], poses: list[dict[str, Any]], final: StageOutcome) -> list[str]:
    """A note for each pose of the final design stressed beyond options.stress_limit (and the
    yield strength beyond 1), with why the design ended there."""
    limit = spec["options"]["stress_limit"]
    why = {"cancelled": "the design was cancelled", "max_iterations": "its last stage ran out of iterations",
           "failed": "its last stage failed"}.get(final.status, "no design within it was found")
    return [f"pose '{p['name']}': max stress ratio {p['max_stress_ratio']:.3g} exceeds options.stress_limit "
            f"{limit:g}" + (" and the yield strength: the wire would bend for good" if p["max_stress_ratio"] > 1
                            else "") + f" ({why})"
            for p in poses if p["max_stress_ratio"] > limit * (1 + 1e-9)]


def _result(spec: dict[str, Any], built: BuiltModel, outcomes: list[StageOutcome],
            material: StageOutcome | None, shape: ShapeOutcome | None, notes: list[str],
            final: StageOutcome) -> dict[str, Any]:
    ev = final.evaluation
    poses, unchecked = [], []
    for t, pose in enumerate(spec["poses"]):
        state, params = ev.states[t], ev.params[t]
        report = _accepted(built, state, params)
        if not report.checked:
            unchecked.append(pose["name"])
        sol = PoseSolution(state=state, params=params, report=report,
                           positions=state.positions(built.model.num_nodes),
                           stress_ratio=_native.node_stress_ratio(built.model, state, params))
        poses.append(pose_entry(built, pose, sol))
    rods = rods_entry(built)
    for rod in rods:
        regions = material.regions if material else []
        rod["regions"] = [{"s_start": r.s_start, "s_end": min(1.0, r.s_end), "templates": r.templates}
                          for r in regions if r.rod == rod["name"]]
        rod["labelled_edges"] = material.labelled.get(rod["name"], []) if material else []
        rod["templates"] = [_template_entry(built.spec, s) for s in (shape.slots if shape else [])
                            if s.rod == rod["name"]]
    result_spec = designed_spec(spec, built, final.anchors, final.tensions,
                                {rod["name"]: rod["templates"] for rod in rods})
    notes += _over_stress_limit(spec, poses, final)
    notes += [f"pose '{name}': its stability could not be checked (a solve from the design's equilibrium "
              "did not converge); it is reported not stable" for name in unchecked]
    notes += unstable_notes([p for p in poses if p["name"] not in unchecked])
    notes += [f"pose '{p['name']}': the wire can move at no cost here (a neutral equilibrium, such as a turn "
              "about the line through its pins): its markers are one equilibrium of many, which simulate "
              "need not find; a clamp, or a pin off that line, holds it" for p in poses if p["neutral"]]
    return {
        "bendit_result": 1,
        "status": final.status,
        "rods": rods,
        "poses": poses,
        "anchors": final.anchors,
        # stage: whose wire and poses these are (the input's where the templates gave way to it)
        "summary": {**summary(poses), "fabricable": _fabricable(built, shape, final, notes), "stage": final.name},
        "stages": [o.record() for o in outcomes],
        "notes": notes,
        "spec": result_spec,
    }
