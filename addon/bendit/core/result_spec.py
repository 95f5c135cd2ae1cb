"""The spec a design result embeds: the designed wire, reloading to the model it was designed as.

Its rods are the final rest polylines, used node for node. Every location (supports, loads,
masses, cable points, markers) is given again as the fraction of the final polyline at the node
the design put it on: the spec's fractions were of the wire before templates, which is longer or
shorter than the designed one, so kept as they were they would land elsewhere (the finger's
markers by 15-30 mm, and `simulate` and `servo` would run another wire). A marker inside a
template keeps its place on the template's chord (`chord`, docs/spec.md).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from ..fabrication.coils import is_coil_entry
from .model_build import BuiltModel


def designed_spec(spec: dict[str, Any], built: BuiltModel, anchors: dict[str, list[float]],
                  tensions: list[dict[str, float]],
                  templates: dict[str, list[dict[str, Any]]] | None = None) -> dict[str, Any]:
    """The spec of the designed wire; ``templates``: the result's per rod, whose coils it lists
    (rods[*].coils), so that simulate and export see them as the bender makes them: the built-in
    coils and the user templates with a coil alike (is_coil_entry)."""
    out = copy.deepcopy(spec)
    for rod, pts in zip(out["rods"], built.rod_points, strict=True):
        rod["points"] = np.asarray(pts, float).tolist()
        coils = [_coil(t) for t in (templates or {}).get(rod["name"], []) if is_coil_entry(t)]
        if coils:
            rod["coils"] = coils
        else:
            rod.pop("coils", None)
        rod["corner_angle_deg"] = 0.0  # every vertex kept,
        rod["segment_length"] = float(np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)))  # none added
    locations = [*out["supports"], *out["loads"], *out["masses"],
                 *(p for pose in out["poses"] for p in pose.get("loads", [])),
                 *(p for c in out["cables"] for p in (c["attach"], *c.get("guides", [])))]
    for location in locations:
        location["s"] = _fraction(built, location["rod"], built.local_node(location["rod"], location["s"]))
    for marker in out["markers"]:
        _place_marker(built, marker)
    for cable in out["cables"]:
        cable["anchor"] = list(anchors.get(cable["name"], cable["anchor"]))
    for pose, t in zip(out["poses"], tensions, strict=True):
        pose["tensions"] = dict(t)
    return out


def _coil(template: dict[str, Any]) -> dict[str, Any]:
    params = template["params"]
    return {"type": template["type"], "s_start": template["s_start"], "s_end": template["s_end"],
            "params": {k: float(params[k]) for k in ("radius", "turns", "pitch")}}


def _fraction(built: BuiltModel, rod: str, local: int) -> float:
    return min(max(float(built.rod_s[built.rod_index(rod)][local]), 0.0), 1.0)  # round-off at the ends


def _local(built: BuiltModel, rod: str, node: int) -> int:
    return list(built.model.rod_nodes(built.rod_index(rod))).index(node)


def _place_marker(built: BuiltModel, marker: dict[str, Any]) -> None:
    name, rod = marker["name"], marker["rod"]
    marker["s"] = _fraction(built, rod, _local(built, rod, built.marker_nodes[name]))
    marker.pop("chord", None)
    if name in built.marker_chords:
        partner, weight = built.marker_chords[name]
        marker["chord"] = {"s": _fraction(built, rod, _local(built, rod, partner)), "weight": float(weight)}
