"""Script arguments checked before the scene changes, with a ValueError that names them:
Blender's properties would clamp a bad value silently, or raise a TypeError naming none."""

from __future__ import annotations

import math
from numbers import Integral, Real
from typing import Any


def number(where: str, value: Any) -> float:
    """A real number (not a bool, not text)."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ValueError(f"{where}: must be a number, got {value!r}")
    return float(value)


def fraction(where: str, value: Any) -> float:
    """An arc-length fraction in [0, 1]."""
    s = number(where, value)
    if not 0.0 <= s <= 1.0:
        raise ValueError(f"{where}: must be in [0, 1], got {value!r}")
    return s


def count(where: str, value: Any, least: int = 1) -> int:
    """A whole number of at least ``least`` (an int, or a float without a fraction)."""
    whole = isinstance(value, Integral) or (isinstance(value, Real) and math.isfinite(value)
                                            and float(value).is_integer())
    if isinstance(value, bool) or not whole or value < least:
        raise ValueError(f"{where}: must be a whole number >= {least}, got {value!r}")
    return int(value)


def index(where: str, value: Any) -> int:
    """An index into a list: an int from 0 (not a bool, not text)."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 0:
        raise ValueError(f"{where}: must be an index (a whole number from 0), got {value!r}")
    return int(value)


def vector3(where: str, value: Any, units: str = "") -> tuple[float, float, float]:
    """Three finite real numbers (a Vector, a tuple, an array; not text)."""
    items = [] if isinstance(value, str) or not hasattr(value, "__iter__") else list(value)
    if len(items) != 3 or any(isinstance(c, bool) or not isinstance(c, Real) or not math.isfinite(c)
                              for c in items):
        raise ValueError(f"{where}: needs 3 finite numbers{units}, got {value!r}")
    return float(items[0]), float(items[1]), float(items[2])


def name(where: str, value: Any) -> str:
    """A non-empty name (Blender would make "" into ".001")."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"{where}: must be a non-empty name, got {value!r}")
    return value
