"""A stand-in for bendit.tracking's per-frame solution: what servo mapping reads of it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Solution:
    frame: int
    tensions: dict[str, float]
    cable_lengths: dict[str, float]
    converged: bool = True
    error_max: float = 0.0
