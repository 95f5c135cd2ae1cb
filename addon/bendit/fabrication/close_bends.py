"""Two bends closer than d_min made buildable (method.md §6): where a template's end bend and
the next bend (the wire's, or the next template's across a bent junction) leave a straight
shorter than d_min between them, they are joined into one bend at the straights' crossing, or
pushed d_min apart along the wire; the rest of the polyline stays where it was."""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

from .geometry import Points, edge_lengths, turning_angle
from .polyline_bends import ANGLE_SLACK, LENGTH_SLACK, STRAIGHT_ANGLE, bend_angles


def _closest_points(a: np.ndarray, p: np.ndarray, q: np.ndarray,
                    b: np.ndarray) -> tuple[float, np.ndarray, np.ndarray] | None:
    """The closest points x = a + s (p − a) and y of the lines a→p and b→q, with s; None for
    parallel lines."""
    u, v = p - a, q - b
    w = np.cross(u, v)
    if np.linalg.norm(w) < 1e-9 * np.linalg.norm(u) * np.linalg.norm(v):
        return None
    d = b - a
    s = np.dot(np.cross(d, v), w) / np.dot(w, w)
    t = np.dot(np.cross(d, u), w) / np.dot(w, w)
    return float(s), a + s * u, b + t * v


def _within(c: np.ndarray, p: np.ndarray, q: np.ndarray, reach: float) -> bool:
    return max(np.linalg.norm(c - p), np.linalg.norm(c - q)) <= reach


def _corner_candidates(a: np.ndarray, p: np.ndarray, q: np.ndarray, b: np.ndarray,
                       reach: float) -> list[np.ndarray]:
    """Where the joined bend of p and q may sit, best first: where the straight a→p, extended,
    meets the straight b→q (both keep their directions, and so do the bends at a and b); for
    lines that pass each other (the two bends in different planes, as two templates in series
    rotated apart), the closest point on either line, which keeps that line's direction and
    turns the other straight a little; last the midpoint of p and q. A point farther than
    ``reach`` from p or q is no candidate."""
    middle = 0.5 * (p + q)
    closest = _closest_points(a, p, q, b)
    if closest is None:
        return [middle]  # parallel: no corner to meet at
    _, x, y = closest
    near = [c for c in (x, y) if _within(c, p, q, reach)]
    if np.linalg.norm(x - y) <= 1e-6 * reach:
        near = near[:1]  # they meet: a planar corner
    return [*near, middle]


def merge_close_bends(points: Points, alpha_max: float, d_min: float,
                      frozen: Collection[tuple[int, int]] = ()) -> tuple[Points, int]:
    """Join each pair of bends closer than d_min into one bend, shortest straight first, where
    the joined bend stays within α_max; the number of points is kept (design models keep their
    node layout).

    The joined bend sits where the straights on either side, extended, meet (their directions,
    and so the neighbouring bends' angles, are kept); where they pass each other, at the
    closest point of one of them; else at the short straight's midpoint (_corner_candidates:
    the first that keeps every bend within α_max). The points between the neighbouring bends are spread evenly, in
    their count, over the two new straights. Bends at vertices inside a ``frozen`` (first,
    last) range (a coil's helix, wound by hand) are left alone, and so is a joined bend (joins
    do not chain); but a bend at a frozen range's end joins the next bend outside it, the
    range's chord standing for its straight (the machine bends a coil's chord): where the
    chord, extended, meets the straight beyond that bend, else at the range's end. A pair that
    cannot be joined within α_max (a hairpin's legs) gets its straight stretched to d_min
    instead (_lengthen), and so does one whose joined bend would leave less than d_min to the
    bend beyond (_join); that also counts as a join. Returns the points and the number of joins.
    """
    pts = np.array(points, float)
    joins = 0
    frozen = list(frozen)
    while True:
        angles = bend_angles(pts)
        bends = [0, *[k for k, a in enumerate(angles, start=1) if a >= STRAIGHT_ANGLE], len(pts) - 1]
        lengths = edge_lengths(pts)
        straights = [float(lengths[bends[i]:bends[i + 1]].sum()) for i in range(len(bends) - 1)]
        straightened = _straighten(pts, bends, straights, frozen, alpha_max, d_min)
        if straightened is not None:
            pts, joins = straightened, joins + 1
            continue
        short = sorted((straights[i], i) for i in range(1, len(bends) - 2) if straights[i] < d_min - LENGTH_SLACK)
        for _, i in short:
            around = bends[i - 1], bends[i], bends[i + 1], bends[i + 2]
            joined = _join(pts, *around, frozen, alpha_max, d_min)
            if joined is not None:
                pts, corner = joined
                joins += 1
                frozen.append((corner, corner))  # a joined bend is not joined again: no drift
                break
            lengthened = _lengthen(pts, *around, frozen, alpha_max, d_min)
            if lengthened is not None:
                pts, joins = lengthened, joins + 1
                frozen += [(around[1], around[1]), (around[2], around[2])]
                break
        else:
            return pts, joins


def _straighten(pts: np.ndarray, bends: list[int], straights: list[float], frozen: list[tuple[int, int]],
                alpha_max: float, d_min: float) -> np.ndarray | None:
    """The points with the first bend between two short straights that together reach d_min
    taken out (the straight runs from the bend before to the bend after; their angles take up
    its turn), where α_max and frozen vertices allow; None if there is none. Two templates in
    series on a curved wire meet at such a bend, each ending in a straight of at least d_min/2."""
    for k in range(1, len(bends) - 2):
        a, b = straights[k - 1], straights[k]
        if (k == 1 or max(a, b) >= d_min - LENGTH_SLACK or a + b < d_min
                or not _movable(frozen, bends[k - 1] + 1, bends[k + 1] - 1)):
            continue
        trial = _respread(pts, bends[k - 1], bends[k + 1])
        if _fits(trial, bends[k - 1], bends[k + 1], alpha_max):
            return trial
    return None


def _fits(trial: np.ndarray, first: int, last: int, alpha_max: float) -> bool:
    """Whether every bend from the one before vertex ``first`` to the one after ``last`` (all
    that moving the vertices between them can change) stays within α_max."""
    window = slice(max(first - 1, 0), min(last + 2, len(trial)))
    return max(bend_angles(trial[window]), default=0.0) <= alpha_max + ANGLE_SLACK


def _join(pts: np.ndarray, before: int, p: int, q: int, after: int, frozen: list[tuple[int, int]],
          alpha_max: float, d_min: float) -> tuple[np.ndarray, int] | None:
    """Bends p and q joined (and the joined bend's index), or None where frozen vertices or
    α_max forbid it; with none frozen between the outer bends, also where the joined bend
    would leave less than d_min to an outer bend that had it (the pair is then lengthened, or
    left)."""
    def fits(trial: np.ndarray) -> bool:
        return _fits(trial, before, after, alpha_max)

    def keeps_straights(trial: np.ndarray, corner: int) -> bool:
        sides = ((before, p, before == 0), (after, q, after == len(pts) - 1))
        return all(end or np.linalg.norm(trial[corner] - trial[outer])
                   >= min(np.linalg.norm(pts[inner] - pts[outer]), d_min) - LENGTH_SLACK
                   for outer, inner, end in sides)

    if _movable(frozen, before + 1, after - 1):
        for point in _corner_candidates(pts[before], pts[p], pts[q], pts[after], d_min):
            trial, corner = _joined(pts, before, point, after)
            if fits(trial) and keeps_straights(trial, corner):
                return trial, corner
        return None
    ends = {b: a for a, b in frozen if a < b}  # a frozen range's last vertex -> its first
    starts = {a: b for a, b in frozen if a < b}
    # The coil's chord, extended, meets the straight beyond the other bend.
    chord_joins = []
    if p in ends and _movable(frozen, p + 1, after - 1):
        chord_joins.append((p, _on_line(pts[ends[p]], pts[p], pts[q], pts[after], d_min), after))
    if q in starts and _movable(frozen, before + 1, q - 1):
        chord_joins.append((before, _on_line(pts[starts[q]], pts[q], pts[p], pts[before], d_min), q))
    for first, corner, last in chord_joins:
        if corner is not None:
            trial, index = _joined(pts, first, corner, last)
            if fits(trial):
                return trial, index
    if p in ends and _movable(frozen, p + 1, after - 1):  # keep p, straighten p -> after
        trial = _respread(pts, p, after)
        turns = [turning_angle(pts[p] - pts[ends[p]], pts[after] - pts[p])]
        if after + 1 < len(pts):
            turns.append(turning_angle(pts[after] - pts[p], pts[after + 1] - pts[after]))
        return (trial, p) if max(turns) <= alpha_max + ANGLE_SLACK else None
    if q in starts and _movable(frozen, before + 1, q - 1):  # keep q, straighten before -> q
        trial = _respread(pts, before, q)
        turns = [turning_angle(pts[q] - pts[before], pts[starts[q]] - pts[q])]
        if before > 0:
            turns.append(turning_angle(pts[before] - pts[before - 1], pts[q] - pts[before]))
        return (trial, q) if max(turns) <= alpha_max + ANGLE_SLACK else None
    return None


def _lengthen(pts: np.ndarray, before: int, p: int, q: int, after: int, frozen: list[tuple[int, int]],
              alpha_max: float, d_min: float) -> np.ndarray | None:
    """The short straight p→q stretched to d_min by sliding one of its bends (q, else p): first
    along its other straight (towards ``after`` or ``before``), which keeps that straight's line
    and so the angle of the bend beyond it; then along the short straight's own line, which
    keeps the angle of the bend it leaves and turns the other straight (the bottom of a
    hairpin: sliding along a leg would fold it past α_max). Only where the slid-along or turned
    straight keeps d_min (or ends the wire), no frozen vertex moves and every bend stays within
    α_max; None otherwise. For bends that cannot be joined: the two legs of a hairpin, two
    bends summing past α_max, or a bend next to one joined before, which may then slide (no
    straight it leaves is shorter than d_min, so the short ones only get fewer), unless the
    pair touches a coil: there the joined bend sits on the coil's chord, extended, and the
    short "straight" is part of it."""
    ends = (0, len(pts) - 1)
    coils = [(a, b) for a, b in frozen if a < b]  # single vertices are joined or slid bends
    blocking = frozen if not _movable(coils, p, q) else coils
    sides = ((q, p, after), (p, q, before))  # (moved, fixed, far)
    slides = [(m, f, far, pts[far] - pts[m]) for m, f, far in sides]
    slides += [(m, f, far, pts[m] - pts[f]) for m, f, far in sides]
    for moved, fixed, far, along in slides:
        if not _movable(blocking, min(fixed, far) + 1, max(fixed, far) - 1):
            continue
        v = along / np.linalg.norm(along)
        offset = pts[moved] - pts[fixed]  # |offset + t v| = d_min: the positive root
        b, c = float(offset @ v), float(offset @ offset) - d_min**2
        t = -b + math.sqrt(max(b * b - c, 0.0))
        trial = pts.copy()
        trial[moved] = pts[moved] + t * v
        if t <= 0 or (far not in ends and np.linalg.norm(trial[far] - trial[moved]) < d_min - LENGTH_SLACK):
            continue
        if (trial[far] - trial[moved]) @ (pts[far] - pts[moved]) <= 0:
            continue  # slid past the bend beyond
        trial = _respread(_respread(trial, *sorted((fixed, moved))), *sorted((moved, far)))
        if _fits(trial, before, after, alpha_max):
            return trial
    return None


def _on_line(a: np.ndarray, p: np.ndarray, q: np.ndarray, b: np.ndarray, reach: float) -> np.ndarray | None:
    """The point of the line a→p, extended beyond p, closest to the line b→q (where a straight
    from b through q would turn onto a→p), if within ``reach`` of p and q; else None."""
    closest = _closest_points(a, p, q, b)
    if closest is None or closest[0] <= 1.0 or not _within(closest[1], p, q, reach):
        return None
    return closest[1]


def _movable(frozen: list[tuple[int, int]], first: int, last: int) -> bool:
    """Whether no vertex of first..last lies in a frozen range."""
    return not any(a <= last and first <= b for a, b in frozen)


def _respread(pts: np.ndarray, first: int, last: int) -> np.ndarray:
    """The points strictly between ``first`` and ``last`` spread evenly on the chord between them."""
    out = pts.copy()
    k = np.arange(1, last - first)[:, None]
    out[first + 1:last] = pts[first] + (pts[last] - pts[first]) * k / (last - first)
    return out


def _joined(pts: np.ndarray, before: int, corner: np.ndarray, after: int) -> tuple[np.ndarray, int]:
    """The points between the bends ``before`` and ``after`` on two straights that meet at
    ``corner``, and the corner's index."""
    out = pts.copy()
    count = after - before  # edges between the outer bends, kept
    first = max(1, round(count * np.linalg.norm(corner - pts[before])
                         / (np.linalg.norm(corner - pts[before]) + np.linalg.norm(pts[after] - corner))))
    first = min(first, count - 1)
    for k in range(1, count):
        if k <= first:
            out[before + k] = pts[before] + (corner - pts[before]) * k / first
        else:
            out[before + k] = corner + (pts[after] - corner) * (k - first) / (count - first)
    return out, before + first
