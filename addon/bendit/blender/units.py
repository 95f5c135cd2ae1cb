"""Scene units to SI: 1 Blender unit is ``unit_settings.scale_length`` metres."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


def as_typed(value: float) -> float:
    """A float32 property as typed: 0.001 reads back as 0.0010000000475; 7 digits recover it."""
    return float(f"{value:.7g}")


def metres_per_unit(scene: Any) -> float:
    return as_typed(scene.unit_settings.scale_length)


def acceleration_to_si(scene: Any, vector: Iterable[float]) -> list[float]:
    """An acceleration in scene units (BU/s², as ``scene.gravity``: Blender shows it times the
    unit scale, so -9.81 m/s² typed in a millimetre scene is stored as -9810) in m/s²."""
    k = metres_per_unit(scene)
    return [as_typed(c) * k for c in vector]


def to_si(scene: Any, vector: Iterable[float]) -> list[float]:
    k = metres_per_unit(scene)
    return [float(c) * k for c in vector]


def from_si(scene: Any, vector: Iterable[float]) -> list[float]:
    k = metres_per_unit(scene)
    return [float(c) / k for c in vector]
