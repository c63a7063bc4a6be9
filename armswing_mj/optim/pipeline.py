"""From (arms, speed) to the best gait the optimiser can certify: starts, continuation, nesting.

A solve is a *multi-start*: each start is a local solve (:func:`armswing_mj.optim.solver.solve`)
and the result is the feasible one of least criterion, with every start's
record (status, C, violation, iterations, seconds) kept in the result's
``starts`` and hence in the gait file's ``meta.solver``. The starts are:

1. the default guess (:mod:`armswing_mj.optim.guess`), for arm modes with the arms seeded
   on the opposite-phase and the in-phase branch (:func:`~armswing_mj.optim.starts.arm_seed`) and still;
2. quasi-random starts around those seeds: a scrambled Sobol sequence (seeded: the same call
   gives the same starts) in a box of half-widths :data:`START_BOX` about each seed, the arm
   amplitude drawn in :data:`START_AMPLITUDE`, inside the bounds, up to ``starts`` starts in all
   (:data:`DEFAULT_STARTS`; :func:`guess_starts`);
3. every warm start given (neighbouring optima of a chain), as it is and with its
   arms re-seeded on the other branch (:func:`~armswing_mj.optim.starts.warm_starts`), and every seed (an
   optimum of another problem) as it is;
4. for passive arms, the bound-arm optimum at the same speed (solved with the
   same starts) with the arms released: hanging still and re-seeded on both
   branches (a good leg motion is most of a passive gait);
5. for a free shoulder stiffness, the best optimum of the fixed-stiffness
   problem it contains (k fixed at ``stiffness``, solved from the same starts and the
   fixed-stiffness warm starts and seeds; a given optimum of that very problem, same k and
   speed, is taken as it is, a multi-start's result already): the free problem is solved
   from it, so a converged result is never above that optimum (nesting, up to the solver's
   tolerance). A warm solve from free-stiffness neighbours alone (a chain's next point)
   nests nothing: its neighbours were nested;
6. for a gait with toe support (heel-off, :data:`armswing_mj.robot.phases.HEEL_OFF`), the best optimum of the
   flat-foot walk it contains (a warm gait of it, or solved from the same starts): as it is, toe support of no duration, a warm
   start (so a converged result is never above it), and with a toe support of each share of
   :data:`TOE_SHARES`, cold (the walk's optimum is a KKT point of heel-off's problem too where its toe
   share's bound is active: a cold start leaves it). Where the walk has no optimum (past its speed limit),
   the walk's guess starts instead, each on the toe for the last of :data:`TOE_SHARES`;
7. for arm modes from cold starts (``starts`` >= 1), a second round: the best optimum of the
   starts above with its arms re-seeded on the other branch (:func:`~armswing_mj.optim.starts.warm_starts`), solved on.
   The opposite-phase optimum of the margins problem at 1 m/s (C 1190.494) is reached by none of
   24 Sobol starts, from either branch's seed, yet from the in-phase optimum (1199.588) with its arms
   swapped in 24 iterations: the branches are each other's best starts.

Each start is solved with the full limits at once; a guess start that does not
converge so is solved again by continuation: the margins the paper does not
have (swing clearance, ZMP margin, least normal force; :class:`GaitLimits`)
scaled by each fraction of ``stages`` in turn. A point is declared not
converged only when every start fails.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np

from armswing_mj.optim.evaluation import evaluate
from armswing_mj.optim.export import gait_from_result
from armswing_mj.optim.passive_arms import arm_swing
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.result import DEFAULT_METHOD, Method, SolveResult, TraceRow
from armswing_mj.optim.solver import STATIONARY_TOL, solve
from armswing_mj.optim.starts import Start, guess_starts, warm_start, warm_starts
from armswing_mj.optim.variables import LEG_2
from armswing_mj.robot.arms import ArmConfig, as_arms
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.params import DEFAULT_LIMITS, DEFAULT_SAMPLES, DEFAULT_STARTS, GaitLimits, problem_limits
from armswing_mj.robot.phases import WALK, structure_named
from armswing_mj.robot.workers import pool_options, stop

#: Limits that the continuation from a guess relaxes (scaled by each stage's fraction).
CONTINUED_LIMITS = ("clearance", "zmp_margin", "normal_force_min")
#: Fractions of CONTINUED_LIMITS of the continuation stages; the last must be 1.
STAGES = (0.0, 0.5, 1.0)
#: Toe support's shares of single support the cold heel-off starts begin with, from the flat-foot optimum.
TOE_SHARES = (0.05, 0.2)


def scaled_limits(limits: GaitLimits, fraction: float) -> GaitLimits:
    """``limits`` with the margins of CONTINUED_LIMITS scaled by ``fraction``."""
    return dataclasses.replace(limits, **{name: fraction * getattr(limits, name) for name in CONTINUED_LIMITS})


@dataclasses.dataclass(frozen=True)
class ProblemSpec:
    """What builds a :class:`GaitProblem` (picklable, for worker processes)."""

    arms: ArmConfig
    speed: float
    limits: GaitLimits = DEFAULT_LIMITS
    samples: tuple[int, int] = DEFAULT_SAMPLES  # (n_ds, n_ss)
    structure: str = WALK.name  # robot.phases.STRUCTURES

    def build(self, limits: GaitLimits | None = None) -> GaitProblem:
        return GaitProblem(
            self.arms,
            self.speed,
            n_ds=self.samples[0],
            n_ss=self.samples[1],
            limits=self.limits if limits is None else limits,
            structure=structure_named(self.structure),
        )


def solve_start(
    spec: ProblemSpec,
    start: Start,
    *,
    stages: Sequence[float] = STAGES,
    progress: Callable[[TraceRow], None] | None = None,
    **solver_options: Any,
) -> SolveResult:
    """One start: solved at once with the full limits; a start marked ``continuation`` that does not
    converge so is solved again by continuation over ``stages`` (the margins scaled by each
    fraction in turn). The result is the full problem's, with the iterations, evaluations,
    seconds and trace of every solve."""
    if not stages or stages[-1] != 1.0:
        raise ValueError(f"continuation stages must end with 1.0 (the full margins); got {tuple(stages)}")
    done = 0  # iterations of the earlier stages: the progress counter runs on over the stages

    def counted(row: TraceRow) -> None:
        assert progress is not None  # counted is passed on only with a progress
        progress(dataclasses.replace(row, iteration=row.iteration + done))

    staged = None if progress is None else counted
    runs = [
        solve(spec.build(), start.x0, label=start.label, progress=staged, warm=not start.continuation, **solver_options)
    ]
    if start.continuation and not runs[0].converged:
        x0 = start.x0
        for fraction in stages:
            done += runs[-1].iterations
            limits = scaled_limits(spec.limits, fraction)
            runs.append(
                solve(
                    spec.build(limits),
                    x0,
                    label=f"{start.label}, margins x{fraction:g}",
                    progress=staged,
                    **solver_options,
                )
            )
            x0 = runs[-1].x
    final = runs[-1] if runs[-1].converged or not runs[0].converged else runs[0]
    return dataclasses.replace(
        final,
        label=start.label,
        iterations=sum(r.iterations for r in runs),
        evaluations=sum(r.evaluations for r in runs),
        seconds=sum(r.seconds for r in runs),
        trace=sum((r.trace for r in runs), ()),
    )


def best_of(
    results: Sequence[SolveResult], branch: str | None = None, arm_dofs: np.ndarray | None = None
) -> SolveResult:
    """The converged result of least criterion (the first of equals), else the least violating;
    with the records of all of them. With ``branch``, converged results whose arms swing on it
    come first (``arm_dofs``: the shoulder dofs)."""
    converged = [r for r in results if r.converged]
    if branch is not None and any(_phase(r, cast(np.ndarray, arm_dofs)) == branch for r in converged):
        converged = [r for r in converged if _phase(r, cast(np.ndarray, arm_dofs)) == branch]
    if converged:
        best = min(converged, key=lambda r: r.criterion)
    else:
        best = min(results, key=lambda r: r.max_violation)
    return dataclasses.replace(
        best,
        starts=tuple(r.record() for r in results),
        seconds=sum(r.seconds for r in results),
        iterations=sum(r.iterations for r in results),
        evaluations=sum(r.evaluations for r in results),
    )


def _phase(result: SolveResult, arm_dofs: np.ndarray) -> str:
    return arm_swing(result.evaluation.motion.qpos[:, arm_dofs])[1]


def _run(
    spec: ProblemSpec,
    starts: Sequence[Start],
    workers: int,
    progress: Callable[[TraceRow], None] | None,
    solver_options: dict[str, Any],
) -> list[SolveResult]:
    if workers <= 1 or len(starts) <= 1:
        return [solve_start(spec, s, progress=progress, **solver_options) for s in starts]
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, len(starts)), **pool_options())
    try:
        futures = [pool.submit(solve_start, spec, s, **solver_options) for s in starts]
        results = []
        for f in futures:
            results.append(f.result())
            r = results[-1]
            if progress is not None:
                progress(
                    TraceRow(f"{r.label} ({r.status.value})", r.iterations, r.criterion, r.max_violation, r.seconds)
                )
    except BaseException:  # Ctrl-C, SIGTERM or a start's error: the workers stop at once, not drained
        stop(pool)
        raise
    pool.shutdown(wait=True)
    return results


@dataclasses.dataclass(frozen=True, kw_only=True)
class Multistart:
    """What a multi-start solves and how: every option of :func:`optimize`, declared once.

    Args:
      arms: the :class:`ArmConfig` (a mode name: its arms without a spring); a free stiffness is
        nested: the optimum with k fixed at ``arms.stiffness`` is a start.
      problem: a problem variant of :data:`armswing_mj.robot.params.PROBLEMS` (its margins replace
        those of ``limits``); None: ``limits`` as given (default: the paper's problem).
      starts: default guess plus perturbations (0: none; then ``warm`` or ``x0`` must be given).
      warm: neighbouring optima, each a start as it is and with its arms re-seeded on the other branch.
      seeds: optima of other problems (a study chain's ``seeds``), each one start as it is; a seed of
        the fixed-k problem a free k contains is nested like a warm start. x0: one more start.
      seed: of the perturbations. workers: processes for the starts (1: in this process,
        with a progress line per iteration). method, solver_options (e.g. max_iterations): for :func:`solve`.
      branch: ``opposite`` or ``in phase``: follow one arm branch (paper Sect. 4.3): only starts
        seeded on it, and the best result among those whose arms end on it.
      samples: (n_ds, n_ss), the samples of double and single support (odd, >= 3).
      structure: the gait's phases (:data:`armswing_mj.robot.phases.STRUCTURES`): ``walk`` (the paper's) or
        ``heel_off`` (bound and active arms), nested on the walk's optimum.

    """

    arms: ArmConfig | str
    speed: float
    problem: str | None = None
    limits: GaitLimits = DEFAULT_LIMITS
    starts: int = DEFAULT_STARTS
    warm: Sequence[Gait] = ()
    seeds: Sequence[Gait] = ()
    x0: np.ndarray | None = None
    seed: int = 0
    workers: int = 1
    method: Method | str = DEFAULT_METHOD
    branch: str | None = None
    samples: tuple[int, int] = DEFAULT_SAMPLES
    structure: str = WALK.name
    solver_options: dict[str, Any] = dataclasses.field(default_factory=dict)


def optimize(
    spec: Multistart, *, progress: Callable[[TraceRow], None] | None = None
) -> tuple[GaitProblem, SolveResult]:
    """The best gait of ``spec.arms`` at ``spec.speed`` (m/s) over the starts of the module docstring
    (:class:`Multistart`); ``progress`` is called with each iteration's :class:`TraceRow`.

    Returns (problem, result); result.starts holds every start's record.
    """
    starts, branch = spec.starts, spec.branch
    if not (isinstance(starts, int) and starts >= 0):
        raise ValueError(f"starts must be an integer >= 0; got {starts!r}")
    limits = problem_limits(spec.problem, spec.limits) if spec.problem is not None else spec.limits
    arms = as_arms(spec.arms)
    built = ProblemSpec(arms, float(spec.speed), limits, cast("tuple[int, int]", tuple(spec.samples)), spec.structure)
    problem = built.build()
    options: dict[str, Any] = dict(spec.solver_options, method=spec.method)
    if branch not in (None, "opposite", "in phase") or (branch and not arms.has_shoulders):
        raise ValueError(f"branch must be 'opposite' or 'in phase' for arm modes, or None; got {branch!r} ({arms})")
    todo = _starts(spec, problem, arms, limits, progress)
    if not todo:
        raise ValueError("no start: give starts >= 1, a warm start, a seed or x0")
    stationary_tol = options.pop("stationary_tol", STATIONARY_TOL)
    results = _run(built, todo, spec.workers, progress, dict(options, stationary_tol=None))
    best = best_of(results, branch=branch, arm_dofs=problem.biped.arm_dofs)
    if arms.has_shoulders and starts and best.converged:  # the best with its arms on the other branch
        label = f"best start ({best.label})"
        swapped = [
            s
            for s in warm_starts(problem, gait_from_result(problem, best), label=label, branch=branch)
            if s.label != label
        ]
        results += _run(built, swapped, spec.workers, progress, dict(options, stationary_tol=None))
        best = best_of(results, branch=branch, arm_dofs=problem.biped.arm_dofs)
    return problem, _stationary(built, best, stationary_tol, progress, options)


def _starts(
    spec: Multistart,
    problem: GaitProblem,
    arms: ArmConfig,
    limits: GaitLimits,
    progress: Callable[[TraceRow], None] | None,
) -> list[Start]:
    """The first round's starts: the guesses (seeded branch guesses and Sobol points), each warm gait's and
    seed's, ``x0``, and the nested optima (passive arms: the bound-arm one; a free k: the fixed-k one)."""
    branch, warm, seeds = spec.branch, list(spec.warm), list(spec.seeds)
    if problem.layout.toe_support:
        return _toe_support_starts(spec, problem, progress)
    todo = guess_starts(problem, spec.starts, seed=spec.seed, branch=branch) if spec.starts else []
    for g in warm:
        todo += warm_starts(problem, g, branch=branch)
    for g in seeds:
        todo += warm_starts(
            problem, g, label=f"seed {g.meta.speed:g} m/s, k {g.stiffness:g}", branch=branch, reseed=False
        )
    if spec.x0 is not None:
        todo.append(Start("given", problem.layout.check(spec.x0), False))
    nested: dict[str, Any] = {"problem": None, "limits": limits, "seeds": (), "x0": None, "branch": None}
    if arms.swinging_freely and spec.starts and not arms.free:
        bound_problem, bound = optimize(dataclasses.replace(spec, arms="bound", warm=(), **nested), progress=progress)
        if bound.converged:
            todo += warm_starts(
                problem, gait_from_result(bound_problem, bound), label="bound-arm optimum", branch=branch
            )
    nested_warm = [g for g in (*warm, *seeds) if not g.meta.free_stiffness]
    own = [
        g
        for g in nested_warm
        if g.stiffness == arms.stiffness and float(g.meta.speed) == float(spec.speed) and g.mode == arms.mode
    ]
    if arms.free and own:  # an optimum of the very fixed-k problem, a multi-start's result: nested as it is
        todo.append(Start(f"fixed-k optimum (k = {arms.stiffness:g})", warm_start(own[0], problem), False))
    elif arms.free and (spec.starts or nested_warm):
        fixed_spec = dataclasses.replace(spec, arms=arms.fixed(), warm=tuple(nested_warm), **nested)
        fixed_problem, fixed = optimize(fixed_spec, progress=progress)
        if fixed.converged:
            values = dict(zip(fixed_problem.layout.names, fixed.x))
            x_nest = np.array([values.get(n, arms.stiffness) for n in problem.layout.names])
            todo.append(Start(f"fixed-k optimum (k = {arms.stiffness:g})", x_nest, False))
    return todo


def _toe_support_starts(
    spec: Multistart, problem: GaitProblem, progress: Callable[[TraceRow], None] | None
) -> list[Start]:
    """The starts of a gait with toe support: the flat-foot walk's optimum, with toe support of no duration
    (warm) and of each share of :data:`TOE_SHARES` (cold). A warm gait of that walk (same arms and speed, the
    walk's structure) is its optimum, taken as it is; else the walk is solved by its own multi-start."""
    own = [
        g
        for g in spec.warm
        if g.structure is WALK and g.arms == as_arms(spec.arms) and float(g.meta.speed) == float(spec.speed)
    ]
    if own:
        names, x_walk, end = own[0].meta.variable_names, np.array(own[0].meta.variables), own[0]
    else:
        walk_problem, walk = optimize(dataclasses.replace(spec, structure=WALK.name), progress=progress)
        if not walk.converged:  # no walk to nest on (past its speed limit): the walk's own guesses, on the toe
            return [
                Start(
                    f"{s.label}, toe support {TOE_SHARES[-1]:g}",
                    _embedded(
                        problem, walk_problem.layout.names, s.x0, evaluate(walk_problem, s.x0).motion, TOE_SHARES[-1]
                    ),
                    True,
                    s.arms,
                )
                for s in guess_starts(walk_problem, spec.starts, seed=spec.seed, branch=spec.branch)
            ]
        names, x_walk, end = walk_problem.layout.names, walk.x, walk.evaluation.motion
    return [
        Start(
            f"flat-foot optimum, toe support {share:g}",
            _embedded(problem, cast("tuple[str, ...]", names), x_walk, end, share),
            share > 0,
        )
        for share in (0.0, *TOE_SHARES)
    ]


def _embedded(problem: GaitProblem, names: Sequence[str], x_walk: np.ndarray, end: Any, share: float) -> np.ndarray:
    """A walk's variables ``x_walk`` (its layout's ``names``) in heel-off's: the swing leg at T from the walk's
    last sample (``end``: its motion or gait), the toe support ``share`` of single support."""
    values = dict(zip(names, x_walk))
    for state, rows in (("q_end_leg_2", end.qpos), ("v_end_leg_2", end.qvel)):
        values |= {f"{state}.{joint}": rows[-1, problem.biped.joint_names.index(joint)] for joint in LEG_2}
    return np.array([values.get(n, share) for n in problem.layout.names])  # toe_share the one name left


def _stationary(
    spec: ProblemSpec,
    best: SolveResult,
    stationary_tol: float | None,
    progress: Callable[[TraceRow], None] | None,
    options: dict[str, Any],
) -> SolveResult:
    """A multi-start's best, solved on from itself until a fresh-Hessian restart gains at most
    ``stationary_tol`` of C (:func:`armswing_mj.optim.solver.solve`): the starts are compared as SLSQP
    leaves them and only the winner is confirmed (polishing every start, the cold multi-starts at
    0.7 m/s took 24.0 s for bound arms and 33.7 s for active ones; confirming the winner, 14.9 and
    17.1 s, to the same optima). Its start record holds the confirmed C and the iterations of both solves."""
    if stationary_tol is None or not best.converged or Method(options["method"]) is not Method.SLSQP:
        return best
    again = solve(spec.build(), best.x, label=best.label, progress=progress, stationary_tol=stationary_tol, **options)
    if not (again.converged and again.criterion <= best.criterion):
        return best
    records, done = [], False
    for r in best.starts:
        if not done and r["label"] == best.label and r["criterion"] == best.criterion:
            r = dict(
                again.record(),
                iterations=r["iterations"] + again.iterations,
                seconds=round(r["seconds"] + again.seconds, 3),
            )
            done = True
        records.append(r)
    return dataclasses.replace(
        again,
        starts=tuple(records),
        iterations=best.iterations + again.iterations,
        evaluations=best.evaluations + again.evaluations,
        seconds=best.seconds + again.seconds,
        trace=best.trace + again.trace,
    )
