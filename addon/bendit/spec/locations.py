"""Where a spec puts things on a rod, in the order resampling makes them nodes, and the fine
edges between a clamp and what acts close to it.

Resampling (native/rod/resample.cpp) keeps a node at each location unless it is within a third
of a (local) segment of a point kept before it, so the order is a priority: supports first (a
marker at s = 0.363 had moved a clamp at 0.37 by 0.7 mm), then loads, masses and cable points,
markers last, since they only read a position.

Next to a clamp the edges stay even: the clamp's wall shares (native/model/model.cpp
place_halves) are tuned for equal edges there, and a node 0.7 mm from a clamp on 2 mm edges had
made a cantilever's tip 0.1 % too soft where it had been 0.007 % off. So no location but the
clamp's own is kept within CLAMP_CLEARANCE local segments of a clamp; such a location goes to
the nearest node (spec-v1).

A load, mass, cable point or support within ZONE_REACH segments of a clamp gets a zone of
ZONE_EDGES even edges from the clamp to it. On the rod's own edges a load 1.5 segments from a
clamp had gone to the clamp's rigid edge and vanished (its stress too), and one a few segments
off read the deflection under it 36 %/m^2 low with m edges between it and the wall (9 % at
m = 2; 0.19 % now). Closer than ZONE_NEAREST segments it acts at the wall.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import pairwise
from typing import Any

from .json_values import is_finite

CLAMP_CLEARANCE = 2.0  # local segments either side of a clamp where the edges stay even
ZONE_EDGES = 12  # even edges from a clamp to a location close to it
ZONE_REACH = 12.0  # segments: beyond, the rod's own edges are at least as fine
ZONE_NEAREST = 0.25  # segments: closer, the location acts at the clamp
ZONE_FINEST = 1.0 / 16.0  # of the segment: finer edges would stiffen the solve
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


Zone = tuple[float, float, float]  # s of the clamp, s of the location, edge length (m)


def rod_zones(spec: Any, rod: Any, points: Sequence[Sequence[float]], segment: float) -> list[Zone]:
    """(s of the clamp, s of the location, edge length in m) of each zone of fine edges on
    ``rod`` drawn through ``points``; safe on raw specs (validation counts their edges). A rod
    whose segment is at least its longest edge is taken as drawn (a design result's, whose
    nodes are the designed wire's: simulated again it must reproduce them), and gets none."""
    edges = [math.dist(a, b) for a, b in pairwise(points)]
    if not edges or segment >= max(edges):
        return []
    rod_length = sum(edges)
    on_rod = [(priority, float(p["s"]), p) for priority, p in located(spec)
              if p.get("rod") == rod and is_finite(p.get("s")) and 0 <= p["s"] <= 1]
    clamps = [s for priority, s, p in on_rod if priority == SUPPORT and p.get("type") == "clamp"]
    zones = []
    for priority, s, _ in on_rod:
        for c in clamps if priority != MARKER else []:
            gap = abs(s - c) * rod_length / segment
            if ZONE_NEAREST <= gap < ZONE_REACH:
                zones.append((c, s, segment * max(gap / ZONE_EDGES, ZONE_FINEST)))
    return zones


def rod_locations(spec: dict[str, Any], rod: str, rod_length: float, segment: float,
                  zones: list[Zone]) -> list[float]:
    """The arc-length fractions of a normalised spec's locations on ``rod``, by priority."""
    on_rod = [(priority, p) for priority, p in located(spec) if p["rod"] == rod]
    clamps = [float(p["s"]) for priority, p in on_rod if priority == SUPPORT and p["type"] == "clamp"]

    def clear(s: float) -> bool:
        local = min([fine for a, b, fine in zones if min(a, b) <= s <= max(a, b)], default=segment)
        return all(abs(s - c) * rod_length >= CLAMP_CLEARANCE * local for c in clamps)

    return [float(p["s"]) for priority, p in on_rod if priority == SUPPORT or clear(float(p["s"]))]


def _objects(container: Any, key: str) -> list[dict[str, Any]]:
    items = container.get(key) if isinstance(container, dict) else None
    return [item for item in items if isinstance(item, dict)] if isinstance(items, list) else []
