"""Stage 3's tries (fabricable_stage.run_fabricable) and the one kept: the retrieved matches
first, again with those that meet their junction bends first, and with unbuildable slots made
straight; with options.template_choice "wire" also the picks chosen in the wire."""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

import numpy as np

from ..fabrication.geometry import arc_lengths
from .design_result import result_fabricable, template_entry
from .fabricable_stage import run_fabricable
from .model_build import BuiltModel
from .stages import StageOutcome
from .template_stages import ShapeOutcome, template_machine

LOST_FACTOR = 2.0  # a fabricable stage this many times the generic stage's max error gets a note


def lost_to_matches(generic: StageOutcome, fabricable: ShapeOutcome) -> list[str]:
    """A note where the fabricable templates lose most of what the generic ones reached (on
    large motions their best matches, scoring 0.2-0.3, can behave unlike them), pointing to the
    alternatives the result lists and the pins that choose them."""
    reached = float(np.max(generic.evaluation.error_max, initial=0.0))
    missed = float(np.max(fabricable.stage.evaluation.error_max, initial=0.0))
    if missed <= LOST_FACTOR * reached or missed - reached < 1e-3:
        return []
    scores = [s.score for s in fabricable.slots if s.score is not None]
    worst = f" (best-match scores up to {max(scores):.2f})" if scores else ""
    # Without a generic stage (stages material, fabricable) the templates stand for Stage 1's wire.
    before = "the generic ones" if generic.name == "generic" else "Stage 1's softened wire"
    return [f"the fabricable templates miss the targets by {1e3 * missed:.2f} mm where {before} reached "
            f"{1e3 * reached:.2f} mm{worst}: each template lists its alternatives, and options.template_pins "
            "can pin a slot to another type"]


def run_tries(built: BuiltModel, generic: ShapeOutcome, kwargs: dict[str, Any], notes: list[str],
              raises: bool = False, in_wire: bool = False) -> ShapeOutcome | None:
    """Stage 3 from the retrieved matches (_retrieved_stage); ``in_wire`` (options.template_choice
    "wire") also from picks swept over every type in the wire (wire_choice.py), keeping the
    better: fabricable first, then the lower worst error."""
    retrieved = _retrieved_stage(built, generic, kwargs, notes, raises)
    cancel = kwargs.get("cancel")
    if not in_wire or retrieved is None or (cancel is not None and cancel.is_set()):
        return retrieved
    try:
        wire = run_fabricable(built, generic, junctions=False, in_wire=True,
                              **_again(kwargs, "with the picks chosen in the wire"))
    except RuntimeError:
        return retrieved
    better = min((retrieved, wire), key=lambda s: (not _buildable(s), _worst(s)))
    better.stage.seconds = retrieved.stage.seconds + wire.stage.seconds
    kept = "the picks chosen in the wire" if better is wire else "the retrieved picks"
    notes.append(f"fabricable: {kept} were kept (max error {_worst(wire) * 1e3:.2f} mm chosen in the wire, "
                 f"{_worst(retrieved) * 1e3:.2f} mm retrieved)")
    return better


def _again(kwargs: dict[str, Any], why: str) -> dict[str, Any]:
    """The stage's arguments for another try, its progress saying so (its count starts anew)."""
    progress = kwargs.get("progress")
    if progress is None:
        return kwargs
    return {**kwargs, "progress": lambda p: progress({**p, "again": why})}


def _retrieved_stage(built: BuiltModel, generic: ShapeOutcome, kwargs: dict[str, Any], notes: list[str],
                     raises: bool = False) -> ShapeOutcome | None:
    """Stage 3 with the best matches in score order first; where that wire cannot be made, its
    start fails, or it loses most of what the generic templates reached (lost_to_matches),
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
        second = run_fabricable(built, generic, junctions=True,
                                **_again(kwargs, "with the matches that meet their junction bends first"))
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
        third = run_fabricable(dataclasses.replace(built, spec=spec), generic, junctions=False,
                               **_again(kwargs, "with the slots at unbendable bends made straight"))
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
    """T0 pins ({rod, slot, type}) for the slots within d_min of a bend that breaks a limit (or of
    a stretch the wire passes too close to)."""
    from ..fabrication.coils import collapse_coils, rod_coils
    from ..fabrication.polyline_bends import fabrication_problems, merge_collinear

    built, machine = shape.built, template_machine(shape.built.spec)
    pins = []
    for r, (name, pts) in enumerate(zip(built.rod_names, built.rod_points, strict=True)):
        slots = [s for s in shape.slots if s.rod == name]
        coils = rod_coils({"templates": [template_entry(built.spec, s) for s in slots]}, r)
        merged, _ = merge_collinear(collapse_coils(np.asarray(pts, float), coils)[0])
        arc = arc_lengths(pts)
        reach = machine["d_min"] / arc[-1]
        problems = fabrication_problems(merged, math.radians(machine["alpha_max_deg"]), machine["d_min"],
                                        clearance=2 * built.spec["material"]["radius"])
        where = [arc[int(np.argmin(np.linalg.norm(pts - merged[k], axis=1)))] / arc[-1]
                 for vertices, _ in problems for k in vertices]
        for index, slot in enumerate(slots):
            a, b = slot.rest_span or (slot.s_start, slot.s_end)
            if slot.template != "T0" and any(a - reach <= s <= b + reach for s in where):
                pins.append({"rod": name, "slot": index, "type": "T0"})
    return pins


def _buildable(shape: ShapeOutcome) -> bool:
    return result_fabricable(shape.built, shape, shape.stage, [])


def _worst(shape: ShapeOutcome) -> float:
    return float(np.max(shape.stage.evaluation.error_max, initial=0.0))


def _lost(generic: ShapeOutcome, fabricable: ShapeOutcome) -> bool:
    """Whether the fabricable templates lose most of what the generic ones reached (lost_to_matches)."""
    return generic.stage.evaluation is not None and bool(lost_to_matches(generic.stage, fabricable))
