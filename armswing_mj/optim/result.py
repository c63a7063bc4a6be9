"""What a local solve returns, and the verdict that names its status (docs/spec.md section 4).

A result is ``CONVERGED`` only when the method reports success, the rows hold to the feasibility
tolerance both as the transcription and as MuJoCo computes them, and every law of
:mod:`armswing_mj.robot.laws` holds to its tolerance (:func:`verdict`). :class:`SolveResult` carries the
status, the method's own words, the point, its evaluation and laws, and every start's record.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any

import numpy as np

from armswing_mj.optim.evaluation import Evaluation, evaluate, judge
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot.laws import LawReport


class Method(enum.Enum):
    SLSQP = "slsqp"
    IPOPT = "ipopt"


#: The local solver when none is named: measured on the default study's cold points and 16 points of its k
#: scans (``scripts/probe_reproducibility.py``), IPOPT takes the same path under this machine's and an
#: emulated AVX2 machine's floating point at 18 of 18 points (SLSQP 11), and from the cold starts reaches
#: optima below SLSQP's (bound 0.7 m/s: 334.495 against 346.069; active 1 m/s: 618.784 against 641.627).
DEFAULT_METHOD = Method.IPOPT


class Status(enum.Enum):
    CONVERGED = "converged"
    INFEASIBLE = "infeasible"  # stopped with constraints violated
    MAX_ITERATIONS = "max_iterations"
    FAILED = "failed"  # line search or numerical failure, constraints held


@dataclasses.dataclass(frozen=True)
class TraceRow:
    label: str  # the stage or start, e.g. "guess 2/3" or "warm 0.9 m/s"
    iteration: int
    criterion: float  # N^2 m s
    violation: float  # scaled
    seconds: float  # since the solve of this label began


@dataclasses.dataclass(frozen=True)
class SolveResult:
    """Outcome of :func:`solve`.

    status, message: verdict and the method's own words. x: (n,) final variables.
    evaluation: the evaluation at x (:func:`armswing_mj.optim.evaluation.evaluate`). iterations, evaluations: of the method.
    max_violation: largest scaled violation at x (re-evaluated: the transcription's rows and MuJoCo's);
    violations: per group (the transcription's).
    seconds: wall time. trace: one row per iteration. method: slsqp or ipopt.
    label: the start this result came from. starts: for a multi-start result,
    one record per start (label, status, criterion, max_violation, iterations, seconds).
    split_gap: of an IPOPT solve, the largest difference between its free r2x and Appendix A's at x
    over the double-support samples, N (None for SLSQP, which uses Appendix A's).
    laws: MuJoCo's laws at x (:class:`armswing_mj.robot.laws.LawReport`). compiled: IPOPT ran on the
    family's compiled C (:mod:`armswing_mj.optim.compiled`), not CasADi's virtual machine.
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
    method: Method = Method.SLSQP
    label: str = ""
    starts: tuple[dict[str, Any], ...] = ()
    split_gap: float | None = None
    laws: LawReport | None = None
    compiled: bool = False

    @property
    def converged(self) -> bool:
        return self.status is Status.CONVERGED

    @property
    def criterion(self) -> float:
        return self.evaluation.criterion

    def record(self) -> dict[str, Any]:
        """This solve as one JSON-ready start record."""
        return {
            "label": self.label,
            "status": self.status.value,
            "criterion": self.criterion,
            "max_violation": self.max_violation,
            "iterations": self.iterations,
            "seconds": round(self.seconds, 3),
        }

    def summary(self) -> dict[str, Any]:
        """JSON-ready solver record (the gait file's ``meta.solver``), with the spread of the starts."""
        out: dict[str, Any] = {
            "status": self.status.value,
            "message": self.message,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "max_violation": self.max_violation,
            "seconds": round(self.seconds, 3),
            "method": self.method.value,
            "start": self.label,
            "derivatives": "exact (CasADi transcription" + (", compiled C)" if self.compiled else ")"),
        }
        if self.split_gap is not None:
            out["split_gap"] = self.split_gap
        if self.laws is not None:
            out["laws"] = self.laws.residuals
        if self.starts:
            feasible = [s["criterion"] for s in self.starts if s["status"] == "converged"]
            out["starts"] = list(self.starts)
            out["spread"] = {
                "starts": len(self.starts),
                "converged": len(feasible),
                "best": min(feasible, default=None),
                "worst": max(feasible, default=None),
            }
        return out


def verdict(
    problem: GaitProblem, x: np.ndarray, success: bool, hit_limit: bool, feasibility_tol: float, message: str
) -> tuple[Evaluation, float, Status, LawReport, str]:
    """The evaluation at x, its largest violation (the transcription's rows or MuJoCo's, whichever is
    larger), the status, MuJoCo's laws and the message (the method's, with any law it breaks)."""
    final = evaluate(problem, x)
    laws = judge(problem, final)
    violation = max(final.violation(), laws.violation)
    broken = laws.failed()
    if broken:
        message = f"{message}; MuJoCo's laws broken: " + ", ".join(f"{k} {v:.2g}" for k, v in broken.items())
    if violation > feasibility_tol or broken or not np.isfinite(final.criterion):
        status = Status.MAX_ITERATIONS if hit_limit else Status.INFEASIBLE
    elif success:
        status = Status.CONVERGED
    else:
        status = Status.MAX_ITERATIONS if hit_limit else Status.FAILED
    return final, violation, status, laws, message
