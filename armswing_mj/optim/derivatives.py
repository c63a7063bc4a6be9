"""Values and exact first derivatives of a gait problem, from its CasADi transcription.

One transcription is built per problem *family* (arm mode, free or fixed
stiffness, sample counts, and the limits that are not parameters) and kept for
the life of the process: the speed, a fixed stiffness and the three margins are
entries of the parameter vector p (:data:`armswing_mj.optim.samples.PARAMETERS`), so a
speed chain, a stiffness scan and every continuation stage reuse the same
compiled functions.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, cast

import casadi as ca
import numpy as np

from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.transcription import Transcription, parameter_values, transcribe
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.params import TOE_SAMPLES, GaitLimits
from armswing_mj.robot.phases import STRUCTURES, WALK


@dataclasses.dataclass(frozen=True)
class Family:
    """What fixes the structure of a transcription (hashable)."""

    arms: ArmConfig  # with the fixed stiffness, a parameter, set to 0
    n_ds: int
    n_ss: int
    limits: GaitLimits  # with the parametrised margins set to 0
    structure: str = WALK.name  # the gait structure's name (robot.phases.STRUCTURES)
    n_toe: int = 0  # samples of toe support (heel-off)

    @classmethod
    def of(cls, problem: GaitProblem) -> Family:
        lim = dataclasses.replace(problem.biped.limits, clearance=0.0, zmp_margin=0.0, normal_force_min=0.0)
        arms = dataclasses.replace(cast(ArmConfig, problem.layout.arms), stiffness=0.0)
        return cls(arms, problem.n_ds, problem.n_ss, lim, problem.structure.name, problem.n_toe)


class Compiled:
    """The transcription of a family and its CasADi functions: ``values`` (x, p) -> (C, g, h),
    ``sampled`` (x, p) -> the step at its samples (:meth:`Transcription.sampled`), and, built at first
    use, ``jacobian`` (x, p) -> (dC/dx, dg/dx, dh/dx)."""

    def __init__(self, transcription: Transcription):
        self.transcription = transcription
        self.values = transcription.function()
        self.sampled = transcription.sampled()

    @functools.cached_property
    def jacobian(self) -> ca.Function:
        return self.transcription.jacobian()


def representative(family: Family) -> GaitProblem:
    """A problem of the family (1 m/s; its parameters are set per solve)."""
    return GaitProblem(
        family.arms,
        1.0,
        n_ds=family.n_ds,
        n_ss=family.n_ss,
        limits=family.limits,
        structure=STRUCTURES[family.structure],
        n_toe=family.n_toe or TOE_SAMPLES,
    )


@functools.lru_cache(maxsize=16)
def compiled(family: Family) -> Compiled:
    """Build (once per process) the transcription of a problem family."""
    return Compiled(transcribe(representative(family)))


@functools.lru_cache(maxsize=16)
def free_split(family: Family) -> Transcription:
    """Build (once per process) the transcription of a problem family with a free double-support
    split (r2x of each double-support sample a variable;
    :class:`armswing_mj.optim.transcription.ProblemTranscriber`)."""
    return transcribe(representative(family), free_split=True)


class ExactDerivatives:
    """Criterion, constraints and their exact Jacobians of one problem at x (n,).

    ``values(x)`` returns (C in N^2 m s, g (m,), h (q,)); ``jacobian(x)`` returns
    (dC/dx (n,), dg/dx (m, n), dh/dx (q, n)). The rows are those of
    :func:`armswing_mj.optim.evaluation.evaluate`.
    """

    def __init__(self, problem: GaitProblem):
        self.problem = problem
        self.compiled = compiled(Family.of(problem))
        self.n_ineq = self.compiled.transcription.n_ineq
        self.n_eq = self.compiled.transcription.n_eq
        n = problem.size
        self._x = np.zeros(n)
        self._p = np.ascontiguousarray(parameter_values(problem), dtype=float)
        # CasADi writes its results straight into these arrays (dense matrices column-major,
        # hence the transposed shapes)
        self._values = (np.zeros(1), np.zeros(self.n_ineq), np.zeros(self.n_eq))
        self._jac = (np.zeros(n), np.zeros((n, self.n_ineq)), np.zeros((n, self.n_eq)))
        self._eval_values = self._bind(self.compiled.values, self._values)
        self._eval_jac = self._bind(self.compiled.jacobian, self._jac)

    def _bind(self, function: ca.Function, outputs: tuple[np.ndarray, ...]) -> tuple[ca.FunctionBuffer, Any]:
        buffer, run = function.buffer()
        # CasADi's stubs ask for a size its typemap reads off the buffer; numpy's give ndarray the buffer
        # protocol (__buffer__) only from Python 3.12
        buffer.set_arg(0, memoryview(self._x))  # type: ignore[call-arg, arg-type]
        buffer.set_arg(1, memoryview(self._p))  # type: ignore[call-arg, arg-type]
        for i, out in enumerate(outputs):
            buffer.set_res(i, memoryview(out))  # type: ignore[call-arg, arg-type]
        return buffer, run

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        self._x[:] = x
        self._eval_values[1]()
        c, g, h = self._values
        return float(c[0]), g.copy(), h.copy()

    def jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self._x[:] = x
        self._eval_jac[1]()
        dc, dg, dh = self._jac
        return dc.copy(), dg.T.copy(), dh.T.copy()
