"""The designer's pick among the bending templates the core proposed for a wire section."""

from __future__ import annotations

import json
from typing import Any


def choose_template_alternative(scene: Any, template: int, alternative: int) -> str:
    """Swap template ``template`` with its alternative ``alternative``; return the new type.

    The swap is made in the scene's template list and in the stored result, so saving and
    exporting carry the choice; the former template becomes an alternative (undo-able).
    The choice is also recorded as a template pin (spec ``options.template_pins``), so the next
    design, in Blender or headless from the saved spec, keeps it. When the stored result came
    from a full design (it carries its generic stage), Stage 3 is re-run at once from there
    with the pins (``bendit.pipeline.refine_spec``, synchronous) and the refined wire is
    written back to the scene.
    """
    settings = scene.bendit
    if not 0 <= template < len(settings.templates):
        raise ValueError("Pick a template first")
    item = settings.templates[template]
    if not 0 <= alternative < len(item.alternatives):
        raise ValueError(f"Template {item.name} has no alternative {alternative}")
    alt = item.alternatives[alternative]
    item.type, alt.type = alt.type, item.type
    item.score, alt.score = alt.score, item.score
    item.params_json, alt.params_json = alt.params_json, item.params_json
    alt.name = alt.type
    slot = sum(1 for t in settings.templates[:template] if t.rod == item.rod)
    pin = next((p for p in settings.template_pins if p.rod == item.rod and p.slot == slot), None)
    if pin is None:
        pin = settings.template_pins.add()
        pin.rod, pin.slot = item.rod, slot
    pin.type = pin.name = item.type
    if settings.result_json:
        result = json.loads(settings.result_json)
        if "generic" in result.get("design_state", {}):
            _refine(scene, result)
            return item.type
        rod = next(r for r in result["rods"] if r["name"] == item.rod)
        entry = rod["templates"][slot]
        chosen = entry["alternatives"][alternative]
        for key in ("type", "params", "score"):
            entry[key], chosen[key] = chosen.get(key), entry.get(key)
        settings.result_json = json.dumps(result)
    return item.type


def _refine(scene: Any, result: dict[str, Any]) -> None:
    from ..pipeline import refine_spec
    from .results import apply_result

    pins = [{"rod": p.rod, "slot": p.slot, "type": p.type} for p in scene.bendit.template_pins]
    apply_result(scene, refine_spec(result, pins))
