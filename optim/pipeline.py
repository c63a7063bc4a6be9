"""One call from (mode, speed) to a solved gait: guess or warm start, solve, report."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from armswing_mj.gaitfile import Gait
from optim.guess import initial_guess
from optim.problem import GaitProblem
from optim.solver import SolveResult, TraceRow, solve


def warm_start(gait: Gait, problem: GaitProblem) -> np.ndarray:
    """Variables of a neighbouring solution, for ``problem``.

    The joint rates are scaled by the ratio of the speeds (a gait at speed V
    sweeps the same angles in a time proportional to 1/V); the rest is kept.
    """
    names = gait.meta.get("variable_names")
    if list(names or []) != list(problem.layout.names):
        raise ValueError(f"warm start needs a {problem.layout.mode} gait with variables {problem.layout.size}; "
                         f"got a {gait.mode} gait with {len(names or [])}")
    x = np.array(gait.meta["variables"], float)
    ratio = problem.speed / float(gait.meta["speed"])
    for group in ("v_ds", "v_end"):
        x[problem.layout.slice(group)] *= ratio
    return x


def optimize(mode: str, speed: float, *, stiffness: float = 0.0, x0: np.ndarray | None = None,
             progress: Callable[[TraceRow], None] | None = None, **solver_options) -> tuple[GaitProblem, SolveResult]:
    """Solve the optimal gait of ``mode`` at ``speed`` (m/s) from ``x0`` or the default guess."""
    problem = GaitProblem(mode, speed, stiffness=stiffness)
    if x0 is None:
        x0 = initial_guess(problem.biped, problem.layout, problem.speed)
    return problem, solve(problem, x0, progress=progress, **solver_options)
