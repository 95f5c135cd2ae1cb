"""Stage 1's output: which stretches of wire must soften (method.md §3).

An edge is labelled when, in any pose, any of its four stiffnesses falls below
(1 - threshold) of the round wire's. Each labelled run of edges grows equally at both
ends to the smallest whole number of templates of end-to-end length l; runs that meet
while growing merge and grow jointly. Lengths are arc lengths along the rest shape. A rod
holds at most floor(length / l) templates (a template is never squeezed), so a rod shorter
than l gets no region.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Region:
    rod: str
    s_start: float
    s_end: float
    templates: int


def labelled_edges(stiffness_ratio: np.ndarray, threshold: float) -> np.ndarray:
    """stiffness_ratio: (poses, edges, 4) of p / p_hat. Returns a bool per edge."""
    return (stiffness_ratio < 1 - threshold).any(axis=(0, 2))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    runs, start = [], None
    for i, m in enumerate([*mask, False]):
        if m and start is None:
            start = i
        elif not m and start is not None:
            runs.append((start, i))
            start = None
    return runs


def grow_regions(rod: str, edge_lengths: np.ndarray, labelled: np.ndarray,
                 template_length: float) -> list[Region]:
    total = float(edge_lengths.sum())
    capacity = math.floor(total / template_length + 1e-6)  # a chord of exactly n l may sum to a hair less
    if capacity == 0:
        return []
    cum = np.concatenate([[0.0], np.cumsum(edge_lengths)])
    spans = [[cum[a], cum[b]] for a, b in _runs(labelled)]
    merged: list[list[float]] = []
    changed = True
    while changed:
        changed = False
        grown = []
        for a, b in spans:
            n = min(capacity, max(1, math.ceil((b - a) / template_length - 1e-9)))
            pad = (n * template_length - (b - a)) / 2
            a, b = a - pad, b + pad
            # Keep inside the rod by shifting, not shrinking.
            if a < 0:
                a, b = 0.0, b - a
            if b > total:
                a, b = max(0.0, a - (b - total)), total
            grown.append([a, b])
        merged = []
        for a, b in sorted(grown):
            if merged and a < merged[-1][1] - 1e-12:
                merged[-1][1] = max(merged[-1][1], b)
                changed = True
            else:
                merged.append([a, b])
        spans = merged
    return [Region(rod, a / total, b / total,
                   max(1, round((b - a) / template_length)))
            for a, b in merged]
