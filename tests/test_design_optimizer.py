"""The design optimiser: its stop when equilibria keep failing (it returns the best point so far
instead of paying a failed Newton solve, with load stepping, for every remaining evaluation),
and the algorithm `auto` picks by the stage's size."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from bendit import _native
from bendit.core.design_setup import design_poses, design_settings, optimizer_options
from bendit.core.model_build import build_model
from bendit.pipeline import design_spec
from bendit.spec import normalize_spec
from design_cases import variant
from random_wires import softened_targets

DATA = Path(__file__).parent / "data"


def test_evaluations_without_equilibrium_in_a_row_stop_the_optimiser():
    built = build_model(normalize_spec(variant()))
    poses = design_poses(built)
    solver = _native.StaticSolver(built.model)
    states = []
    for pose in poses:
        state = built.model.rest_state()
        assert solver.solve(pose.base, state, 200, 1e-12).converged
        states.append(state)
    settings = design_settings(built, False)
    # One Newton step and no load stepping: only the warm-started initial point converges.
    settings.set_solver(1, 1e-10, max_load_steps=1)
    settings.warm_max_iterations = settings.warm_max_load_steps = 1
    problem = _native.DesignProblem(built.model, poses, settings)
    problem.set_warm_states(states)
    options = optimizer_options(built, "input", 1)
    options.stall_evaluations = 0
    options.max_failed_in_a_row = 7
    result = _native.optimize_design(problem, problem.initial_point(), options)
    assert result.z.size and "7 steps in a row had no equilibrium" in result.message
    assert result.iterations == 8  # the converged start, then seven failures


def _stage1(segment_length: float, algorithm: str):
    spec = variant()
    spec["rods"][0]["segment_length"] = segment_length
    built = build_model(normalize_spec(spec))
    problem = _native.DesignProblem(built.model, design_poses(built), design_settings(built, True))
    options = optimizer_options(built, "material", 1)
    options.algorithm = algorithm
    options.max_iterations = 2
    return problem, _native.optimize_design(problem, problem.initial_point(), options)


@pytest.mark.parametrize(("segment_length", "expected"), [(0.005, "slsqp"), (0.0004, "mma")])
def test_auto_runs_slsqp_on_a_small_stage_and_mma_on_a_large_one(segment_length, expected):
    problem, result = _stage1(segment_length, "auto")
    assert (problem.num_variables <= 200) == (expected == "slsqp")
    assert result.status != "failed" and result.algorithm == expected


def test_slsqp_by_name_is_refused_on_a_stage_too_large_for_a_dense_method():
    problem, result = _stage1(0.0004, "slsqp")
    assert problem.num_variables > 200
    assert result.status == "failed" and "slsqp is dense and limited to 200 variables" in result.message


def test_a_refused_stage_says_why_in_the_notes():
    # The reason was only in stages[*].message; stderr said "failed" and nothing more.
    spec = variant()
    spec["rods"][0]["segment_length"] = 0.0004
    spec["options"] = {"stages": ["material"], "algorithm": "slsqp", "max_iterations": 2}
    result = design_spec(spec)
    assert result["status"] == "failed"
    reason = "material: failed: slsqp is dense and limited to 200 variables"
    assert any(n.startswith(reason) for n in result["notes"]), result["notes"]


def test_slsqp_recovers_a_known_softening_in_stage1():
    # Targets from the cantilever with bending and twist softened 10x over 40-60 % of its
    # length: Stage 1 without the sparsity prior has that exact answer. Tensions cost enough
    # (1 N as much as 10 mm) that the baseline cannot bend the round wire there by pulling harder.
    spec = variant()
    spec["options"] = {"stages": ["material"], "sparsity_weight": 0.0, "algorithm": "auto", "cable_weight": 1e-4}
    built = build_model(normalize_spec(spec))
    lengths = built.model.rest_edge_length
    middle = (np.cumsum(lengths) - 0.5 * lengths) / lengths.sum()
    soft = (middle > 0.4) & (middle < 0.6)
    for pose, targets in zip(spec["poses"], softened_targets(built, spec["poses"], np.where(soft, 0.1, 1.0)),
                             strict=True):
        pose["targets"] = targets
    result = design_spec(spec)
    base, material = result["stages"]
    assert material["algorithm"] == "slsqp"
    assert base["error_max"] > 3e-3 and material["error_max"] < 1e-4
    assert set(np.flatnonzero(soft)) <= set(result["rods"][0]["labelled_edges"])


def test_a_stage_whose_budget_went_on_repeated_points_reports_converged_not_max_iterations():
    """No targets: the objective is the cable cost alone, MMA soon asks for the same point again
    and again, and NLopt's count of asks reaches the budget after a few new points."""
    spec = variant()
    for pose in spec["poses"]:
        pose["targets"] = {}
    spec["options"] = {"stages": ["material"], "max_iterations": 30}
    result = design_spec(spec)
    stages = {s["name"]: s for s in result["stages"]}
    assert stages["material"]["iterations"] < 15 and stages["material"]["status"] == "converged", stages


@pytest.mark.parametrize(("algorithm", "shape_stages"), [("by_stage", "mma, then slsqp"), ("mma", "mma")])
def test_by_stage_runs_the_template_stages_on_mma_then_slsqp_and_the_others_on_mma(algorithm, shape_stages):
    spec = variant()
    spec["options"] = {"max_iterations": 40, **({} if algorithm == "by_stage" else {"algorithm": algorithm})}
    ran = {s["name"]: s for s in design_spec(spec)["stages"]}
    assert ran["input"]["algorithm"] == ran["material"]["algorithm"] == "mma"
    assert ran["generic"]["algorithm"] == ran["fabricable"]["algorithm"] == shape_stages
    assert all(s["iterations"] <= 40 for s in ran.values())  # the two legs share the budget


@pytest.mark.parametrize("algorithm", ["slsqp", "mma"])
def test_the_monitor_shows_the_best_point_so_far_not_the_last_trial(algorithm):
    # Progress had shown the last evaluated point: a trial with every tension at zero read as
    # the stage's error (the unloaded wire's) between two good points. Stopped after any number
    # of evaluations, the monitor shows what the stage returns.
    spec = variant()
    spec["rods"][0]["segment_length"] = 0.005
    built = build_model(normalize_spec(spec))
    for budget in range(3, 40, 2):
        problem = _native.DesignProblem(built.model, design_poses(built), design_settings(built, True))
        options = optimizer_options(built, "material", 1)
        options.algorithm, options.max_iterations, options.stall_evaluations = algorithm, budget, 0
        monitor = _native.DesignMonitor()
        result = _native.optimize_design(problem, problem.initial_point(), options, monitor)
        shown = monitor.snapshot()
        assert (shown.objective, shown.error_max) == (result.best.objective, max(result.best.error_max)), budget


def test_a_stages_progress_counts_on_across_its_legs():
    # Stage 1 runs without the prior, then with it; the template stages MMA, then SLSQP. Each
    # leg's count had started from 1 again ("[generic] iteration 25" then "iteration 1").
    spec = json.loads((Path(__file__).parent / "data" / "finger.json").read_text())
    spec["options"] = {"max_iterations": 200, "stages": ["material", "generic"]}
    reports: list[dict] = []
    design_spec(spec, progress=reports.append)
    for stage in ("material", "generic"):
        counts = [r["iteration"] for r in reports if r["stage"] == stage]
        assert len(counts) >= 3 and counts == sorted(counts), (stage, counts)
        assert all(r["error_max"] > 0 for r in reports if r["stage"] == stage and r["iteration"] > 0)


@pytest.mark.parametrize("stages", [[], ["material"]])
def test_a_cable_whose_max_tension_is_zero_stays_slack_and_changes_nothing(stages):
    # Its tension had no room (0 <= tau <= 0): the start divided by the empty range and every
    # objective was nan, the result unwritable. Now the design is the one without that cable.
    spec = json.loads((DATA / "minimal_finger.json").read_text())
    spec["options"] = {"stages": stages, "max_iterations": 30}
    spare = json.loads(json.dumps(spec))
    spare["cables"].append({**spec["cables"][0], "name": "spare", "max_tension": 0.0})
    for pose in spare["poses"]:
        pose["tensions"]["spare"] = 0.0
    alone, with_spare = design_spec(spec), design_spec(spare)
    assert with_spare["status"] == alone["status"]
    assert all(p["tensions"]["spare"] == 0.0 and p["converged"] for p in with_spare["poses"])
    assert [s["error_max"] for s in with_spare["stages"]] == [s["error_max"] for s in alone["stages"]]
    flexor = [[p["tensions"]["flexor"] for p in r["poses"]] for r in (with_spare, alone)]
    assert flexor[0] == flexor[1]


class _Leg:
    """An optimiser run's result as _two_legs reads it."""

    def __init__(self, status: str, iterations: int, message: str = "", algorithm: str = "") -> None:
        self.status, self.iterations, self.message, self.algorithm = status, iterations, message, algorithm
        self.z = np.array([0.5])
        self.best = type("Best", (), {"states": []})()


def test_by_stage_goes_on_with_mma_where_slsqp_gives_up_on_its_own(monkeypatch):
    """NLopt's SLSQP can stop with "bug: more than iter SQP iterations" at a good point: the
    stage, and the whole design, had ended "failed" (exit 1) where MMA alone converged."""
    from bendit.core import template_stages

    legs = iter([_Leg("converged", 10, algorithm="mma"),
                 _Leg("failed", 40, "bug: more than iter SQP iterations", "slsqp"),
                 _Leg("converged", 30, "stopped: the best point stopped improving", "mma")])
    starts = []

    def run(problem, z0, options, progress, cancel, done=0):
        starts.append((options.algorithm, options.max_iterations, done))
        return next(legs)

    monkeypatch.setattr(template_stages, "_run_native", run)
    problem = type("Problem", (), {"num_variables": 8, "initial_point": lambda self: np.zeros(8),
                                   "set_warm_states": lambda self, states: None})()
    options = type("Options", (), {"max_iterations": 100, "algorithm": "mma"})()
    result, used, algorithm, message = template_stages._two_legs(problem, options, "by_stage", None, None)
    assert starts == [("mma", 10, 0), ("slsqp", 90, 10), ("mma", 50, 50)]
    assert result.status == "converged" and used == 80
    assert algorithm == "mma, then slsqp, then mma"
    assert message.startswith("SLSQP stopped (bug: more than iter SQP iterations); MMA went on")


def test_a_design_where_slsqp_gives_up_converges():
    """Two legs joined to a body at one node, gravity and feet: its template stages' SLSQP legs
    gave up after 58 and 41 of 500 evaluations (the design audit)."""
    result = design_spec(json.loads((Path(__file__).parent / "data" / "two_legs_by_stage.json").read_text()),
                         threads=1)
    assert result["status"] == "converged", [(s["name"], s["status"], s.get("message")) for s in result["stages"]]
    assert all(s["status"] != "failed" for s in result["stages"])
    assert result["summary"]["fabricable"]
    assert result["summary"]["error_max"] < result["stages"][0]["error_max"]
