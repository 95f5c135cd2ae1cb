"""The rest shape a design starts from (method.md §6): what a bender can make of the spec's wire."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from .rest_locations import keep_locations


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


def _thinned(name: str, points: np.ndarray, d_min: float, clearance: float, notes: list[str]) -> np.ndarray:
    """``points`` thinned to bends d_min apart, unless that makes a wire clear of itself pass
    closer than ``clearance`` to itself (a spiral whose turns are closer than d_min: its chords
    cut across the next turn), which would have every stage optimise a wire through itself."""
    from ..fabrication.clearance import close_passes

    thinned = _space_bends(points, d_min)
    crossing = close_passes(thinned, clearance)
    if not crossing or close_passes(points, clearance):
        return thinned
    closest = min(distance for _, _, distance, _, _ in crossing)
    notes.append(f"rod '{name}': its vertices were kept as drawn: thinned to bends d_min {d_min * 1e3:.2f} mm "
                 f"apart it would pass {closest * 1e3:.2f} mm from itself (the wire's diameter is "
                 f"{clearance * 1e3:.2f} mm); its bends closer than d_min cannot be made")
    return points


def prepare_input(spec: dict[str, Any], notes: list[str]) -> dict[str, Any]:
    """The rest shape a bender can make (method.md §6): corners sharper than alpha_max become
    chains of d_min segments, vertices of densely sampled curves are thinned to d_min apart
    (unless that makes the wire pass through itself: _thinned), and only those vertices bend.
    Markers, supports, loads and cable points keep their places."""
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
        after = _thinned(rod["name"], np.asarray(pts, float), machine["d_min"], 2 * spec["material"]["radius"],
                         notes)
        rod["points"] = after.tolist()
        keep_locations(out, rod["name"], before, after)  # a cut corner shortens the wire
        # Bends only at these vertices: resampling keeps every one and subdivides the straights
        # (cutting corners would put bends at every node, closer than d_min).
        rod["corner_angle_deg"] = 0.0
    return out
