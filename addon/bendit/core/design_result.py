"""A design's spec-v1 result: its poses as accepted, its rods and templates, whether a bender can
make its wire, and the state a refinement starts from."""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

import numpy as np

from .. import _native
from .equilibrium import PoseSolution, solve_pose
from .model_build import BuiltModel
from .rest_shape import placed_limits
from .result import pose_entry, rods_entry, summary, unstable_notes
from .result_spec import designed_spec
from .stages import StageOutcome
from .template_stages import ShapeOutcome, SlotResult, template_machine


@dataclasses.dataclass
class _Accepted:
    """Report of an equilibrium the optimiser accepted (it keeps converged ones only), with
    its stability as a solve from it finds."""

    stable: bool = True
    neutral: bool = False
    turns: bool = False
    converged: bool = True
    load_reached: float = 1.0  # an accepted equilibrium carries the full loads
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


def template_problems(spec: dict[str, Any], slots: list[SlotResult]) -> list[str]:
    """Each template checked at its size before placing, against the limits its placing scale
    divides (so the placed shape meets the machine's own)."""
    from ..templates import get_template

    machine = template_machine(spec)
    return [f"rod '{slot.rod}' template {slot.template} at s={slot.s_start:.3f}: {p}" for slot in slots
            for p in get_template(slot.template).check(
                {k: v for k, v in slot.values.items() if k != "theta"}, placed_limits(machine, slot.scale))]


def result_fabricable(built: BuiltModel, shape: ShapeOutcome | None, final: StageOutcome,
                      notes: list[str]) -> bool:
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
    against the machine (a coil's stretch as its chord), and no two stretches closer than the
    wire's diameter; each problem goes to ``notes``."""
    from ..fabrication.coils import collapse_coils, rod_coils
    from ..fabrication.polyline_bends import fabrication_problems, merge_collinear

    machine = template_machine(built.spec)
    problems = template_problems(built.spec, slots)
    notes += problems
    ok = not problems
    for r, (name, pts) in enumerate(zip(built.rod_names, built.rod_points, strict=True)):
        # The machine bends a coil's stretch as its straight chord; the helix is wound by hand.
        listed = [template_entry(built.spec, s) for s in slots if s.rod == name] or spec_coils(built.spec, r)
        coils = rod_coils({"templates": listed}, r)
        chords, _ = collapse_coils(np.asarray(pts, float), coils)
        merged, _ = merge_collinear(chords)
        found = fabrication_problems(merged, math.radians(machine["alpha_max_deg"]), machine["d_min"],
                                     clearance=2 * built.spec["material"]["radius"])
        notes += [f"rod '{name}': {message}" for _, message in found]
        ok = ok and not found
    return ok


def design_state(spec: dict[str, Any], generic: ShapeOutcome | None) -> dict[str, Any]:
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


def template_entry(spec: dict[str, Any], slot: SlotResult) -> dict[str, Any]:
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


def assemble_result(spec: dict[str, Any], built: BuiltModel, outcomes: list[StageOutcome],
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
        rod["templates"] = [template_entry(built.spec, s) for s in (shape.slots if shape else [])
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
        "summary": {**summary(poses), "fabricable": result_fabricable(built, shape, final, notes),
                    "stage": final.name},
        "stages": [o.record() for o in outcomes],
        "notes": notes,
        "spec": result_spec,
    }
