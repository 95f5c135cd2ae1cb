"""Stage 1's output: which stretches of wire must soften (method.md §3).

An edge is labelled when, in any pose, any of its four stiffnesses falls below
(1 - threshold) of the round wire's. Each labelled run of edges grows equally at both
ends to the smallest whole number of templates of end-to-end length l; runs that meet
while growing merge and grow jointly. Lengths are arc lengths along the rest shape. A rod
(or a piece of it between corners, below) holds at most floor(length / l + FIT) templates
(squeezed by micrometres at most), so one shorter than l gets no region.

A cable guide or attachment inside a template sits on the template point nearest to it
(rest_shape.py), on bent wire that moves with the template's shape; on straight wire it is
simpler to fit and stays where Stage 1 had it. So each region is then shifted, by whole slack
or with one more template, to put a template end at such a point (``pinned``) where that
still covers its labelled edges.

A template never straddles a corner of the rest shape (a node turning by CORNER_DEG or more and
by most of the turning within l/2, with room for a template on either side: corner_nodes):
along its chord it would cut the corner off. A rod
with corners grows its regions piece by piece between them, each piece holding whole
templates, as if the corners were joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

SNAP = 1e-3  # m: a guide this close to a template end moves negligibly; the unit of comparison
# Relative to l: a rod this much shorter than n l still holds n templates. Spec coordinates are
# rounded to micrometres, so a 40 mm bone can sum to 39.9999 mm; squeezing two 20 mm templates
# by a few micrometres is far below what a bender holds.
FIT = 1e-4
# Across a corner of angle φ a template's chord strays up to l/2 tan(φ/2) from the wire:
# 1.3 mm at 15° on l = 20 mm, the spec's default corner_angle_deg.
CORNER_DEG = 15.0
CORNER_SHARE = 0.5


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


def turns_deg(points: np.ndarray) -> np.ndarray:
    """Turning angle (degrees) of a polyline at each of its interior nodes."""
    d = np.diff(points, axis=0)
    u = d / np.linalg.norm(d, axis=1)[:, None]
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", u[:-1], u[1:]), -1.0, 1.0)))


def corner_nodes(points: np.ndarray, template_length: float) -> tuple[int, ...]:
    """Interior nodes of a polyline where it turns by at least CORNER_DEG, and by at least
    CORNER_SHARE of all its turning within l/2 of the node (a corner), sharpest first, each
    taken only if it leaves at least l of wire on either side up to the corners already taken:
    a zigzag's corners every few millimetres would otherwise leave no room for any template."""
    length = np.linalg.norm(np.diff(points, axis=0), axis=1)
    turn = turns_deg(points)
    arc = np.concatenate([[0.0], np.cumsum(length)])
    taken = [0, len(points) - 1]
    # A corner holds most of the turning within l/2 of it: a smooth curve given by coarse
    # points turns by 20° at each of them without any being a joint.
    node_arc, turned = arc[1:-1], np.concatenate([[0.0], np.cumsum(turn)])
    near = (turned[np.searchsorted(node_arc, node_arc + template_length / 2, side="right")]
            - turned[np.searchsorted(node_arc, node_arc - template_length / 2, side="left")])
    sharp = np.flatnonzero((turn >= CORNER_DEG) & (turn >= CORNER_SHARE * near))
    for node in (sharp[np.argsort(-turn[sharp], kind="stable")] + 1).tolist():
        k = int(np.searchsorted(taken, node))
        if min(arc[node] - arc[taken[k - 1]], arc[taken[k]] - arc[node]) >= (1 - FIT) * template_length:
            taken.insert(k, node)
    return tuple(taken[1:-1])


def grow_regions(rod: str, edge_lengths: np.ndarray, labelled: np.ndarray, template_length: float,
                 pinned: tuple[float, ...] = (), corners: tuple[int, ...] = ()) -> list[Region]:
    """``pinned``: arc positions (m) of cable guides and attachments on the rod; ``corners``:
    nodes (corner_nodes) no template may straddle, so the rod grows regions piece by piece."""
    total = float(edge_lengths.sum())
    cum = np.concatenate([[0.0], np.cumsum(edge_lengths)])
    out = []
    for first, last in pairwise([0, *sorted(set(corners)), len(edge_lengths)]):
        a0, length = float(cum[first]), float(cum[last] - cum[first])
        inside = tuple(p - a0 for p in pinned if a0 - SNAP <= p <= a0 + length + SNAP)
        for a, n in _grow_piece(edge_lengths[first:last], labelled[first:last], template_length, inside):
            out.append(Region(rod, (a0 + a) / total, (a0 + a + n * template_length) / total, n))
    return out


def _grow_piece(edge_lengths: np.ndarray, labelled: np.ndarray, template_length: float,
                pinned: tuple[float, ...]) -> list[tuple[float, int]]:
    """The start (m) and template count of each region on a stretch without corners."""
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
            if n * template_length < b - a:  # more than the piece holds: the most labelled part
                a = _densest_window(a, b, n * template_length, runs)
                b = a + n * template_length
            else:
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
    out: list[tuple[float, int]] = []
    for i, (a, b) in enumerate(merged):
        n = max(1, round((b - a) / template_length))
        # The labelled edges it must keep covering (a run longer than the rod's capacity is cut).
        core = [r for r in runs if r[0] < b and a < r[1]]
        covered = (max(a, min(r[0] for r in core)), min(b, max(r[1] for r in core)))
        room = (out[-1][0] + out[-1][1] * template_length if out else 0.0,
                merged[i + 1][0] if i + 1 < len(merged) else total)
        out.append(_clear_of(a, n, template_length, covered, room, capacity, pinned))
    return out


def _densest_window(a: float, b: float, width: float, runs: list[tuple[float, float]]) -> float:
    """The start of the window of ``width`` inside [a, b] that covers the most labelled length
    (the centred one among equals): runs merged while growing can lie further apart than the
    piece's templates reach, and a centred window could then miss all of them."""
    def covered(start: float) -> float:
        return sum(max(0.0, min(r1, start + width) - max(r0, start)) for r0, r1 in runs)

    centred = 0.5 * (a + b - width)
    starts = [centred, a, b - width] + [x for r0, r1 in runs for x in (r0, r1 - width)]
    starts = [min(max(x, a), b - width) for x in starts]
    return max(starts, key=lambda x: (round(covered(x) / width, 9), -abs(x - centred)))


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
            inside_room = room[0] - 1e-12 <= start and end <= room[1] + FIT * length
            if not inside_room or start > core[0] + 1e-12 or end < core[1] - 1e-12:
                continue
            best = min(best, key(start, count))
    return best[3], best[4]
