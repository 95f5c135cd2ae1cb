"""Small design problems shared by the design tests."""

from __future__ import annotations

import copy
from typing import Any

CANTILEVER: dict[str, Any] = {
    "bendit_spec": 1,
    "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8.0e10, "yield_strength": 1.6e9,
                 "density": 7850, "radius": 0.0005},
    "rods": [{"name": "beam", "points": [[0, 0, 0], [0.1, 0, 0]], "segment_length": 0.005}],
    "supports": [{"rod": "beam", "s": 0.0, "type": "clamp"}],
    "cables": [{"name": "flexor", "attach": {"rod": "beam", "s": 1.0},
                "guides": [{"rod": "beam", "s": 0.5, "offset": [0, 0, -0.004]}],
                "anchor": [-0.01, 0.0, -0.004],
                "anchor_box": [[-0.02, -0.005, -0.01], [0.0, 0.005, 0.0]],
                "max_tension": 10.0}],
    "markers": [{"name": "tip", "rod": "beam", "s": 1.0}, {"name": "mid", "rod": "beam", "s": 0.6}],
    "poses": [{"name": "a", "targets": {"tip": [0.09, 0.0, -0.035], "mid": [0.058, 0, -0.012]},
               "tensions": {"flexor": 1.0}},
              {"name": "b", "targets": {"tip": [0.07, 0.0, -0.06]}, "tensions": {"flexor": 2.0}}],
    "options": {"stages": ["material"]},
}


def variant(*, gravity: bool = False, joint: bool = False, cables: bool = True,
            junction: bool = False) -> dict[str, Any]:
    spec = copy.deepcopy(CANTILEVER)
    if gravity:
        spec["gravity"] = [0, 0, -9.81]
        spec["masses"] = [{"rod": "beam", "s": 1.0, "mass": 0.005}]
    if joint:
        spec["rods"] = [{"name": "beam", "points": [[0, 0, 0], [0.05, 0, 0]], "segment_length": 0.005},
                        {"name": "tip", "points": [[0.05, 0, 0], [0.08, 0.01, 0.005], [0.1, 0.01, 0.0]],
                         "segment_length": 0.005}]
        spec["joints"] = [{"a": {"rod": "beam", "end": "end"}, "b": {"rod": "tip", "end": "start"}}]
        spec["cables"][0]["attach"] = {"rod": "tip", "s": 1.0}
        spec["markers"] = [{"name": "tip", "rod": "tip", "s": 1.0}, {"name": "mid", "rod": "beam", "s": 0.9}]
    if junction:  # a third rod from the joint: three ends at one node (a rigid hub)
        spec["rods"].append({"name": "branch", "points": [[0.05, 0, 0], [0.065, -0.015, 0.004]],
                             "segment_length": 0.005})
        spec["joints"].append({"a": {"rod": "branch", "end": "start"}, "b": {"rod": "tip", "end": "start"}})
        spec["masses"] = [*spec.get("masses", []), {"rod": "branch", "s": 1.0, "mass": 0.01}]
        spec["gravity"] = [0, 0, -9.81]
    if not cables:
        spec["cables"] = []
        spec["loads"] = [{"rod": "beam", "s": 1.0, "force": [0, 0, -0.3]}]
        for pose in spec["poses"]:
            pose["tensions"] = {}
    return spec


def central_difference(problem, z, index, h=1e-5):
    """Central differences of a native DesignProblem's objective and constraints in z[index]."""
    zp, zm = z.copy(), z.copy()
    zp[index] += h
    zm[index] -= h
    ep, em = problem.evaluate(zp), problem.evaluate(zm)
    assert ep.ok and em.ok
    return (ep.objective - em.objective) / (2 * h), (ep.constraints - em.constraints) / (2 * h)
