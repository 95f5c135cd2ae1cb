"""Where a spec puts things on a rod, in the order resampling makes them nodes.

Resampling (native/rod/resample.cpp) keeps a node at each location unless it is within a third
of a segment of a point kept before it, so the order is a priority: supports first (a marker at
s = 0.363 had moved a clamp at 0.37 by 0.7 mm), then loads, masses and cable points, markers
last, since they only read a position. Next to a clamp the edges stay even: the clamp's wall
shares (native/model/model.cpp place_halves) are tuned for equal edges there, and a node 0.7 mm
from a clamp on 2 mm edges had made a cantilever's tip 0.1 % too soft where it had been 0.007 %
off. So no location but the clamp's own is kept within CLAMP_CLEARANCE segments of a clamp; such
a location goes to the nearest node (spec-v1).
"""

from __future__ import annotations

from typing import Any

CLAMP_CLEARANCE = 2.0  # segments either side of a clamp where the edges stay even
SUPPORT, PLACED, MARKER = 0, 1, 2  # the priorities


def located(spec: Any) -> list[tuple[int, dict[str, Any]]]:
    """(priority, location) of every location of a spec, normalised or raw (what is not an
    object is skipped: validation reports it): supports, then loads (also a pose's), masses and
    cable attachments and guides, then markers."""
    cables = _objects(spec, "cables")
    placed = [*_objects(spec, "loads"),
              *(load for pose in _objects(spec, "poses") for load in _objects(pose, "loads")),
              *_objects(spec, "masses"),
              *(p for c in cables for p in (c.get("attach"), *_objects(c, "guides")) if isinstance(p, dict))]
    return ([(SUPPORT, p) for p in _objects(spec, "supports")] + [(PLACED, p) for p in placed]
            + [(MARKER, p) for p in _objects(spec, "markers")])


def rod_locations(spec: dict[str, Any], rod: str, rod_length: float, segment: float) -> list[float]:
    """The arc-length fractions of a normalised spec's locations on ``rod``, by priority."""
    on_rod = [(priority, p) for priority, p in located(spec) if p["rod"] == rod]
    clamps = [float(p["s"]) for priority, p in on_rod if priority == SUPPORT and p["type"] == "clamp"]
    clear = CLAMP_CLEARANCE * segment / rod_length
    return [float(p["s"]) for priority, p in on_rod
            if priority == SUPPORT or all(abs(float(p["s"]) - c) >= clear for c in clamps)]


def _objects(container: Any, key: str) -> list[dict[str, Any]]:
    items = container.get(key) if isinstance(container, dict) else None
    return [item for item in items if isinstance(item, dict)] if isinstance(items, list) else []
