"""One call from (mode, speed) to a solved gait: guess or warm start, solve, report."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from armswing_mj.gaitfile import Gait
from armswing_mj.params import DEFAULT_LIMITS, GaitLimits
from optim.guess import initial_guess
from optim.problem import GaitProblem
from optim.solver import SolveResult, TraceRow, solve


def warm_start(gait: Gait, problem: GaitProblem) -> np.ndarray:
    """Variables of a neighbouring solution, for ``problem``.

    The joint rates are scaled by the ratio of the speeds (a gait at speed V
    sweeps the same angles in a time proportional to 1/V); the rest is kept.
    """
    names = list(gait.meta.get("variable_names") or [])
    wanted = list(problem.layout.names)
    if [n for n in names if n != "stiffness"] != [n for n in wanted if n != "stiffness"]:
        raise ValueError(f"warm start needs a {problem.layout.mode} gait with variables {problem.layout.size}; "
                         f"got a {gait.mode} gait with {len(names)}")
    values = dict(zip(names, gait.meta["variables"]))
    values.setdefault("stiffness", gait.stiffness)  # a fixed-k gait starts a free-k solve at its k
    x = np.array([values[n] for n in wanted], float)
    ratio = problem.speed / float(gait.meta["speed"])
    for group in ("v_ds", "v_end"):
        x[problem.layout.slice(group)] *= ratio
    if problem.layout.mode == "passive":
        x[problem.layout.slice("arm_0")][2:] *= ratio
    return x


#: Limits that the continuation from the default guess relaxes (scaled by 0, then 0.5, then 1).
CONTINUED_LIMITS = ("clearance", "zmp_margin", "normal_force_min")


def scaled_limits(limits: GaitLimits, fraction: float) -> GaitLimits:
    """``limits`` with the margins of CONTINUED_LIMITS scaled by ``fraction``."""
    return dataclasses.replace(limits, **{name: fraction * getattr(limits, name) for name in CONTINUED_LIMITS})


def optimize(mode: str, speed: float, *, stiffness: float = 0.0, free_stiffness: bool = False,
             x0: np.ndarray | None = None,
             limits: GaitLimits = DEFAULT_LIMITS, stages: tuple[float, ...] = (0.0, 0.5, 1.0),
             progress: Callable[[TraceRow], None] | None = None,
             **solver_options) -> tuple[GaitProblem, SolveResult]:
    """Solve the optimal gait of ``mode`` at ``speed`` (m/s) from ``x0`` or the default guess.

    From the default guess the solve is a continuation: the margins the paper
    does not have (swing clearance, ZMP margin, least normal force; see
    :class:`GaitLimits`) are scaled by each fraction of ``stages`` in turn, each
    stage starting where the previous one stopped. From the raw guess (its
    swing foot dips below the floor) SLSQP's linearised constraints are often
    incompatible with the full margins. A given ``x0`` (a warm start) is solved
    with the full limits at once. The result is the last stage's, with the
    iterations, evaluations, seconds and trace of all stages. With
    ``free_stiffness`` the shoulder stiffness is a variable, started at ``stiffness``.
    """
    problem = GaitProblem(mode, speed, stiffness=stiffness, free_stiffness=free_stiffness, limits=limits)
    earlier: list[SolveResult] = []
    if x0 is None:
        x0 = initial_guess(problem.biped, problem.layout, problem.speed)
        if free_stiffness:
            x0[problem.layout.slice("stiffness")] = stiffness
        for fraction in stages[:-1]:
            stage = GaitProblem(mode, speed, stiffness=stiffness, free_stiffness=free_stiffness,
                                limits=scaled_limits(limits, fraction))
            earlier.append(solve(stage, x0, progress=progress, **solver_options))
            x0 = earlier[-1].x
    result = solve(problem, x0, progress=progress, **solver_options)
    if earlier:
        result = dataclasses.replace(
            result, iterations=result.iterations + sum(r.iterations for r in earlier),
            evaluations=result.evaluations + sum(r.evaluations for r in earlier),
            seconds=result.seconds + sum(r.seconds for r in earlier),
            trace=sum((r.trace for r in earlier), ()) + result.trace)
    return problem, result
