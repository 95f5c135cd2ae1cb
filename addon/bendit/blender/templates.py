"""The designer's pick among the bending templates the core proposed for a wire section.

A pick is read from the scene first (:func:`plan_choice`, nothing changed), refined where it
can be (:func:`bendit.blender.core.refine`, no bpy: a worker thread may run it) and only then
written into the scene (:func:`apply_choice`), so a failed or cancelled refinement leaves the
scene as it was.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from . import arguments, core, exports, results, selection


@dataclass(frozen=True)
class Choice:
    """A pick of alternative ``alternative`` for template ``template``, read from the scene."""

    template: int
    alternative: int
    rod: str
    slot: int
    type: str
    # Every template pin once the pick is made (the pick replaces a pin on its slot).
    pins: list[dict[str, Any]]
    # The stored result to re-run Stage 3 from (it came from a full design), else None.
    refine_from: dict[str, Any] | None
    # The stored result (JSON) with the two types swapped, for a pick that is not refined.
    swapped: str | None
    # What the user should know about the pick ("" for nothing).
    note: str = ""


# Parameters in radians (shown in degrees); the others are lengths in metres, but for a count.
_ANGLES = {"a", "phi", "theta", "alpha"}
_COUNTS = {"turns"}


def params_text(params_json: str) -> str:
    """A template's parameters as the list rows show them: "a 60° s 7 mm w 4.8 mm"."""
    try:
        params = json.loads(params_json) if params_json else {}
    except json.JSONDecodeError:
        return ""
    if not isinstance(params, dict):
        return ""
    return " ".join(f"{key} {_shown(key, value)}" for key, value in params.items()
                    if isinstance(value, int | float) and not isinstance(value, bool))


def _shown(key: str, value: float) -> str:
    if key in _ANGLES:
        return f"{math.degrees(value):.3g}°"
    return f"{value:.3g}" if key in _COUNTS else f"{value * 1e3:.3g} mm"


def is_itself(item: Any, alternative: Any) -> bool:
    """Whether an alternative is the template's own retrieved instance (the core lists it too):
    its type and similarity score, which the template keeps while its parameters are refined."""
    return alternative.type == item.type and alternative.score == item.score


def plan_choice(scene: Any, template: int, alternative: int) -> Choice:
    """The pick, checked (ValueError naming what is wrong); the scene is not changed."""
    settings = scene.bendit
    if not 0 <= template < len(settings.templates):
        raise ValueError(f"No template {template}: {_valid('templates', len(settings.templates))}"
                         + ("" if settings.templates else " (run Design first)"))
    item = settings.templates[template]
    if not 0 <= alternative < len(item.alternatives):
        raise ValueError(f"Template {item.name} has no alternative {alternative}: "
                         f"{_valid('alternatives', len(item.alternatives))}")
    picked = item.alternatives[alternative]
    if is_itself(item, picked):
        raise ValueError(f"Alternative {alternative} of template {item.name} is the template itself: pick another")
    chosen = picked.type
    slot = sum(1 for t in settings.templates[:template] if t.rod == item.rod)
    pins = [{"rod": p.rod, "slot": p.slot, "type": p.type} for p in settings.template_pins
            if (p.rod, p.slot) != (item.rod, slot)]
    pins.append({"rod": item.rod, "slot": slot, "type": chosen})
    result = exports.stored_result(scene) if settings.result_json else None
    state = result.get("design_state") if result else None
    refine_from = result if isinstance(state, dict) and "generic" in state else None
    swapped = _swapped(result, item.rod, slot, alternative) if result else None
    note = _refined_type_note(item, alternative) if refine_from is not None else ""
    return Choice(template, alternative, item.rod, slot, chosen, pins, refine_from, swapped, note)


def _valid(what: str, count: int) -> str:
    """The indices a list of ``count`` takes, for a message naming one out of range."""
    return f"{what} are 0 to {count - 1}" if count else f"there are no {what}"


def _refined_type_note(item: Any, alternative: int) -> str:
    """A refinement pins the slot's type only (spec ``template_pins``: no parameters), so Stage 3
    fits the best template of that type again: a pick of the template's own type changes nothing
    (refused), and alternatives of one type give the same refinement (said)."""
    chosen = item.alternatives[alternative].type
    if chosen == item.type:
        raise ValueError(f"Template {item.name} is a {chosen} already, and Use Alternative re-runs Stage 3 "
                         f"with the slot pinned to a type, not to one {chosen}'s parameters: pick another type")
    others = [i for i, a in enumerate(item.alternatives) if a.type == chosen and i != alternative]
    if not others:
        return ""
    same = ", ".join(map(str, sorted([alternative, *others])))
    return (f"Stage 3 fitted the best {chosen} it could: alternatives {same} are all {chosen}, "
            "and give the same refinement")


def _swapped(result: dict[str, Any], rod_name: str, slot: int, alternative: int) -> str:
    """``result`` as JSON with template ``slot`` of ``rod_name`` and its alternative swapped."""
    out = json.loads(json.dumps(result))
    rod = next((r for r in out["rods"] if isinstance(r, dict) and r.get("name") == rod_name), None)
    try:
        entry = rod["templates"][slot]  # type: ignore[index]
        picked = entry["alternatives"][alternative]
        for key in ("type", "params", "score"):
            entry[key], picked[key] = picked.get(key), entry.get(key)
    except (TypeError, KeyError, IndexError, AttributeError):
        raise ValueError(f"The stored result has no alternative {alternative} of template {slot} on "
                         f"rod {rod_name}: run Design again") from None
    return json.dumps(out)


def refine(choice: Choice, progress: core.Progress | None = None, cancel: Any = None) -> dict[str, Any]:
    """Stage 3 again from the stored result with the pick pinned (blocking; no bpy)."""
    if choice.refine_from is None:
        raise ValueError("The stored result has no generic stage to refine from")
    return core.refine(choice.refine_from, choice.pins, progress=progress, cancel=cancel)


def apply_choice(scene: Any, choice: Choice, refined: dict[str, Any] | None = None) -> str:
    """Write the pick into the scene; return the chosen type.

    With ``refined`` (the refinement's result) the wire, templates and stored result are
    replaced by it; without, the two types swap places in the template list and the stored
    result (the former becoming the alternative). Either way the pick is pinned.
    """
    settings = scene.bendit
    if refined is not None:
        results.apply_result(scene, refined)
    else:
        _swap(settings, choice)
    pin = next((p for p in settings.template_pins
                if p.rod == choice.rod and p.slot == choice.slot), None)
    if pin is None:
        pin = settings.template_pins.add()
        pin.rod, pin.slot = choice.rod, choice.slot
    pin.type = pin.name = choice.type
    return choice.type


def _swap(settings: Any, choice: Choice) -> None:
    item = settings.templates[choice.template]
    alt = item.alternatives[choice.alternative]
    item.type, alt.type = alt.type, item.type
    item.score, alt.score = alt.score, item.score
    item.params_json, alt.params_json = alt.params_json, item.params_json
    alt.name = alt.type
    item.name = results.template_label(item.rod, item.type, item.s_start, item.s_end)
    if choice.swapped is not None:
        settings.result_json = choice.swapped


def choose_template_alternative(scene: Any, template: int, alternative: int) -> str:
    """Swap template ``template`` with its alternative ``alternative``; return the new type.

    The swap is made in the scene's template list and in the stored result, so saving and
    exporting carry the choice; the former template becomes an alternative (undo-able).
    The choice is also recorded as a template pin (spec ``options.template_pins``), so the next
    design, in Blender or headless from the saved spec, keeps it. When the stored result came
    from a full design (it carries its generic stage), Stage 3 is re-run first from there with
    the pins (synchronous, a few seconds) and the refined wire is written back to the scene;
    if the refinement fails (CoreMissing, RuntimeError, ValueError) the scene is unchanged.
    """
    scene = selection.scene_or_context(scene)
    choice = plan_choice(scene, arguments.index("template", template), arguments.index("alternative", alternative))
    refined = refine(choice) if choice.refine_from is not None else None
    return apply_choice(scene, choice, refined)
