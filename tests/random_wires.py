"""Random wire design problems: planar arcs, S-curves and spatial curves, one or two cables,
some under gravity with a tip mass, targets that the input wire reaches in its first pose and
misses by a random centimetre in the others; ``random_chain_spec`` cuts such a wire into two
or three rigidly joined pieces (a bone chain), the markers and cables on the last;
``random_reachable_spec`` takes its targets from the same wire softened in one or two random
stretches, so a design that reaches them exists; ``random_bones_spec`` does that on one wire
bent like a bone chain (3–4 straight bones, corners of 20–70°), as the add-on makes of a rig.
Used by tests/test_random_wires.py and scripts/stress_design to find what the three example
specs do not exercise."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from bendit.core.equilibrium import solve_pose
from bendit.core.model_build import build_model
from bendit.pipeline import simulate_spec
from bendit.spec import normalize_spec

KINDS = ("arc", "s", "spatial")
POINTS = 25


def _curve(rng: np.random.Generator, kind: str) -> np.ndarray:
    length = rng.uniform(0.08, 0.18)
    s = np.linspace(0.0, 1.0, POINTS)
    step = length / POINTS
    y = np.zeros_like(s)
    if kind == "arc":
        angle = rng.uniform(-1.5, 1.5) * s
        z = np.cumsum(np.sin(angle)) * step
    elif kind == "s":
        angle = rng.uniform(0.5, 1.5) * np.sin(2 * np.pi * s)
        z = np.cumsum(np.sin(angle)) * step
    else:
        angle = rng.uniform(0.3, 1.0) * s
        y = 0.5 * np.cumsum(np.sin(angle) * np.cos(3 * s)) * step
        z = 0.3 * np.cumsum(np.sin(2 * s)) * step
    x = np.cumsum(np.cos(angle)) * step
    points = np.stack([x, y, z], axis=1)
    return points - points[0]


def _bones(rng: np.random.Generator, kind: str) -> np.ndarray:
    """3–4 straight bones of 25–45 mm in the x-z plane turning by 20–70° at each joint."""
    count = 3 + int(rng.integers(0, 2))
    points, angle = [np.zeros(3)], rng.uniform(-0.5, 0.5)
    for k in range(count):
        length = rng.uniform(0.025, 0.045)
        if k:
            angle += rng.choice([-1, 1]) * math.radians(rng.uniform(20, 70))
        points.append(points[-1] + length * np.array([math.cos(angle), 0.0, math.sin(angle)]))
    return np.array(points)


def _cable(index: int) -> dict[str, Any]:
    side = 1 if index == 0 else -1
    offset = [0.0, 0.0, -0.005 * side]
    return {"name": f"c{index}", "attach": {"rod": "w", "s": 0.95, "offset": offset},
            "guides": [{"rod": "w", "s": 0.3, "offset": offset}, {"rod": "w", "s": 0.65, "offset": offset}],
            "anchor": [-0.01, 0.0, -0.005 * side],
            "anchor_box": [[-0.02, -0.005, -0.015], [0.0, 0.005, 0.015]], "max_tension": 10.0}


Curve = Callable[[np.random.Generator, str], np.ndarray]


def random_spec(seed: int, max_iterations: int = 150, curve: Curve = _curve) -> dict[str, Any]:
    """A design spec (spec v1) for ``seed``: its wire ``curve(rng, kind)`` with kind by seed % 3
    (``_bones`` ignores it), gravity when seed % 4 == 1, two cables for odd seeds."""
    rng = np.random.default_rng(seed)
    spec: dict[str, Any] = {
        "bendit_spec": 1,
        "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8.0e10, "yield_strength": 1.6e9,
                     "density": 7850, "radius": 0.0005},
        "rods": [{"name": "w", "points": curve(rng, KINDS[seed % 3]).tolist(), "segment_length": 0.004}],
        "supports": [{"rod": "w", "s": 0.0, "type": "clamp"}],
        "cables": [_cable(c) for c in range(1 + seed % 2)],
        "markers": [{"name": "tip", "rod": "w", "s": 1.0}, {"name": "mid", "rod": "w", "s": 0.5}],
        "poses": [],
        "options": {"max_iterations": max_iterations},
    }
    if seed % 4 == 1:
        spec["gravity"] = [0.0, 0.0, -9.81]
        spec["masses"] = [{"rod": "w", "s": 1.0, "mass": 0.002}]
    tensions = [{c["name"]: float(rng.uniform(0.0, 2.0)) for c in spec["cables"]} for _ in range(3)]
    probe = copy.deepcopy(spec)
    probe["poses"] = [{"name": f"p{i}", "tensions": t} for i, t in enumerate(tensions)]
    for i, pose in enumerate(simulate_spec(probe)["poses"]):
        markers = pose["markers"]
        tip = np.array(markers["tip"]) + rng.normal(0.0, 0.01, 3) * (i > 0)
        spec["poses"].append({"name": f"p{i}", "targets": {"tip": tip.tolist(), "mid": markers["mid"]},
                              "tensions": tensions[i]})
    return spec


def random_chain_spec(seed: int, max_iterations: int = 150) -> dict[str, Any]:
    """``random_spec(seed)`` with its wire cut at vertices into 2 + seed % 2 pieces joined end to
    start; markers, cables and masses are re-attached to the pieces their arc fraction falls on."""
    spec = random_spec(seed, max_iterations)
    points = np.array(spec["rods"][0]["points"])
    count = 2 + seed % 2
    cuts = [round(k * (len(points) - 1) / count) for k in range(count + 1)]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    names = [f"w{k}" for k in range(count)]
    spec["rods"] = [{"name": n, "points": points[a:b + 1].tolist(), "segment_length": 0.004}
                    for n, a, b in zip(names, cuts[:-1], cuts[1:], strict=True)]
    spec["joints"] = [{"a": {"rod": names[k], "end": "end"}, "b": {"rod": names[k + 1], "end": "start"}}
                      for k in range(count - 1)]

    def place(where: dict[str, Any]) -> None:
        s_total = where["s"] * arc[-1]
        k = min(int(np.searchsorted(arc[cuts], s_total, side="right")) - 1, count - 1)
        a, b = arc[cuts[k]], arc[cuts[k + 1]]
        where["rod"], where["s"] = names[k], float(np.clip((s_total - a) / (b - a), 0.0, 1.0))

    spec["supports"][0]["rod"] = names[0]
    for item in [*spec["markers"], *spec.get("masses", [])]:
        place(item)
    for cable in spec["cables"]:
        place(cable["attach"])
        for guide in cable["guides"]:
            place(guide)
    return spec


def random_bones_spec(seed: int, max_iterations: int = 150) -> dict[str, Any]:
    """``random_reachable_spec`` on a bone-chain wire (``_bones``)."""
    return random_reachable_spec(seed, max_iterations, curve=_bones)


def random_reachable_spec(seed: int, max_iterations: int = 150, curve: Curve = _curve) -> dict[str, Any]:
    """``random_spec(seed)``'s wire, cables and tensions, its targets the tip and midpoint of
    that wire with 1 + seed % 2 stretches of 12–24 mm softened in bending and twist by a factor
    0.05–0.3: the answer Stage 1 should find, which templates can approach (a softened stretch
    is what a template does)."""
    spec = random_spec(seed, max_iterations, curve)
    rng = np.random.default_rng(1000 + seed)
    built = build_model(normalize_spec(spec))
    lengths = built.model.rest_edge_length[built.model.rod_edges(0)]
    middle = (np.cumsum(lengths) - 0.5 * lengths) / lengths.sum()
    for _ in range(10):  # a softening whose equilibria the solver finds from the rest shape
        factor = np.ones(len(lengths))
        for _ in range(1 + seed % 2):
            centre, half = rng.uniform(0.15, 0.85), 0.5 * rng.uniform(0.012, 0.024) / lengths.sum()
            factor[np.abs(middle - centre) <= half] = rng.uniform(0.05, 0.3)
        targets = softened_targets(built, spec["poses"], factor)
        if targets is not None:
            for pose, target in zip(spec["poses"], targets, strict=True):
                pose["targets"] = target
            return spec
    raise RuntimeError(f"seed {seed}: no softened wire with an equilibrium in every pose")


def softened_targets(built: Any, poses: list[dict[str, Any]], factor: np.ndarray) -> list[dict[str, Any]] | None:
    """Each pose's marker positions with bending and twist stiffness scaled by ``factor`` per
    edge, or None if a pose has no equilibrium."""
    out = []
    for pose in poses:
        params = built.pose_params(pose)
        stiffness = np.array(params.edge_stiffness)
        stiffness[:, 1:] *= factor[:, None]
        params.edge_stiffness = stiffness
        solution = solve_pose(built, params, max_iterations=200)
        if not solution.report.converged:
            return None
        out.append({name: solution.positions[built.marker_nodes[name]].tolist() for name in pose["targets"]})
    return out
