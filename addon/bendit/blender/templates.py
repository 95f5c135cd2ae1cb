"""The designer's pick among the bending templates the core proposed for a wire section."""

from __future__ import annotations

import json
from typing import Any


def choose_template_alternative(scene: Any, template: int, alternative: int) -> str:
    """Swap template ``template`` with its alternative ``alternative``; return the new type.

    The swap is made in the scene's template list and in the stored result, so saving and
    exporting carry the choice; the former template becomes an alternative (undo-able).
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
    if settings.result_json:
        result = json.loads(settings.result_json)
        rank = sum(1 for t in settings.templates[:template] if t.rod == item.rod)
        rod = next(r for r in result["rods"] if r["name"] == item.rod)
        entry = rod["templates"][rank]
        chosen = entry["alternatives"][alternative]
        for key in ("type", "params", "score"):
            entry[key], chosen[key] = chosen.get(key), entry.get(key)
        settings.result_json = json.dumps(result)
    return item.type
