"""SLSQP on the gait problem, with finite-difference gradients and an honest report.

scipy's SLSQP suits the problem: 19-31 variables, ~2,400 inequality rows,
smooth almost everywhere. Gradients are forward differences of the whole
[criterion, constraints] vector, computed once per point for both (the
measurement that chose them is in benchmarks/bench_optimize.py). A result is
``CONVERGED`` only when SLSQP reports success and the constraints,
re-evaluated at the returned point, hold to ``feasibility_tol``.
"""

from __future__ import annotations

import dataclasses
import enum
import time
from collections.abc import Callable

import numpy as np
import scipy.optimize

from optim.problem import Evaluation, GaitProblem


class Status(enum.Enum):
    CONVERGED = "converged"
    INFEASIBLE = "infeasible"  # SLSQP stopped with constraints violated
    MAX_ITERATIONS = "max_iterations"
    FAILED = "failed"  # line search or numerical failure, constraints held


@dataclasses.dataclass(frozen=True)
class TraceRow:
    iteration: int
    criterion: float  # N^2 m s
    violation: float  # scaled
    seconds: float


@dataclasses.dataclass(frozen=True)
class SolveResult:
    """Outcome of :func:`solve`.

    status, message: verdict and SLSQP's own words. x: (n,) final variables.
    evaluation: the problem evaluated at x. iterations: SLSQP iterations.
    evaluations: problem evaluations (each gives criterion and constraints).
    max_violation: largest scaled violation at x; violations: per group.
    seconds: wall time. trace: one row per iteration.
    """

    status: Status
    message: str
    x: np.ndarray
    evaluation: Evaluation
    iterations: int
    evaluations: int
    max_violation: float
    violations: dict[str, float]
    seconds: float
    trace: tuple[TraceRow, ...]

    @property
    def converged(self) -> bool:
        return self.status is Status.CONVERGED

    @property
    def criterion(self) -> float:
        return self.evaluation.criterion

    def summary(self) -> dict:
        """JSON-ready solver record (the gait file's ``meta.solver``)."""
        return {"status": self.status.value, "message": self.message, "iterations": self.iterations,
                "evaluations": self.evaluations, "max_violation": self.max_violation,
                "seconds": round(self.seconds, 3), "method": "SLSQP"}


class _Cache:
    """Evaluations and forward-difference Jacobians of F(x) = [C / c_scale, g(x)]."""

    def __init__(self, problem: GaitProblem, c_scale: float, step: float):
        self.problem, self.c_scale, self.step = problem, c_scale, step
        self.count = 0
        self.n_ineq = 0
        self._x = self._f = self._jx = self._j = None
        self.last: Evaluation | None = None

    def vector(self, x: np.ndarray) -> np.ndarray:
        if self._x is None or not np.array_equal(x, self._x):
            self.last = self.problem.evaluate(x)
            self.count += 1
            self._x = np.array(x)
            self._f = np.concatenate([[self.last.criterion / self.c_scale], self.last.constraints,
                                      self.last.equalities])
            self.n_ineq = self.last.constraints.size
        return self._f

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        if self._jx is None or not np.array_equal(x, self._jx):
            f0 = self.vector(x).copy()
            last = self.last
            x0 = np.array(x, float)
            jac = np.empty((f0.size, x0.size))
            for i in range(x0.size):
                h = self.step * max(1.0, abs(x0[i]))
                xi = x0.copy()
                xi[i] += h
                ev = self.problem.evaluate(xi)
                self.count += 1
                jac[:, i] = (np.concatenate([[ev.criterion / self.c_scale], ev.constraints, ev.equalities]) - f0) / h
            self._jx, self._j = x0, jac
            self.last = last
        return self._j


def solve(problem: GaitProblem, x0: np.ndarray, *, max_iterations: int = 400, ftol: float = 1e-7,
          feasibility_tol: float = 1e-6, fd_step: float = 1e-6, restarts: int = 1,
          progress: Callable[[TraceRow], None] | None = None) -> SolveResult:
    """Minimise the criterion from ``x0`` (n,) under the problem's constraints.

    Args:
      max_iterations: SLSQP iteration cap (over all restarts). ftol: SLSQP's
        tolerance on the scaled criterion (C / C(x0)). feasibility_tol: largest
        scaled violation accepted as feasible. fd_step: relative forward-difference step.
      restarts: when SLSQP stops short (incompatible linearised constraints, a failed
        line search) it is restarted from where it stopped, with a fresh quasi-Newton
        Hessian, at most this many times.
      progress: called with each iteration's :class:`TraceRow`.
    """
    result = _solve_once(problem, x0, max_iterations=max_iterations, ftol=ftol, feasibility_tol=feasibility_tol,
                         fd_step=fd_step, progress=progress)
    for _ in range(restarts):
        left = max_iterations - result.iterations
        if result.converged or result.status is Status.MAX_ITERATIONS or left <= 0:
            break
        again = _solve_once(problem, result.x, max_iterations=left, ftol=ftol, feasibility_tol=feasibility_tol,
                            fd_step=fd_step, progress=progress)
        result = dataclasses.replace(again, iterations=result.iterations + again.iterations,
                                     evaluations=result.evaluations + again.evaluations,
                                     seconds=result.seconds + again.seconds, trace=result.trace + again.trace,
                                     message=f"{again.message} (after a restart)")
    return result


def _solve_once(problem: GaitProblem, x0: np.ndarray, *, max_iterations: int, ftol: float, feasibility_tol: float,
                fd_step: float, progress: Callable[[TraceRow], None] | None) -> SolveResult:
    x0 = problem.layout.check(x0)
    lo, hi = problem.layout.bounds()
    x0 = np.clip(x0, lo, hi)
    start = time.perf_counter()
    first = problem.evaluate(x0)
    if not np.isfinite(first.criterion) or not np.all(np.isfinite(first.constraints)):
        raise ValueError("the initial guess gives a non-finite criterion or constraint; expected a finite starting point")
    cache = _Cache(problem, max(first.criterion, 1.0), fd_step)
    cache.vector(x0)
    m = cache.n_ineq
    constraints = [{"type": "ineq", "fun": lambda x: cache.vector(x)[1:1 + m],
                    "jac": lambda x: cache.jacobian(x)[1:1 + m]}]
    if first.equalities.size:
        constraints.append({"type": "eq", "fun": lambda x: cache.vector(x)[1 + m:],
                            "jac": lambda x: cache.jacobian(x)[1 + m:]})
    trace: list[TraceRow] = []

    def callback(xk: np.ndarray) -> None:
        f = cache.vector(xk)
        viol = max(0.0, -f[1:1 + m].min(), float(np.abs(f[1 + m:]).max()) if f.size > 1 + m else 0.0)
        row = TraceRow(len(trace) + 1, f[0] * cache.c_scale, float(viol), time.perf_counter() - start)
        trace.append(row)
        if progress is not None:
            progress(row)

    res = scipy.optimize.minimize(
        lambda x: cache.vector(x)[0], x0, jac=lambda x: cache.jacobian(x)[0], method="SLSQP",
        bounds=scipy.optimize.Bounds(lo, hi),
        constraints=constraints,
        options={"maxiter": max_iterations, "ftol": ftol}, callback=callback)
    x = np.clip(res.x, lo, hi)
    final = problem.evaluate(x)
    cache.count += 1
    violation = final.violation()
    if violation > feasibility_tol:
        status = Status.MAX_ITERATIONS if res.status == 9 else Status.INFEASIBLE
    elif res.success:
        status = Status.CONVERGED
    else:
        status = Status.MAX_ITERATIONS if res.status == 9 else Status.FAILED
    return SolveResult(status=status, message=str(res.message), x=x, evaluation=final, iterations=int(res.nit),
                       evaluations=cache.count, max_violation=violation, violations=final.violations_by_group(),
                       seconds=time.perf_counter() - start, trace=tuple(trace))
