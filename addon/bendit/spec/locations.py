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


def rod_locations(spec: dict[str, Any], rod: str, rod_length: float, segment: float) -> list[float]:
    """The arc-length fractions of a normalised spec's locations on ``rod``, by priority."""
    def on_rod(points: list[dict[str, Any]]) -> list[float]:
        return [float(p["s"]) for p in points if p["rod"] == rod]

    supports = on_rod(spec["supports"])
    clamps = on_rod([s for s in spec["supports"] if s["type"] == "clamp"])
    others = on_rod([*spec["loads"], *(load for pose in spec["poses"] for load in pose.get("loads", [])),
                     *spec["masses"],
                     *(point for cable in spec["cables"] for point in (cable["attach"], *cable.get("guides", []))),
                     *spec["markers"]])
    clear = CLAMP_CLEARANCE * segment / rod_length
    return supports + [s for s in others if all(abs(s - c) >= clear for c in clamps)]
