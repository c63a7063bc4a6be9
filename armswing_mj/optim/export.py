"""From a solver result to the gait file of docs/spec.md section 6."""

from __future__ import annotations

import importlib.metadata
from typing import Any, cast

from armswing_mj.optim.evaluation import Evaluation
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.result import SolveResult
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import SCHEMA, UNITS, Gait, GaitMeta
from armswing_mj.robot.params import limits_record, problem_of


def gait_from_evaluation(problem: GaitProblem, evaluation: Evaluation, solver: dict[str, Any]) -> Gait:
    """The :class:`Gait` of an evaluated variable vector, with ``solver`` as meta.solver."""
    m, b = evaluation.motion, problem.biped
    meta = GaitMeta(
        schema=SCHEMA,
        mode=b.mode,
        speed=float(problem.speed),
        stiffness=float(m.stiffness),
        step_length=float(m.step_length),
        step_time=float(m.step_time),
        ds_time=float(m.ds_time),
        mu=float(b.limits.mu),
        criterion=float(evaluation.criterion),
        solver=solver,
        problem=problem_of(b.limits),
        joint_names=tuple(b.joint_names),
        actuator_names=tuple(b.actuator_names),
        package_version=importlib.metadata.version("armswing-mj"),
        structure=problem.structure.name,
        variables=tuple(evaluation.x.tolist()),
        variable_names=tuple(problem.layout.names),
        samples=(problem.n_ds, problem.n_ss, problem.n_toe) if problem.n_toe else (problem.n_ds, problem.n_ss),
        free_stiffness=cast(ArmConfig, problem.layout.arms).free,
        limits=limits_record(b.limits),
        units=dict(UNITS),
    )
    return Gait(**m.step_samples(), meta=meta)


def gait_from_result(problem: GaitProblem, result: SolveResult) -> Gait:
    """The gait of a converged result; ValueError for any other status (never saved as optimal)."""
    if not result.converged:
        raise ValueError(
            f"only a converged optimum is saved as a gait; this result is {result.status.value} "
            f"(max violation {result.max_violation:.2e}, {result.message})"
        )
    return gait_from_evaluation(problem, result.evaluation, result.summary())
