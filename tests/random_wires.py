"""Random wire design problems: planar arcs, S-curves and spatial curves, one or two cables,
some under gravity with a tip mass, targets that the input wire reaches in its first pose and
misses by a random centimetre in the others; ``random_chain_spec`` cuts such a wire into two
or three rigidly joined pieces (a bone chain), the markers and cables on the last. Used by
tests/test_random_wires.py and scripts/stress_design to find what the three example specs do
not exercise."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from bendit.pipeline import simulate_spec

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


def _cable(index: int) -> dict[str, Any]:
    side = 1 if index == 0 else -1
    offset = [0.0, 0.0, -0.005 * side]
    return {"name": f"c{index}", "attach": {"rod": "w", "s": 0.95, "offset": offset},
            "guides": [{"rod": "w", "s": 0.3, "offset": offset}, {"rod": "w", "s": 0.65, "offset": offset}],
            "anchor": [-0.01, 0.0, -0.005 * side],
            "anchor_box": [[-0.02, -0.005, -0.015], [0.0, 0.005, 0.015]], "max_tension": 10.0}


def random_spec(seed: int, max_iterations: int = 150) -> dict[str, Any]:
    """A design spec (spec v1) for ``seed``: kind by seed % 3, gravity when seed % 4 == 1, two
    cables for odd seeds."""
    rng = np.random.default_rng(seed)
    spec: dict[str, Any] = {
        "bendit_spec": 1,
        "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8.0e10, "yield_strength": 1.6e9,
                     "density": 7850, "radius": 0.0005},
        "rods": [{"name": "w", "points": _curve(rng, KINDS[seed % 3]).tolist(), "segment_length": 0.004}],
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
