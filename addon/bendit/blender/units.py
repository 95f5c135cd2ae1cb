"""Scene units to SI: 1 Blender unit is ``unit_settings.scale_length`` metres."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


def metres_per_unit(scene: Any) -> float:
    # Stored as float32: 0.001 reads back as 0.0010000000475; 7 digits recover what was typed.
    return float(f"{scene.unit_settings.scale_length:.7g}")


def to_si(scene: Any, vector: Iterable[float]) -> list[float]:
    k = metres_per_unit(scene)
    return [float(c) * k for c in vector]


def from_si(scene: Any, vector: Iterable[float]) -> list[float]:
    k = metres_per_unit(scene)
    return [float(c) / k for c in vector]
