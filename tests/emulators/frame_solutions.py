"""A stand-in for bendit.tracking's per-frame solution: what servo mapping reads of it."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Solution:
    frame: int
    tensions: dict[str, float]
    cable_lengths: dict[str, float]
    converged: bool = True
    error_max: float = 0.0
    errors: dict[str, float] = field(default_factory=dict)
