"""The audit of one gait file: is it the optimal step its meta claims, from its samples alone?

Not the solver's exit flag (in the spirit of re-evaluating a hybrid trajectory's constraints):

========================  =====================================================================  ===========
check                     what holds                                                             threshold
========================  =====================================================================  ===========
recorded_status           the solver's recorded verdict is ``converged``                          ==
recorded_violation        its recorded largest constraint violation                              <= 1e-6
law_<name>                each equality law of :mod:`armswing_mj.robot.laws`, MuJoCo's read-out  its tolerance
rows_<group>              each inequality group (friction, ZMP, impulse, take-off, clearance,    <= 1e-6
                          torque, rate, range), scaled as the optimiser's rows
criterion_recorded        C from the file's tau and t by Simpson's rule per phase against meta   <= 1e-9 rel.
criterion_resolved        the trapezoidal rule against meta: the samples resolve the integral    <= 0.05 rel.
zmp_column                the file's ZMP column is -my / fz in single support, NaN in double     <= 1e-12 m
derivative_rate           Simpson's integral of qacc over each phase against the change of qvel  <= 2e-3 of
                                                                                                 max(1, |qd|)
derivative_position       Simpson's integral of qvel over each phase against the change of qpos  <= 1e-4
consistency_<name>        :func:`armswing_mj.walk.consistency.consistency`'s checks (open loop,  theirs
                          the phase's contacts as equality constraints, the file's torques)
========================  =====================================================================  ===========

``armswing check`` runs it over many files (:mod:`armswing_mj.study.corpus`).
"""

from __future__ import annotations

import dataclasses
from typing import cast

import numpy as np
import scipy.integrate

from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.laws import TOLERANCES, Judge
from armswing_mj.robot.model import build_spec
from armswing_mj.robot.phases import Phase, floor_spot
from armswing_mj.walk.checks import Check, compare
from armswing_mj.walk.consistency import consistency

#: Largest recorded and re-evaluated inequality violation of a converged gait (IPOPT's and SLSQP's
#: feasibility tolerance, on the optimiser's scaled rows).
VIOLATION = 1e-6
#: Largest relative difference of the trapezoidal rule's C from the file's (Simpson's): the samples resolve
#: the integral. Measured on the committed gaits: at most 0.01 but on the sensitivity scans without a
#: joint-rate limit above 1.3 m/s (docs/sensitivity/, up to 0.029 at 2.2 m/s), whose torques peak sharply.
RESOLUTION = 0.05


@dataclasses.dataclass(frozen=True)
class Audit:
    """The checks of one gait file, by name (see the module's table), and the criterion it records."""

    criterion: float
    checks: dict[str, Check]

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks.values())

    def failed(self) -> list[str]:
        """The names of the checks that failed, in the table's order."""
        return [name for name, c in self.checks.items() if not c.passed]


def judge_of(gait: Gait) -> Judge:
    """The judge of a gait file: its arms' model with its leg-torque bound, the limits it was solved under."""
    model = build_spec(gait.arms, leg_torque_max=gait.leg_torque_max).compile()
    return Judge(model, gait.limits, model.actuator_ctrlrange[:, 1].copy())


def _law_tolerance(name: str) -> float:
    tol = TOLERANCES[name.removesuffix("_rate")]
    return (tol[1] if name.endswith("_rate") else tol[0]) if isinstance(tol, tuple) else tol


def _per_phase(gait: Gait, values: np.ndarray, rule) -> np.ndarray:
    """(phases, ...) the integral of ``values`` (N, ...) over each phase's samples by ``rule``."""
    return np.array([rule(values[gait.phase == s.phase], gait.t[gait.phase == s.phase]) for s in gait.structure.phases])


def audit(gait: Gait) -> Audit:
    """Every check of the module's table on ``gait``."""
    solver = gait.meta.solver or {}
    c_file = float(gait.meta.criterion)
    checks = {
        "recorded_status": Check(str(solver.get("status")), "converged", "==", "", solver.get("status") == "converged"),
        "recorded_violation": compare(float(solver.get("max_violation", np.inf)), "<=", VIOLATION, "scaled"),
    }
    judge = judge_of(gait)
    laws = judge.check(gait)
    for name, value in laws.residuals.items():
        checks[f"law_{name}"] = compare(value, "<=", _law_tolerance(name), "m, rad, s, N")
    for name, value in laws.violations.items():
        checks[f"rows_{name}"] = compare(value, "<=", VIOLATION, "scaled")
    power = np.sum(gait.tau**2, axis=1)
    trapezoid = _per_phase(gait, power, np.trapezoid).sum() / gait.step_length
    checks["criterion_recorded"] = compare(abs(laws.criterion / c_file - 1), "<=", 1e-9, "relative")
    checks["criterion_resolved"] = compare(abs(trapezoid / c_file - 1), "<=", RESOLUTION, "relative")
    ss = (
        gait.phase != Phase.DOUBLE
    )  # on foot 1 alone: the ZMP its pivot's x - my / fz (flat: heel_1; toe support: toe_1)
    pivot = np.zeros(len(gait.t))
    for spec in gait.structure.phases:
        if spec.phase is not Phase.DOUBLE:
            point = cast(str, spec.holds[0].pivot(1))
            pivot[gait.phase == spec.phase] = floor_spot(point, gait.step_length, judge.sole_length)
    zmp = pivot[ss] - gait.grf[ss, 2] / gait.grf[ss, 1]
    zmp_error = float(np.abs(gait.zmp[ss] - zmp).max()) if np.all(np.isnan(gait.zmp[~ss])) else np.inf
    checks["zmp_column"] = compare(zmp_error, "<=", 1e-12, "m")

    def simpson(y, x):
        return scipy.integrate.simpson(y, x=x, axis=0)

    def change(values):
        return np.array(
            [values[gait.phase == s.phase][-1] - values[gait.phase == s.phase][0] for s in gait.structure.phases]
        )

    dv = np.abs(_per_phase(gait, gait.qacc, simpson) - change(gait.qvel)).max()
    dq = np.abs(_per_phase(gait, gait.qvel, simpson) - change(gait.qpos)).max()
    checks["derivative_rate"] = compare(float(dv / max(1.0, np.abs(gait.qvel).max())), "<=", 2e-3, "of max |qd|")
    checks["derivative_position"] = compare(float(dq), "<=", 1e-4, "m, rad")
    for name, c in consistency(gait)["checks"].items():
        checks[f"consistency_{name}"] = Check(c["value"], c["threshold"], c["direction"], c["unit"], c["pass"])
    return Audit(criterion=c_file, checks=checks)
