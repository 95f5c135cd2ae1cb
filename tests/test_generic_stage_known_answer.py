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
    # MMA is still improving at the default 500 evaluations on the first case (0.165 mm there,
    # 0.144 at 1000): the budget is the case's, so that the test asks whether the stage finds
    # the answer, not how fast.
    spec["options"] = {"cable_weight": 0.0, "max_iterations": 1000}
    return normalize_spec(spec)


def _known_targets(known: dict[str, float]) -> tuple[dict, Region]:
    """The spec with its targets where a wire with one generic template at ``known`` (w, h1,
    h2 in units of l, θ in radians) puts the markers, and that template's region."""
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
    return target_spec, region


KNOWN = [
    {"w": 0.2, "h1": 1.0, "h2": 0.3, "theta": 0.0},
    {"w": 0.1, "h1": -1.5, "h2": 1.2, "theta": 0.5},  # out of the cable's plane
]


@pytest.mark.parametrize("known", KNOWN)
def test_the_generic_stage_reaches_targets_a_known_template_makes(known):
    target_spec, region = _known_targets(known)
    built = build_model(target_spec)
    baseline = run_stage(built, "input", tensions=None, anchors=None, threads=2)
    found = run_generic(built, [region], TENSIONS, 2)
    reached = float(np.max(found.stage.evaluation.error_max))
    missed = float(np.max(baseline.evaluation.error_max))
    assert missed > 1e-3  # the straight wire, at its best tensions, misses by over a millimetre
    assert reached < 0.1 * missed, (reached, missed)


def test_a_generic_start_without_equilibrium_falls_back_to_the_straight_template(monkeypatch):
    """Where the wire with the database's matched samples has no equilibrium under Stage 1's
    tensions (reachable seed 9: soft samples buckling, which had ended the design as the input
    wire), the stage starts again from the straight T_G, the input wire."""
    from bendit.core import template_stages

    target_spec, region = _known_targets(KNOWN[0])
    built = build_model(target_spec)
    stage1 = run_stage(built, "material", tensions=None, anchors=None, threads=2)
    stiffness = [p.edge_stiffness for p in stage1.evaluation.params]
    starts = []
    real = template_stages.run_shape

    def run_shape(built0, name, slots, initial, *args):
        starts.append(np.array(initial))
        if len(starts) == 1:
            raise RuntimeError("stage generic: equilibrium failed at the initial design")
        return real(built0, name, slots, initial, *args)

    monkeypatch.setattr(template_stages, "run_shape", run_shape)
    found = run_generic(built, [region], stage1.tensions, 2, stiffness=stiffness)
    assert len(starts) == 2
    names = found.shape.slots[0].names
    straight = dict(zip(names, starts[1], strict=True))
    assert straight["h1"] == straight["h2"] == 0.0
    assert not np.allclose(starts[0], starts[1])  # the first start was the matched sample
    assert np.isfinite(found.stage.evaluation.error_max).all()
