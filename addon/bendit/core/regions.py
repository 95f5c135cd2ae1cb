"""Stage 1's output: which stretches of wire must soften (method.md §3).

An edge is labelled when, in any pose, any of its four stiffnesses falls below
(1 - threshold) of the round wire's. Each labelled run of edges grows equally at both
ends to the smallest whole number of templates of end-to-end length l; runs that meet
while growing merge and grow jointly. Lengths are arc lengths along the rest shape. A rod
holds at most floor(length / l) templates (a template is never squeezed), so a rod shorter
than l gets no region.

A cable guide or attachment inside a template moves to the template's nearer end (it cannot
sit on the template's bent wire), which changes the cable's lever arms from what Stage 1
optimised: on curved test wires a guide 10 mm inside left the generic stage at 6.6 mm where
Stage 1 had 1.9 mm (1.4 mm with the guide outside). So each region is then shifted, by whole
slack or with one more template, to put a template end at such a point (``pinned``) where
that still covers its labelled edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SNAP = 1e-3  # m: a guide this close to a template end moves negligibly; the unit of comparison
# Relative to l: a rod this much shorter than n l still holds n templates. Spec coordinates are
# rounded to micrometres, so a 40 mm bone can sum to 39.9999 mm; squeezing two 20 mm templates
# by a few micrometres is far below what a bender holds.
FIT = 1e-4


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
                 template_length: float, pinned: tuple[float, ...] = ()) -> list[Region]:
    """``pinned``: arc positions (m) of cable guides and attachments on the rod."""
    total = float(edge_lengths.sum())
    capacity = math.floor(total / template_length + FIT)
    if capacity == 0:
        return []
    cum = np.concatenate([[0.0], np.cumsum(edge_lengths)])
    runs = [(float(cum[a]), float(cum[b])) for a, b in _runs(labelled)]
    spans = [list(r) for r in runs]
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
    out: list[Region] = []
    for i, (a, b) in enumerate(merged):
        n = max(1, round((b - a) / template_length))
        # The labelled edges it must keep covering (a run longer than the rod's capacity is cut).
        core = [r for r in runs if r[0] < b and a < r[1]]
        covered = (max(a, min(r[0] for r in core)), min(b, max(r[1] for r in core)))
        room = (out[-1].s_end * total if out else 0.0, merged[i + 1][0] if i + 1 < len(merged) else total)
        a, n = _clear_of(a, n, template_length, covered, room, capacity, pinned)
        out.append(Region(rod, a / total, (a + n * template_length) / total, n))
    return out


def _inside(a: float, n: int, length: float, points: tuple[float, ...]) -> float:
    """How far the farthest point strictly inside a template of the run a, a + l, ... lies from
    that template's nearer end."""
    worst = 0.0
    for p in points:
        k = math.floor((p - a) / length)
        if 0 <= k < n:
            worst = max(worst, min(p - a - k * length, a + (k + 1) * length - p))
    return worst


def _clear_of(a: float, n: int, length: float, core: tuple[float, float], room: tuple[float, float],
              capacity: int, pinned: tuple[float, ...]) -> tuple[float, int]:
    """The start and count of a run of n (or n + 1) templates that covers ``core`` within
    ``room``, with a template end at each pinned point if it can (else the nearest)."""
    if _inside(a, n, length, pinned) <= SNAP:
        return a, n

    def key(start: float, count: int) -> tuple[int, int, float, float, int]:
        return round(_inside(start, count, length, pinned) / SNAP), count - n, abs(start - a), start, count

    best = key(a, n)
    for count in (n, n + 1):
        if count > capacity or room[1] - room[0] < (count - FIT) * length:
            continue
        starts = [p - k * length for p in pinned for k in range(count + 1)]
        for start in starts:
            end = start + count * length
            inside_room = room[0] - 1e-12 <= start and end <= room[1] + 1e-12
            if not inside_room or start > core[0] + 1e-12 or end < core[1] - 1e-12:
                continue
            best = min(best, key(start, count))
    return best[3], best[4]
