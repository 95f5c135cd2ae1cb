"""Stage 2 on a case whose answer is known: the targets are where a wire with one generic
template at known (w, h1, h2, θ) puts two markers in two poses, and the stage, given that slot
and starting from the straight T_G, must reach them. With the cable cost off the known template
is an optimum (with it, 1 N weighs like 10 mm, and softer templates at lower tensions win)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from bendit.core.equilibrium import solve_pose
from bendit.core.model_build import build_model
from bendit.core.regions import Region
from bendit.core.stages import run_stage
from bendit.core.template_stages import _generic_start, run_generic, templated_model
from bendit.spec import normalize_spec
from design_cases import variant

TENSIONS = [{"flexor": 1.0}, {"flexor": 2.0}]
BEAM = 0.1  # m, design_cases.CANTILEVER


def _spec() -> dict:
    spec = variant()
    spec["poses"] = [{"name": n, "targets": {"tip": [0, 0, 0]}, "tensions": t}
                     for n, t in zip("ab", TENSIONS, strict=True)]
    spec["markers"] = [{"name": "tip", "rod": "beam", "s": 1.0}, {"name": "mid", "rod": "beam", "s": 0.8}]
    spec["cables"][0]["guides"] = [{"rod": "beam", "s": 0.3, "offset": [0, 0, -0.004]}]
    spec["options"] = {"cable_weight": 0.0}
    return normalize_spec(spec)


@pytest.mark.parametrize("known", [
    {"w": 0.2, "h1": 1.0, "h2": 0.3, "theta": 0.0},  # in units of l, θ in radians
    {"w": 0.1, "h1": -1.5, "h2": 1.2, "theta": 0.5},  # out of the cable's plane
])
def test_the_generic_stage_reaches_targets_a_known_template_makes(known):
    spec = _spec()
    built0 = build_model(spec)
    length = spec["machine"]["template_length"]
    region = Region("beam", 0.4, 0.4 + length / BEAM, 1)  # from 40 mm along the beam
    slots, straight = _generic_start(built0, [region], None, None, None, None, 2)
    assert np.allclose(straight[1:], 0.0)  # the stage starts from no template at all
    truth = np.array([known[n] if n == "theta" else known[n] * length for n in slots[0].names])
    made, _ = templated_model(built0, slots, truth)
    target_spec = copy.deepcopy(spec)
    for pose in target_spec["poses"]:
        positions = solve_pose(made, made.pose_params(pose), max_iterations=200).positions
        pose["targets"] = {n: made.marker_position(positions, n).tolist() for n in ("tip", "mid")}
    built = build_model(target_spec)
    baseline = run_stage(built, "input", tensions=None, anchors=None, threads=2)
    found = run_generic(built, [region], TENSIONS, 2)
    reached = float(np.max(found.stage.evaluation.error_max))
    missed = float(np.max(baseline.evaluation.error_max))
    assert missed > 1e-3  # the straight wire, at its best tensions, misses by over a millimetre
    assert reached < 0.1 * missed, (reached, missed)
