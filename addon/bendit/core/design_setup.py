"""A native DesignProblem from a built model and the spec's poses, cables and options."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _native
from .equilibrium import NEWTON
from .model_build import BuiltModel

# The optimiser works on normalised variables, so every tension needs an upper bound; a cable
# without max_tension gets this one (ten times the paper's 10 N motors).
DEFAULT_MAX_TENSION = 100.0
DESIGN_ITERATIONS = 100  # Newton iterations per load step of a design's first solve from rest
DESIGN_TOLERANCE = 1e-10  # Newton's scaled residual in every design evaluation
# Load steps of that first solve (and of Stage 3's "do the picks hold" check, whose verdict
# changes the picks as the refinement's start would): a design whose equilibrium needs more fails.
DESIGN_LOAD_STEPS = 16
# Newton stops within this factor of the residual round-off leaves (SolveOptions): below it a
# design solve only chases noise (a third of the finger's iterations), and the gradient's error
# from a 1e-9 residual is far below the optimiser's tolerance.
DESIGN_ROUND_OFF = 4.0
# A pose warm-started from an accepted design gets this smaller budget: a solve that needs more
# is a step the optimiser rejects anyway, and these rejects (16 load steps of up to 100
# iterations, 0.3-1 s each) had taken 60 % of the leg's time. Its accepted warm solves took 1-5
# iterations; of the few that converged only by load stepping, most took 3 steps of ~13.
WARM_ITERATIONS = 30
WARM_LOAD_STEPS = 6
# ... and a Newton iteration whose line search has halved the step 12 times (to 2.4e-4) fails:
# such steps came in runs of hopeless iterations (a short finger run: 14 % fewer instructions,
# the same result).
WARM_BACKTRACKS = 12


def design_poses(built: BuiltModel, tensions: list[dict[str, float]] | None = None,
                 anchors: dict[str, list[float]] | None = None) -> list[Any]:
    poses = []
    for t, pose in enumerate(built.spec["poses"]):
        dp = _native.DesignPose()
        dp.base = built.pose_params(pose, tensions[t] if tensions else None, anchors)
        names = list(pose.get("targets", {}))
        built.set_markers(dp, names)
        dp.targets = np.array([pose["targets"][n] for n in names], float).reshape(-1, 3)
        poses.append(dp)
    return poses


def design_settings(built: BuiltModel, optimize_stiffness: bool, probe: bool = False) -> Any:
    """``probe``: also the first solve from rest gets the warm iterations and load steps (not its
    backtracks): for starts that are only scored, where one that fails scores inf instead of
    costing up to 16 load steps (the leg's Stage-3 rescue: 7 of its 28 s)."""
    options = built.spec["options"]
    s = _native.DesignSettings()
    s.optimize_stiffness = optimize_stiffness
    s.shared_stiffness = options["stage1_stiffness"] == "shared"
    s.cable_weight = options["cable_weight"]
    s.sparsity_weight = options["sparsity_weight"]
    s.sparsity_alpha = options["sparsity_alpha"]
    s.stress_limit = options["stress_limit"]
    s.gravity = np.asarray(built.spec.get("gravity", [0.0, 0.0, 0.0]), float)
    cables = built.spec["cables"]
    s.max_tension = np.array([c.get("max_tension", DEFAULT_MAX_TENSION) for c in cables], float)
    lo = [c.get("anchor_box", [c["anchor"], c["anchor"]])[0] for c in cables]
    hi = [c.get("anchor_box", [c["anchor"], c["anchor"]])[1] for c in cables]
    s.anchor_lo = np.array(lo, float).reshape(-1, 3)
    s.anchor_hi = np.array(hi, float).reshape(-1, 3)
    s.set_solver(WARM_ITERATIONS if probe else DESIGN_ITERATIONS, DESIGN_TOLERANCE,
                 WARM_LOAD_STEPS if probe else DESIGN_LOAD_STEPS, **NEWTON, round_off_factor=DESIGN_ROUND_OFF)
    s.warm_max_iterations = WARM_ITERATIONS
    s.warm_max_load_steps = WARM_LOAD_STEPS
    s.warm_max_backtracks = WARM_BACKTRACKS
    return s


def optimizer_options(built: BuiltModel, stage: str, threads: int) -> Any:
    options = built.spec["options"]
    o = _native.OptimizerOptions()
    o.stage = stage
    # by_stage: MMA, and the template stages go on with SLSQP (template_stages._two_legs)
    o.algorithm = "mma" if options["algorithm"] == "by_stage" else options["algorithm"]
    o.max_iterations = options["max_iterations"]
    o.tolerance = options["tolerance"]
    o.threads = threads
    o.stall_evaluations = options["stall_evaluations"]
    return o
