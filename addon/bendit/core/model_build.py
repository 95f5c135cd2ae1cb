"""From a normalised design spec to the native model: resampling, locations, loads.

Locations given as an arc-length fraction ``s`` map to the resampled node whose own
fraction along the input polyline is nearest (ties go to the lower node). Resampling puts a
node at each of them (spec/locations.py says which, in what order): a load half an edge off
had moved a cantilever's load point by up to h/2 (5 % of its deflection at s = 0.37 of 50 edges).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _native
from ..spec.locations import rod_locations, rod_zones
from ..spec.schema import CORNER_ANGLE_DEG

# Maps (rod index, arc-length fraction) to a local node of that rod.
Locate = Callable[[int, float], int]
# Maps (rod index, arc-length fraction) inside a template to its two end nodes (local) and the
# fraction along its chord; None elsewhere.
Chord = Callable[[int, float], tuple[int, int, float] | None]


@dataclass
class BuiltModel:
    spec: dict[str, Any]
    model: _native.Model
    rod_names: list[str]
    rod_points: list[np.ndarray]  # resampled rest points per rod
    rod_s: list[np.ndarray]  # arc-length fraction of each resampled point
    cable_names: list[str]
    marker_nodes: dict[str, int]  # global node index of each marker
    base_forces: np.ndarray  # dead loads of every pose: self-weight, masses, loads
    locate: Locate | None = None
    # A marker inside a template sits on its chord, (1 - w) x[marker_nodes] + w x[partner]:
    # marker name -> (partner global node, w). It would otherwise move to the nearer end,
    # up to l/2 from where its target was set.
    marker_chords: dict[str, tuple[int, float]] = field(default_factory=dict)

    def rod_index(self, name: str) -> int:
        return self.rod_names.index(name)

    def rod_length(self, rod: int) -> float:
        """Arc length of a rod's resampled rest polyline."""
        return float(np.linalg.norm(np.diff(self.rod_points[rod], axis=0), axis=1).sum())

    def local_node(self, rod: str, s: float) -> int:
        if self.locate is not None:
            return self.locate(self.rod_index(rod), s)
        return int(np.argmin(np.abs(self.rod_s[self.rod_index(rod)] - s)))

    def global_node(self, rod: str, s: float) -> int:
        return self.model.rod_nodes(self.rod_index(rod))[self.local_node(rod, s)]

    def marker_position(self, positions: np.ndarray, name: str) -> np.ndarray:
        """A marker's position from all node positions (num_nodes, 3)."""
        x = positions[self.marker_nodes[name]]
        if name not in self.marker_chords:
            return x
        partner, w = self.marker_chords[name]
        return (1 - w) * x + w * positions[partner]

    def set_markers(self, pose: Any, names: list[str]) -> None:
        """A native DesignPose's marker nodes (and chord partners) for these markers, in order."""
        pose.marker_nodes = [self.marker_nodes[n] for n in names]
        if any(n in self.marker_chords for n in names):
            pose.marker_partners = [self.marker_chords.get(n, (-1, 0.0))[0] for n in names]
            pose.marker_weights = [self.marker_chords.get(n, (-1, 0.0))[1] for n in names]

    def pose_params(self, pose: dict[str, Any], tensions: dict[str, float] | None = None,
                    anchors: dict[str, list[float]] | None = None) -> _native.PoseParams:
        params = self.model.default_params()
        forces = self.base_forces.copy()
        for load in pose.get("loads", []):
            forces[self.global_node(load["rod"], load["s"])] += load["force"]
        params.node_forces = forces
        tensions = tensions if tensions is not None else pose.get("tensions", {})
        params.tensions = np.array([float(tensions.get(n, 0.0)) for n in self.cable_names])
        anchors = anchors or {}
        params.anchors = np.array(
            [anchors.get(c["name"], c["anchor"]) for c in self.spec["cables"]], dtype=float
        ).reshape(-1, 3)
        return params

    def rod_positions(self, positions: np.ndarray) -> dict[str, list[list[float]]]:
        return {name: positions[self.model.rod_nodes(i)].tolist()
                for i, name in enumerate(self.rod_names)}


def build_model(spec: dict[str, Any], polylines: list[np.ndarray] | None = None,
                locate: Locate | None = None, chord: Chord | None = None) -> BuiltModel:
    """``spec`` must be normalised (bendit.spec.normalize_spec).

    By default each rod's points are resampled. Design stages that replace stretches by
    templates pass the final ``polylines`` and ``locate(rod_index, s) -> local node``, which
    maps the spec's arc-length fractions onto them, and ``chord``, which puts markers inside
    a template on its chord.
    """
    rods = spec["rods"]
    names = [r["name"] for r in rods]
    points, fractions = [], []
    for i, rod in enumerate(rods):
        if polylines is not None:
            p = np.asarray(polylines[i], float)
            seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
            s = np.concatenate([[0.0], np.cumsum(seg)]) / seg.sum()
        else:
            corner = math.radians(rod.get("corner_angle_deg", CORNER_ANGLE_DEG))
            given = np.asarray(rod["points"], float)
            length = float(np.linalg.norm(np.diff(given, axis=0), axis=1).sum())
            zones = rod_zones(spec, rod["name"], rod["points"], rod["segment_length"])
            locations = rod_locations(spec, rod["name"], length, rod["segment_length"], zones)
            p, s = _native.resample_polyline(given, rod["segment_length"], corner, np.asarray(locations, float),
                                             np.asarray(zones, float).reshape(-1, 3))
        points.append(p)
        fractions.append(s)

    def node(rod: str, s: float) -> int:
        if locate is not None:
            return locate(names.index(rod), s)
        return int(np.argmin(np.abs(fractions[names.index(rod)] - s)))

    joints = [(names.index(j["a"]["rod"]), j["a"]["end"] == "end",
               names.index(j["b"]["rod"]), j["b"]["end"] == "end") for j in spec["joints"]]
    supports = [(names.index(s["rod"]), node(s["rod"], s["s"]), s["type"]) for s in spec["supports"]]
    cables = []
    for cable in spec["cables"]:
        # The native route runs from the attachment to the anchor; guides are listed from the anchor side.
        route = [cable["attach"], *reversed(cable.get("guides", []))]
        cables.append([(names.index(p["rod"]), node(p["rod"], p["s"]),
                        np.asarray(p.get("offset", [0, 0, 0]), float)) for p in route])
    model = _native.Model(spec["material"], points, joints, supports, cables)
    built = BuiltModel(spec=spec, model=model, rod_names=names, rod_points=points, rod_s=fractions,
                       cable_names=[c["name"] for c in spec["cables"]], marker_nodes={},
                       base_forces=np.zeros((model.num_nodes, 3)), locate=locate)
    built.marker_nodes = {m["name"]: built.global_node(m["rod"], m["s"]) for m in spec["markers"]}
    built.marker_chords = {m["name"]: (built.global_node(m["rod"], m["chord"]["s"]), m["chord"]["weight"])
                           for m in spec["markers"] if "chord" in m}
    if chord is not None:
        _place_on_chords(built, chord)
    built.base_forces = _dead_loads(built)
    return built


def _place_on_chords(built: BuiltModel, chord: Chord) -> None:
    """Markers inside a template: on its chord, between its end nodes."""
    for m in built.spec["markers"]:
        rod = built.rod_index(m["rod"])
        inside = chord(rod, m["s"])
        if inside is not None:
            first, last, w = inside
            nodes = built.model.rod_nodes(rod)
            built.marker_nodes[m["name"]] = nodes[first]
            built.marker_chords[m["name"]] = (nodes[last], w)


def _dead_loads(built: BuiltModel) -> np.ndarray:
    spec = built.spec
    gravity = np.asarray(spec.get("gravity", [0, 0, 0]), float)
    forces = built.model.self_weight(gravity)
    for mass in spec["masses"]:
        forces[built.global_node(mass["rod"], mass["s"])] += mass["mass"] * gravity
    for load in spec["loads"]:
        forces[built.global_node(load["rod"], load["s"])] += load["force"]
    return forces
