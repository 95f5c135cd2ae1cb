"""Rest shapes with templates in slots, at a fixed discretisation (Stages 2 and 3).

A slot is a stretch [a, a + l] of arc length along a rod's (resampled) rest polyline. Its
template is embedded along the chord between the two end points (scaled by chord / l when
the stretch is curved), in the plane spanned by the chord u and n(θ) = cos θ n0 + sin θ (u × n0),
where n0 lies in the rod's plane (perpendicular to u) for a planar rod, and is the part of
the world z axis perpendicular to u otherwise. Every template segment is subdivided into a
number of edges fixed when the shape is set up (from the longest that segment gets over the
parameter box, at edges up to TEMPLATE_EDGE_FACTOR times the rod's segment length), so all
shapes of one stage share one topology and one model layout.
Spec locations map to the nearest kept original node, or inside a slot to the template point
nearest to them along the chord.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from ..fabrication.geometry import arc_lengths
from .regions import turns_deg

TEMPLATE_EDGE_FACTOR = 2.0
SHARED_END = 2e-4  # relative to l: slots whose end and start are this close share the point (2 regions.FIT)

Vertices = Callable[[dict[str, float], float], np.ndarray]  # (values, l) -> (k, 2) or (k, 3)


@dataclass
class Slot:
    rod: int
    a: float  # arc length of the slot's start along the rod
    length: float  # template end-to-end length l
    template: str
    vertices: Vertices
    names: list[str]  # parameters taken from the shape vector, in order
    held: dict[str, float] = field(default_factory=dict)  # parameters held fixed (θ included)
    bounds: list[tuple[float, float]] = field(default_factory=list)  # per name, for counts


def plane_normal(points: np.ndarray) -> np.ndarray | None:
    centred = points - points.mean(axis=0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    if len(sv) < 2 or sv[1] < 1e-9 * max(sv[0], 1e-30):
        return None  # straight: no plane
    if len(sv) > 2 and sv[2] > 1e-6 * sv[0]:
        return None  # spatial
    return vt[2]


def reference_normal(u: np.ndarray, plane: np.ndarray | None) -> np.ndarray:
    if plane is not None:
        n = np.cross(plane, u)
    else:
        z = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
        n = z - z.dot(u) * u
    return n / np.linalg.norm(n)


def point_at_arc(points: np.ndarray, arcs: np.ndarray, arc: float) -> np.ndarray:
    """The point at arc length ``arc`` along a polyline with cumulative arc lengths ``arcs``."""
    arc = min(max(arc, 0.0), arcs[-1])
    j = min(int(np.searchsorted(arcs, arc, side="right")) - 1, len(points) - 2)
    w = (arc - arcs[j]) / (arcs[j + 1] - arcs[j])
    return (1 - w) * points[j] + w * points[j + 1]


def chord_scale(points: np.ndarray, a: float, length: float) -> float:
    """chord / length of the stretch [a, a + length] of a polyline: the factor a template placed
    there is scaled by."""
    points = np.asarray(points, float)
    arcs = arc_lengths(points)
    return float(np.linalg.norm(point_at_arc(points, arcs, a + length) - point_at_arc(points, arcs, a))) / length


def placed_limits(machine: dict[str, float], scale: float) -> dict[str, float]:
    """Limits for a template that is scaled by ``scale`` ≤ 1 when placed: its lengths are checked
    against the machine's divided by the scale, so the placed shape meets the machine's own."""
    scale = min(1.0, scale)
    return {**machine, **{k: machine[k] / scale for k in ("d_min", "h_max", "wire_radius") if k in machine}}


KEPT_CORNER_DEG = 1.0  # a node where the rest polyline turns more than this stays beside a slot


def _corners(points: np.ndarray) -> np.ndarray:
    """Per node: whether the polyline turns there by more than KEPT_CORNER_DEG."""
    return np.r_[False, turns_deg(points) > KEPT_CORNER_DEG, False]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors (np.cross's arithmetic, a tenth of its overhead)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class TemplatedShape:
    """Rest polylines of all rods as a function of the slots' shape vector."""

    def __init__(self, rods: Sequence[np.ndarray], slots: list[Slot], segment_length: float,
                 initial: np.ndarray, clearance: float = 0.0):
        """``clearance``: original nodes closer than this to a slot's ends are dropped, so the
        straight between the wire's last bend and the template is at least that long."""
        self.clearance = clearance
        self.base = [np.asarray(r, float) for r in rods]
        self.arc = [arc_lengths(r) for r in self.base]
        self.slots = sorted(slots, key=lambda s: (s.rod, s.a))
        self.offsets = np.cumsum([0] + [len(s.names) for s in self.slots])
        planes = [plane_normal(r) for r in self.base]
        self.frames = []
        for s in self.slots:
            pa, pb = self._at(s.rod, s.a), self._at(s.rod, s.a + s.length)
            u = (pb - pa) / np.linalg.norm(pb - pa)
            n0 = reference_normal(u, planes[s.rod])
            self.frames.append((pa, u, n0, np.cross(u, n0), np.linalg.norm(pb - pa) / s.length))
        self.counts = [self._segment_counts(i, initial, segment_length) for i in range(len(self.slots))]
        self.blend = [self._subdivision(i) for i in range(len(self.slots))]
        self.fractions = [self._chord_fractions(i, initial) for i in range(len(self.slots))]
        self._layout()
        self._slot_nodes: dict[int, tuple[int, int]] = {}
        self._sizes = []  # nodes per rod (fixed: the counts do not change with the shape)
        for rod in range(len(self.base)):
            ranges = self._node_ranges(rod)
            self._sizes.append(ranges[-1][4] + 1)
            for kind, a, _, first, last in ranges:
                if kind == "slot":
                    self._slot_nodes[self._slot_at(rod, a)] = (first, last)

    def _at(self, rod: int, arc: float) -> np.ndarray:
        return point_at_arc(self.base[rod], self.arc[rod], arc)

    def scale(self, i: int) -> float:
        """chord / l of slot i: the factor its template is placed with."""
        return float(self.frames[i][4])

    def values_of(self, i: int, shape: np.ndarray) -> dict[str, float]:
        slot = self.slots[i]
        own = shape[self.offsets[i]:self.offsets[i + 1]]
        return {**slot.held, **dict(zip(slot.names, map(float, own), strict=True))}

    def _segment_counts(self, i: int, initial: np.ndarray, segment_length: float) -> list[int]:
        slot = self.slots[i]
        trials = [initial.copy()]
        for corner in (0, 1):
            v = initial.copy()
            for k, (lo, hi) in enumerate(slot.bounds):
                v[self.offsets[i] + k] = (lo, hi)[corner]
            trials.append(v)
        longest = None
        for v in trials:
            vert = slot.vertices(self.values_of(i, v), slot.length)
            seg = np.linalg.norm(np.diff(vert, axis=0), axis=1)
            longest = seg if longest is None else np.maximum(longest, seg)
        # Half the density of the rest of the wire at the box's longest: a template's straight
        # legs bend little between their corners, and nodes cost every evaluation. A leg gets
        # at least two edges; a segment shorter than the wire's edges (a coil's helix, already
        # finely divided) keeps one.
        return [max(1 if x < segment_length else 2, math.ceil(x / (TEMPLATE_EDGE_FACTOR * segment_length)))
                for x in longest]

    def _chord_fractions(self, i: int, initial: np.ndarray) -> np.ndarray | None:
        """Where slot i's points lie along its chord (0 at its start, 1 at its end) in the
        ``initial`` shape, which fixes which point a location inside the slot takes; None
        without a shape (a layout only)."""
        if len(initial) < self.offsets[-1]:
            return None
        slot = self.slots[i]
        local = self.blend[i] @ slot.vertices(self.values_of(i, initial), slot.length)
        return np.clip(local[:, 0] / slot.length, 0.0, 1.0)

    def _layout(self) -> None:
        """Which original nodes survive, per rod."""
        self.kept = [self._kept_nodes(arcs, [(s.a, s.a + s.length) for s in self.slots if s.rod == rod],
                                      _corners(self.base[rod]))
                     for rod, arcs in enumerate(self.arc)]

    def _kept_nodes(self, arcs: np.ndarray, spans: list[tuple[float, float]], corners: np.ndarray) -> list[int]:
        """Nodes outside every span by the clearance; a corner of the rest shape only needs to
        be outside the span (dropping it would cut the corner and move what sits beyond)."""
        tiny = 0.25 * float(np.min(np.diff(arcs)))
        last = len(arcs) - 1
        kept = []
        for j, x in enumerate(arcs):
            m = tiny if j in (0, last) or corners[j] else max(self.clearance, tiny)  # the rod's ends stay
            if all(not (a - m < x < b + m) for a, b in spans):
                kept.append(j)
        return kept

    def _slot_at(self, rod: int, a: float) -> int:
        return next(i for i, s in enumerate(self.slots) if s.rod == rod and abs(s.a - a) < 1e-15)

    def slot_nodes(self, i: int) -> tuple[int, int]:
        """Local node indices of slot i's two end points in its rod."""
        return self._slot_nodes[i]

    def _subdivision(self, i: int) -> np.ndarray:
        """(points, vertices) matrix: a slot's points as fixed linear blends of its vertices."""
        counts = self.counts[i]
        rows = [np.eye(len(counts) + 1)[0]]
        for j, n in enumerate(counts):
            for k in range(1, n + 1):
                row = np.zeros(len(counts) + 1)
                row[j], row[j + 1] = 1 - k / n, k / n
                rows.append(row)
        return np.array(rows)

    def _place(self, i: int, local: np.ndarray, theta: float) -> np.ndarray:
        """Template-plane coordinates (scaled to the chord) to world points; no translation."""
        _, u, n0, b0, scale = self.frames[i]
        normal = math.cos(theta) * n0 + math.sin(theta) * b0
        # Broadcast products, not np.outer / np.cross: the same arithmetic, and the shape
        # stages call this a dozen times an evaluation, where numpy's overhead dominated.
        out = local[:, 0, None] * u + local[:, 1, None] * normal
        if local.shape[1] == 3:  # a coil's helix leaves the template plane
            out += local[:, 2, None] * _cross(u, normal)
        return scale * out

    def slot_points(self, i: int, shape: np.ndarray) -> np.ndarray:
        slot = self.slots[i]
        values = self.values_of(i, shape)
        local = self.blend[i] @ slot.vertices(values, slot.length)
        return self.frames[i][0] + self._place(i, local, values.get("theta", 0.0))

    def jacobian(self, shape: np.ndarray, step: float = 1e-7) -> list[np.ndarray]:
        """d(rest points)/d(shape) per rod as (3 points) x shapes, rows x0, y0, z0, x1, ...

        Points are fixed blends of the template's vertices, so only the vertices are
        differentiated (central differences); θ turns the plane, which is exact in closed form.
        """
        out = [np.zeros((3 * n, len(shape))) for n in self._sizes]
        for i, slot in enumerate(self.slots):
            first = self._slot_nodes[i][0]
            values = self.values_of(i, shape)
            theta = values.get("theta", 0.0)
            for k, name in enumerate(slot.names):
                j = self.offsets[i] + k
                if name == "theta":  # d n(θ)/dθ = n(θ + π/2), and the same for u × n
                    local = self.blend[i] @ slot.vertices(values, slot.length)
                    local[:, 0] = 0.0
                    d = self._place(i, local, theta + 0.5 * math.pi)
                else:
                    lo, hi = slot.bounds[k]
                    h = step * (hi - lo)
                    plus, minus = dict(values), dict(values)
                    plus[name] += h
                    minus[name] -= h
                    dv = (slot.vertices(plus, slot.length) - slot.vertices(minus, slot.length)) / (2 * h)
                    d = self._place(i, self.blend[i] @ dv, theta)
                out[slot.rod][3 * first:3 * (first + len(d)), j] = d.reshape(-1)
        return out

    def _pieces(self, rod: int) -> list[tuple[str, int, float, float]]:
        """Ordered pieces of a rod: ("node", j, arc, arc) or ("slot", i, a, b)."""
        items = [("node", j, self.arc[rod][j], self.arc[rod][j]) for j in self.kept[rod]]
        items += [("slot", i, s.a, s.a + s.length) for i, s in enumerate(self.slots) if s.rod == rod]
        return sorted(items, key=lambda it: it[2])

    def rods(self, shape: np.ndarray) -> list[np.ndarray]:
        out = []
        for rod in range(len(self.base)):
            chunks: list[np.ndarray] = []
            previous_end = -math.inf
            for kind, i, a, b in self._pieces(rod):
                pts = self.base[rod][i][None] if kind == "node" else self.slot_points(i, shape)
                if self._shares_start(kind, i, a, previous_end):
                    pts = pts[1:]
                chunks.append(pts)
                previous_end = b
            out.append(np.vstack(chunks))
        return out

    def _shares_start(self, kind: str, i: int, a: float, previous_end: float) -> bool:
        """Whether slot i starts where the previous slot ended, so the two share that end point:
        a region fits n templates into a stretch up to regions.FIT l shorter than n l."""
        return kind == "slot" and abs(a - previous_end) <= SHARED_END * self.slots[i].length

    def _node_ranges(self, rod: int) -> list[tuple[str, float, float, int, int]]:
        """(kind, arc start, arc end, first node, last node) of each piece, as rods() joins them."""
        ranges, next_index, previous_end = [], 0, -math.inf
        for kind, i, a, b in self._pieces(rod):
            n = 1 if kind == "node" else 1 + sum(self.counts[i])
            first = next_index - 1 if self._shares_start(kind, i, a, previous_end) else next_index
            last = first + n - 1
            ranges.append((kind, a, b, first, last))
            next_index, previous_end = last + 1, b
        return ranges

    def chord(self, rod: int, s: float) -> tuple[int, int, float] | None:
        """For a location strictly inside a slot: the slot's end nodes (local) and the location's
        fraction along it (its chord, as the slot stands for a straight stretch). Where the
        original node nearest the location (the untemplated model's marker node) was dropped
        beside a slot: the nodes on either side of the gap and that node's fraction between
        them, which puts it where it was (the gap is straight: corners stay). Else None."""
        arc = s * self.arc[rod][-1]
        ranges = self._node_ranges(rod)
        for kind, a, b, first, last in ranges:
            if kind == "slot" and a < arc < b:
                return first, last, (arc - a) / (b - a)
        nearest = int(np.argmin(np.abs(self.arc[rod] - arc)))
        if nearest in self.kept[rod]:
            return None
        x = self.arc[rod][nearest]
        for (_, _, gap_start, _, before), (_, gap_end, _, after, _) in pairwise(ranges):
            if gap_start < x < gap_end:
                return before, after, (x - gap_start) / (gap_end - gap_start)
        return None

    def locate(self, rod: int, s: float) -> int:
        """Local node of the location at arc-length fraction s of the original rod: inside a
        slot, the template point nearest to it along the chord (a cable guide moved to the
        template's end shifted the cable's pull by up to l/2: the finger's generic stage ended
        at 5.8 mm instead of 1.6)."""
        arc = s * self.arc[rod][-1]
        best, best_node = math.inf, 0
        for kind, a, b, first, last in self._node_ranges(rod):
            if kind == "slot" and a <= arc <= b:
                fractions = self.fractions[self._slot_at(rod, a)]
                if fractions is None:
                    return first if arc - a <= b - arc else last
                return first + int(np.argmin(np.abs(fractions - (arc - a) / (b - a))))
            for end, node in ((a, first), (b, last)):
                if abs(arc - end) < best:
                    best, best_node = abs(arc - end), node
        return best_node
