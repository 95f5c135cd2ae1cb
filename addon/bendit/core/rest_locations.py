"""Locations on a rod (``rod`` + arc fraction ``s``) kept in place when its polyline changes.

The rest shape a bender can make cuts corners sharper than alpha_max (design_run): the wire
gets shorter, so the same fraction would name another point. Each location moves instead to
the point of the new polyline nearest to where it was.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from ..polyline import nearest_fraction, point_at_fraction


def _locations(spec: dict[str, Any]) -> Iterator[dict[str, Any]]:
    """Every object of the spec that names a place on a rod (``rod`` and ``s``)."""
    for key in ("supports", "loads", "masses", "markers"):
        yield from spec.get(key, [])
    for cable in spec.get("cables", []):
        yield cable["attach"]
        yield from cable.get("guides", [])
    for pose in spec.get("poses", []):
        yield from pose.get("loads", [])


def keep_locations(spec: dict[str, Any], rod: str, before: np.ndarray, after: np.ndarray) -> None:
    """Re-express, in place, the fractions of ``spec``'s locations on ``rod`` from polyline
    ``before`` to ``after`` (a marker's chord point and the rod's coils too). The ends stay ends."""
    if before.shape == after.shape and np.array_equal(before, after):
        return
    before_points, after_points = before.tolist(), after.tolist()

    def moved(s: float) -> float:
        if s in (0.0, 1.0):
            return s
        return nearest_fraction(after_points, point_at_fraction(before_points, s))[0]

    for place in _locations(spec):
        if place.get("rod") != rod:
            continue
        place["s"] = moved(float(place["s"]))
        if "chord" in place:
            place["chord"]["s"] = moved(float(place["chord"]["s"]))
    for coil in next(r for r in spec["rods"] if r["name"] == rod).get("coils", []):
        coil["s_start"], coil["s_end"] = moved(float(coil["s_start"])), moved(float(coil["s_end"]))
