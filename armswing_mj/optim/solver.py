"""Local solves of the gait problem with exact derivatives, and an honest report.

The derivatives come from the CasADi transcription (:mod:`armswing_mj.optim.derivatives`);
the verdict does not trust them: the returned point is evaluated again
(:func:`armswing_mj.optim.evaluation.evaluate`, Appendix A's split) and its samples handed to
MuJoCo's laws (:mod:`armswing_mj.robot.laws`: contacts, eq. 1, eq. 5, periodicity, and every
inequality row re-computed from MuJoCo's read-outs). A result is ``CONVERGED`` only when the method
reports success, the rows hold to ``feasibility_tol`` both as the transcription and as MuJoCo
computes them, and every law holds to its tolerance. Two methods:

- ``ipopt`` (default, :data:`DEFAULT_METHOD`): CasADi's IPOPT (shipped in CasADi's wheel) with the exact Hessian
  of the Lagrangian, on the problem with the double-support split free (r2x of
  each double-support sample a variable, so that C has no kinks:
  :class:`armswing_mj.optim.transcription.ProblemTranscriber`) and each two-sided limit
  (torque, joint rate, joint range) one ranged row (:meth:`Transcription.ranged`: 2,421
  rows become 1,371 at active arms, a linear-algebra step 19 ms -> 9.6 ms), converged on
  IPOPT's KKT test (``tol``: stationarity, feasibility and complementarity,
  scaled) and then by the verdict; the adaptive barrier from a cold start, a small
  monotone one from a warm start (:data:`IPOPT_COLD`, :data:`IPOPT_WARM`). Fewer
  iterations than SLSQP, each dearer (``benchmarks/bench_optimize.py`` compares
  them), and the same path under the numeric settings that send SLSQP elsewhere
  (``scripts/probe_reproducibility.py``). An IPOPT optimum the verdict refuses (the
  free split kept a limit that Appendix A's r2x breaks: measured at active arms,
  2 m/s, torque 1.6e-3 over with r2x 3.7 N off) is polished by SLSQP on the problem
  itself from there, in what is left of ``max_iterations`` (there: 9 iterations,
  0.2 s, to SLSQP's own optimum); the message says so.
- ``slsqp``: scipy's SLSQP with the exact Jacobians (19-31 variables and about
  2,400 inequality rows suit its dense QP); the default before, kept to compare.

BLAS runs single-threaded inside a solve, so the iterates do not depend on the
machine's thread count.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
import threadpoolctl

from armswing_mj.optim import compiled
from armswing_mj.optim.derivatives import ExactDerivatives, Family, free_split
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.result import DEFAULT_METHOD, Method, SolveResult, Status, TraceRow, verdict
from armswing_mj.optim.slsqp import Derivatives, solve_slsqp
from armswing_mj.optim.transcription import parameter_values
from armswing_mj.robot.params import MAX_ITERATIONS

#: Restarts of an SLSQP solve that stops short at a point of lower C than any converged one: measured
#: (active, 0.8 m/s, from the 0.7 m/s optimum): after one restart it stopped at C 410.6 (feasible to
#: 8e-7), and the other start's 434.4 won; after up to six it converged at 410.4.
RESTARTS = 5
#: A converged SLSQP point is restarted with a fresh quasi-Newton Hessian until a restart lowers C by
#: at most this fraction: SLSQP's BFGS model can stall and report success short of the optimum
#: (measured on the study's optima: bound 0.7 m/s went 337.64 -> 335.44 over five restarts, while
#: the 1 m/s optima moved by less than 2e-5).
STATIONARY_TOL = 1e-6
#: IPOPT's options for a cold start (a template guess or a perturbation of it): the adaptive barrier update.
#: With IPOPT's monotone default, every start at passive arms 1 m/s (the 3 seeds and 5 perturbations of
#: the guess) ended at C 764.597; adaptive, the 3 seeds at 659.055 (SLSQP: 659.056 in 1509 iterations),
#: and active arms at 1 m/s from the opposite-phase seed at 618.784 (the study's best; monotone 641.627).
IPOPT_COLD = {"mu_strategy": "adaptive"}
#: IPOPT's options for a warm start (an optimum of a neighbouring problem): a barrier parameter this small
#: and starts pushed this little off the bounds. With IPOPT's defaults (barrier 0.1) the first steps
#: leave the neighbourhood: measured from gaits/paper/bound_1.0 (C 649.882), IPOPT ended at 769.206 in
#: 51 iterations (adaptive, as cold: 769.206 in 43); with these, at 649.832 in 14 (0.7 s).
IPOPT_WARM = {
    "mu_init": 1e-6,
    "bound_push": 1e-8,
    "bound_frac": 1e-8,
    "slack_bound_push": 1e-8,
    "slack_bound_frac": 1e-8,
}
#: IPOPT's return statuses of a point it accepts as optimal
_IPOPT_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class _CasadiOpenBLAS(threadpoolctl.OpenBLASController):  # type: ignore[misc]
    """The OpenBLAS bundled in CasADi's wheel (under MUMPS, IPOPT's linear solver): left alone, its
    threads spin in sched_yield between calls, measured at 2.5 s of system time in a 7 s solve, a
    core's worth where starts run in parallel on 2 cores."""

    filename_prefixes = ("libcasadi-tp-openblas",)


threadpoolctl.register(_CasadiOpenBLAS)


def solve(
    problem: GaitProblem,
    x0: np.ndarray,
    *,
    method: Method | str = DEFAULT_METHOD,
    derivatives: Derivatives | None = None,
    max_iterations: int = MAX_ITERATIONS,
    ftol: float = 1e-9,
    feasibility_tol: float = 1e-6,
    restarts: int = RESTARTS,
    stationary_tol: float | None = STATIONARY_TOL,
    warm: bool = False,
    label: str = "",
    progress: Callable[[TraceRow], None] | None = None,
) -> SolveResult:
    """Minimise the criterion from ``x0`` (n,) under the problem's constraints.

    Args:
      method: ``slsqp`` or ``ipopt`` (see the module docstring).
      derivatives: values and Jacobians of the problem for SLSQP; default the exact ones of its
        transcription (the benchmark passes finite differences to compare).
      max_iterations: iteration cap (over all restarts). ftol: SLSQP's tolerance on the
        scaled criterion C / C(x0) (IPOPT: its ``tol``). feasibility_tol: largest scaled
        violation, re-evaluated with MuJoCo, accepted as feasible.
      restarts: when SLSQP stops short (incompatible linearised constraints, a failed line
        search) it is restarted from where it stopped, with a fresh quasi-Newton Hessian, at
        most this many times.
      stationary_tol: a converged SLSQP point is solved again from itself with a fresh Hessian until
        that lowers C by at most this fraction (None: no such check); the iterations count against
        ``max_iterations``, and a restart that does not converge in what is left of them leaves the
        converged point as it was (so a further restart with a fresh budget may still gain).
      warm: x0 is an optimum of a neighbouring problem (a chain's neighbour, a nested optimum):
        IPOPT runs with :data:`IPOPT_WARM`, else with :data:`IPOPT_COLD` (SLSQP: no difference).
      label: names the start in the trace and the result.
      progress: called with each iteration's :class:`TraceRow`.
    """
    method = Method(method)
    if derivatives is not None and method is not Method.SLSQP:
        raise ValueError(
            f"derivatives are SLSQP's (IPOPT takes its own, with the Hessian); got method {method.value!r}"
        )
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise ValueError(f"max_iterations must be a positive integer; got {max_iterations!r}")
    x0 = problem.layout.check(x0)
    if method is Method.IPOPT:
        _ipopt(Family.of(problem), max_iterations, ftol, warm)  # its plugins load CasADi's OpenBLAS, limited below
    common: dict[str, Any] = {"ftol": ftol, "feasibility_tol": feasibility_tol, "progress": progress}
    with threadpoolctl.threadpool_limits(limits=1):
        if method is Method.IPOPT:
            return _ipopt_polished(problem, x0, max_iterations=max_iterations, warm=warm, label=label, **common)
        derivatives = derivatives if derivatives is not None else ExactDerivatives(problem)
        result = solve_slsqp(problem, derivatives, x0, max_iterations=max_iterations, label=label, **common)
        return _slsqp_restarted(
            problem, derivatives, result, max_iterations, restarts, stationary_tol, label=label, **common
        )


def _ipopt_polished(
    problem: GaitProblem,
    x0: np.ndarray,
    *,
    max_iterations: int,
    ftol: float,
    feasibility_tol: float,
    warm: bool,
    label: str,
    progress: Callable[[TraceRow], None] | None,
) -> SolveResult:
    """IPOPT from ``x0``; an optimum of the free split the verdict refuses (Appendix A's r2x breaks a limit
    the free one kept) polished by SLSQP on the problem itself, from there, in the iterations left."""
    result = _solve_ipopt(
        problem,
        x0,
        max_iterations=max_iterations,
        tol=ftol,
        warm=warm,
        feasibility_tol=feasibility_tol,
        label=label,
        progress=progress,
    )
    left = max_iterations - result.iterations
    if result.converged or not result.message.startswith(_IPOPT_SUCCESS) or left <= 0:
        return result
    polish = _resumed(
        problem,
        ExactDerivatives(problem),
        result,
        left,
        f"{label}, SLSQP polish",
        ftol=ftol,
        feasibility_tol=feasibility_tol,
        progress=progress,
    )
    kept = polish if polish.converged else result
    message = f"{result.message}, r2x {result.split_gap:.2g} N off Appendix A's; SLSQP polish: {polish.message}"
    return dataclasses.replace(_merged(kept, result, polish, message), method=Method.IPOPT, split_gap=result.split_gap)


def _slsqp_restarted(
    problem: GaitProblem,
    derivatives: Derivatives,
    result: SolveResult,
    max_iterations: int,
    restarts: int,
    stationary_tol: float | None,
    *,
    label: str,
    **common: Any,
) -> SolveResult:
    """SLSQP's ``result`` restarted where it stopped short (at most ``restarts`` times), then, converged,
    solved again from itself with a fresh Hessian until C falls by at most ``stationary_tol``."""
    for _ in range(restarts):
        left = max_iterations - result.iterations
        if result.converged or result.status is Status.MAX_ITERATIONS or left <= 0:
            break
        again = _resumed(problem, derivatives, result, left, f"{label}, restart", **common)
        result = _merged(again, result, again, f"{again.message} (after a restart)")
    while stationary_tol is not None and result.converged and result.iterations < max_iterations:
        left = max_iterations - result.iterations
        again = _resumed(problem, derivatives, result, left, f"{label}, fresh Hessian", **common)
        gain = (result.criterion - again.criterion) / abs(result.criterion)
        if not again.converged or gain <= 0:
            return _merged(result, result, again, result.message)
        result = _merged(again, result, again, again.message)
        if gain <= stationary_tol:
            break
    return result


def _resumed(
    problem: GaitProblem, derivatives: Derivatives, result: SolveResult, left: int, label: str, **common: Any
) -> SolveResult:
    """SLSQP from where ``result`` ended, for at most ``left`` iterations, its trace and clock continued."""
    return solve_slsqp(
        problem,
        derivatives,
        result.x,
        max_iterations=left,
        label=label,
        first_iteration=result.iterations + 1,
        clock=time.perf_counter() - result.seconds,
        **common,
    )


def _merged(kept: SolveResult, first: SolveResult, then: SolveResult, message: str) -> SolveResult:
    """The result ``kept`` with the label of the first of two successive solves and the iterations,
    evaluations, time and trace of both."""
    return dataclasses.replace(
        kept,
        label=first.label,
        iterations=first.iterations + then.iterations,
        evaluations=first.evaluations + then.evaluations,
        seconds=first.seconds + then.seconds,
        trace=first.trace + then.trace,
        message=message,
    )


@dataclasses.dataclass(frozen=True)
class _Ipopt:
    """IPOPT on the free-split transcription of a family (its two-sided limits as ranged rows), the
    rows' bounds, and Appendix A's r2x to start it from."""

    solver: ca.Function
    appendix_a: ca.Function  # (x, p) -> r2x (N,)
    lbg: np.ndarray  # (r + q,): 0 for every row
    ubg: np.ndarray  # (r + q,): each ranged row's width, inf, then 0 for the equalities
    compiled: bool  # the family's compiled library, not CasADi's virtual machine


@functools.lru_cache(maxsize=8)
def _ipopt(family: Family, max_iterations: int, tol: float, warm: bool) -> _Ipopt:
    tr = free_split(family)
    nlp, ubg = tr.nlp()
    options: dict[str, Any] = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": max_iterations,
        "ipopt.tol": tol,
    }
    options.update({f"ipopt.{k}": v for k, v in (IPOPT_WARM if warm else IPOPT_COLD).items()})
    lib = compiled.library(family)
    if lib is not None:  # the family's C (armswing_mj.optim.compiled)
        solver = ca.nlpsol("gait_ipopt", "ipopt", str(lib), options)
    else:
        solver = ca.nlpsol("gait_ipopt", "ipopt", nlp, {**options, "expand": True})
    return _Ipopt(
        solver,
        ca.Function("appendix_a", [tr.x, tr.p], [tr.appendix_a]).expand(),
        np.zeros(ubg.size),
        ubg,
        lib is not None,
    )


def _run_ipopt(nlp: _Ipopt, problem: GaitProblem, x0: np.ndarray) -> tuple[np.ndarray, float, dict[str, Any]]:
    """IPOPT from x0 (clipped to the bounds) and Appendix A's r2x there: (its x, clipped; the largest gap of
    its r2x from Appendix A's at x, N; IPOPT's stats)."""
    lo, hi = problem.layout.bounds()
    x0 = np.clip(x0, lo, hi)
    p = parameter_values(problem)
    r0 = np.array(nlp.appendix_a(x0, p)).ravel()
    r0 = np.where(np.isfinite(r0), r0, 0.0)
    free = np.full(r0.size, np.inf)
    res = nlp.solver(
        x0=np.concatenate([x0, r0]),
        p=p,
        lbx=np.concatenate([lo, -free]),
        ubx=np.concatenate([hi, free]),
        lbg=nlp.lbg,
        ubg=nlp.ubg,
    )
    solution = np.array(res["x"]).ravel()
    x = np.clip(solution[: problem.size], lo, hi)
    gap = float(np.abs(solution[problem.size :] - np.array(nlp.appendix_a(x, p)).ravel()).max(initial=0.0))
    return x, gap, nlp.solver.stats()


def _solve_ipopt(
    problem: GaitProblem,
    x0: np.ndarray,
    *,
    max_iterations: int,
    tol: float,
    warm: bool,
    feasibility_tol: float,
    label: str,
    progress: Callable[[TraceRow], None] | None,
) -> SolveResult:
    """IPOPT with the exact Hessian on the free-split problem (x and r2x at each double-support
    sample), started with Appendix A's r2x at x0; the verdict re-evaluates x alone (with Appendix A's
    r2x), so an optimum whose r2x is not Appendix A's shows in its C and violation."""
    start = time.perf_counter()
    nlp = _ipopt(Family.of(problem), max_iterations, tol, warm)
    x, gap, stats = _run_ipopt(nlp, problem, x0)
    final, violation, status, laws, message = verdict(
        problem,
        x,
        bool(stats["success"]),
        stats["return_status"] == "Maximum_Iterations_Exceeded",
        feasibility_tol,
        str(stats["return_status"]),
    )
    seconds = time.perf_counter() - start
    row = TraceRow(label, int(stats["iter_count"]), final.criterion, violation, seconds)
    if progress is not None:
        progress(row)
    return SolveResult(
        status=status,
        message=message,
        x=x,
        evaluation=final,
        iterations=int(stats["iter_count"]),
        evaluations=int(stats["iter_count"]) + 1,
        max_violation=violation,
        violations=final.violations_by_group(),
        seconds=seconds,
        trace=(row,),
        method=Method.IPOPT,
        label=label,
        split_gap=gap,
        laws=laws,
        compiled=nlp.compiled,
    )
