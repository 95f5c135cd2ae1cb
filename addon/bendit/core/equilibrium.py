"""Equilibrium of every pose of a built model, poses in parallel (the solver drops the GIL)."""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _native
from .model_build import BuiltModel

# Where the exact Hessian is indefinite, Newton steps on its convex part (one factorisation, no
# shift search), and its line search turns the edges (newton.hpp). In the design's solves a
# warm-started solve took 30 Newton iterations on average on the finger, and the finger's design
# 5.6 s instead of 12.7 s, to the same errors; a 1.7 m wire of r = 0.5 mm hanging under its
# weight takes 18 iterations, where plain Newton's 100 per load step did not reach it.
NEWTON = {"convex_beyond_residual": 0.0, "turn_edges": True}
# A residual within this factor of what round-off leaves is converged (newton.hpp): far from the
# origin the positions' own round-off (eps |x|) holds the residual above a fixed tolerance, and
# a cantilever 700 m out failed where one at the origin converged to the same shape.
ROUND_OFF_FACTOR = 4.0


@dataclass
class PoseSolution:
    state: Any  # _native.State
    params: Any  # _native.PoseParams
    report: Any  # _native.SolveReport
    positions: np.ndarray  # (num_nodes, 3)
    stress_ratio: np.ndarray  # per node

    @property
    def max_stress_ratio(self) -> float:
        return float(self.stress_ratio.max(initial=0.0))


def solve_pose(built: BuiltModel, params: Any, state: Any | None = None,
               solver: Any | None = None, max_iterations: int = 100,
               tolerance: float = 1e-9) -> PoseSolution:
    model = built.model
    solver = solver or _native.StaticSolver(model)
    state = state.copy() if state is not None else model.rest_state()
    report = solver.solve(params, state, max_iterations, tolerance, round_off_factor=ROUND_OFF_FACTOR, **NEWTON)
    positions = state.positions(model.num_nodes)
    return PoseSolution(state=state, params=params, report=report, positions=positions,
                        stress_ratio=_native.node_stress_ratio(model, state, params))


def solve_poses(built: BuiltModel, params: list[Any], threads: int = 2,
                solved: Callable[[int], None] | None = None) -> list[PoseSolution]:
    """Every pose's equilibrium; ``solved(k)`` as the k-th is in (a large wire's take seconds)."""
    count, lock = [0], threading.Lock()

    def solve(p: Any) -> PoseSolution:
        solution = solve_pose(built, p)
        with lock:
            count[0] += 1
            if solved is not None:
                solved(count[0])
        return solution

    if threads <= 1 or len(params) <= 1:
        return [solve(p) for p in params]
    with ThreadPoolExecutor(max_workers=threads) as pool:
        return list(pool.map(solve, params))
