"""SLSQP on the gait problem (``--method slsqp``, the default before IPOPT, kept to compare): scipy's SLSQP
with the exact Jacobians of the transcription (19-31 variables and about 2,400 inequality rows suit its
dense QP), the values and Jacobians of one x computed once (:class:`_Memo`), the result judged by
:func:`armswing_mj.optim.result.verdict`. :func:`armswing_mj.optim.solver.solve` restarts it."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol, cast

import numpy as np
import scipy.optimize

from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.result import Method, SolveResult, TraceRow, verdict

#: scipy's SLSQP exit code for "iteration limit reached"
_SLSQP_ITERATION_LIMIT = 9


class Derivatives(Protocol):
    """What a solve needs of a problem: values and Jacobians at x (see :class:`ExactDerivatives`)."""

    n_ineq: int
    n_eq: int

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]: ...

    def jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class _Memo:
    """The last values and Jacobian of F(x) = [C / c_scale, g, h], shared by SLSQP's callbacks."""

    _x: np.ndarray | None
    _f: np.ndarray | None
    _jx: np.ndarray | None
    _j: np.ndarray | None

    def __init__(self, derivatives: Derivatives, c_scale: float):
        self.derivatives, self.c_scale = derivatives, c_scale
        self.count = 0
        self._x = self._f = self._jx = self._j = None

    def vector(self, x: np.ndarray) -> np.ndarray:
        if self._x is None or not np.array_equal(x, self._x):
            c, g, h = self.derivatives.values(x)
            self.count += 1
            self._x, self._f = np.array(x), np.concatenate([[c / self.c_scale], g, h])
        return cast(np.ndarray, self._f)  # set with _x

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        if self._jx is None or not np.array_equal(x, self._jx):
            dc, dg, dh = self.derivatives.jacobian(x)
            self._jx, self._j = np.array(x), np.vstack([dc[None] / self.c_scale, dg, dh])
        return cast(np.ndarray, self._j)  # set with _jx

    def constraints(self) -> list[dict[str, Any]]:
        """SLSQP's constraints: g >= 0, and h = 0 if there are equalities."""
        m = self.derivatives.n_ineq
        out: list[dict[str, Any]] = [
            {"type": "ineq", "fun": lambda x: self.vector(x)[1 : 1 + m], "jac": lambda x: self.jacobian(x)[1 : 1 + m]}
        ]
        if self.derivatives.n_eq:
            out.append(
                {"type": "eq", "fun": lambda x: self.vector(x)[1 + m :], "jac": lambda x: self.jacobian(x)[1 + m :]}
            )
        return out


class _Trace:
    """SLSQP's callback: a :class:`TraceRow` per iteration (C, the largest violation, the time since
    ``clock``), each also handed to ``progress``."""

    def __init__(
        self,
        memo: _Memo,
        n_ineq: int,
        label: str,
        first_iteration: int,
        clock: float,
        progress: Callable[[TraceRow], None] | None,
    ):
        self.memo, self.m, self.label, self.first, self.clock, self.progress = (
            memo,
            n_ineq,
            label,
            first_iteration,
            clock,
            progress,
        )
        self.rows: list[TraceRow] = []

    def __call__(self, xk: np.ndarray) -> None:
        f, m = self.memo.vector(xk), self.m
        viol = max(0.0, -f[1 : 1 + m].min(), float(np.abs(f[1 + m :]).max()) if f.size > 1 + m else 0.0)
        row = TraceRow(
            self.label,
            self.first + len(self.rows),
            f[0] * self.memo.c_scale,
            float(viol),
            time.perf_counter() - self.clock,
        )
        self.rows.append(row)
        if self.progress is not None:
            self.progress(row)


def solve_slsqp(
    problem: GaitProblem,
    derivatives: Derivatives,
    x0: np.ndarray,
    *,
    max_iterations: int,
    ftol: float,
    feasibility_tol: float,
    label: str,
    progress: Callable[[TraceRow], None] | None,
    first_iteration: int = 1,
    clock: float | None = None,
) -> SolveResult:
    lo, hi = problem.layout.bounds()
    x0 = np.clip(x0, lo, hi)
    start = time.perf_counter()
    clock = start if clock is None else clock
    c0, g0, h0 = derivatives.values(x0)
    if not (np.isfinite(c0) and np.all(np.isfinite(g0)) and np.all(np.isfinite(h0))):
        raise ValueError(
            "the initial guess gives a non-finite criterion or constraint; expected a finite starting point"
        )
    memo = _Memo(derivatives, max(c0, 1.0))
    trace = _Trace(memo, derivatives.n_ineq, label, first_iteration, clock, progress)
    res = scipy.optimize.minimize(
        lambda x: memo.vector(x)[0],
        x0,
        jac=lambda x: memo.jacobian(x)[0],
        method="SLSQP",
        bounds=scipy.optimize.Bounds(lo, hi),
        constraints=memo.constraints(),
        options={"maxiter": max_iterations, "ftol": ftol},
        callback=trace,
    )
    x = np.clip(res.x, lo, hi)
    final, violation, status, laws, message = verdict(
        problem, x, bool(res.success), res.status == _SLSQP_ITERATION_LIMIT, feasibility_tol, str(res.message)
    )
    return SolveResult(
        status=status,
        message=message,
        x=x,
        evaluation=final,
        iterations=int(res.nit),
        evaluations=memo.count,
        max_violation=violation,
        violations=final.violations_by_group(),
        seconds=time.perf_counter() - start,
        trace=tuple(trace.rows),
        method=Method.SLSQP,
        label=label,
        laws=laws,
    )
