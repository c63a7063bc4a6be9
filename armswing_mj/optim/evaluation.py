"""A gait problem at one variable vector: its step, criterion and constraint rows, from the transcription.

:func:`evaluate` runs the transcription's functions (:mod:`armswing_mj.optim.derivatives`) at x with
Appendix A's double-support split; :func:`judge` hands the resulting samples to MuJoCo's laws
(:mod:`armswing_mj.robot.laws`), the verdict on every returned optimum.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from armswing_mj.optim.derivatives import Family, compiled
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.transcription import parameter_values
from armswing_mj.robot.dynamics import centre_of_pressure
from armswing_mj.robot.gaitfile import StepSamples
from armswing_mj.robot.laws import Judge, LawReport
from armswing_mj.robot.phases import GaitStructure, Phase


@dataclasses.dataclass(frozen=True)
class Motion(StepSamples):
    """Sampled motion of one step: the samples of a gait file (:class:`StepSamples`: t (N,) s; phase
    (N,) 0 = double, 1 = single support; qpos (N, nq), qvel, qacc (N, nv); tau (N, nu) N m; grf (N, 6)
    foot 1 (fx, fz, my), foot 2 (fx, fz, my); zmp (N,) world x, NaN in DS; impulse (3,) of the toe
    impact, N s) and what the optimiser knows besides: n_ds, the DS sample count (pre-impact velocity
    qvel[n_ds - 1], post qvel[n_ds]); reach: (2 + n_ds,) loop-closure margins in m (>= 0 when every
    loop closes: state at T, at Tds, DS samples); step_length d (m), step_time T (s), ds_time Tds (s);
    stiffness: shoulder spring (N m/rad); arm_periodicity: (4,) eq. 10 residual of passive arms,
    swapped arm angles (rad) and rates (rad/s) at T minus those at 0 (empty for other modes); structure:
    the problem's phases and their contacts.
    """

    n_ds: int
    reach: np.ndarray
    step_length: float
    step_time: float
    ds_time: float
    stiffness: float
    arm_periodicity: np.ndarray
    structure: GaitStructure  #: its phases and their contacts (the problem's)


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """Everything the transcription computes at one variable vector x (n,): the step (its
    :class:`Motion`), criterion N^2 m s, constraints (m,) scaled, feasible where >= 0, in the named row blocks
    ``groups``; equalities (q,) scaled, feasible where == 0 (passive-arm periodicity).
    """

    x: np.ndarray
    motion: Motion
    criterion: float
    constraints: np.ndarray
    groups: tuple[tuple[str, slice], ...]
    equalities: np.ndarray

    def violation(self) -> float:
        """Largest scaled violation: max(0, -g) of the inequalities, |h| of the equalities."""
        worst = float(max(0.0, -self.constraints.min())) if self.constraints.size else 0.0
        return max(worst, float(np.abs(self.equalities).max())) if self.equalities.size else worst

    def violations_by_group(self) -> dict[str, float]:
        out = {name: float(max(0.0, -self.constraints[s].min())) for name, s in self.groups if s.stop > s.start}
        if self.equalities.size:  # eq. 10 of passive arms, or the landing of a step with toe support
            out["landing" if self.motion.structure.phases[-1].phase is Phase.TOE else "arm_periodicity"] = float(
                np.abs(self.equalities).max()
            )
        return out


def evaluate(problem: GaitProblem, x: np.ndarray) -> Evaluation:
    """The problem at x (n,): the transcription's step, criterion and rows (Appendix A's split)."""
    x = problem.layout.check(x)
    fns = compiled(Family.of(problem))
    p = parameter_values(problem)
    c, g, h = (np.array(v, float).ravel() for v in fns.values(x, p))
    out = {k: np.array(v, float) for k, v in fns.sampled(x=x, p=p).items()}
    scalar = {k: float(out[k].ravel()[0]) for k in ("step_length", "step_time", "ds_time", "stiffness")}
    n_ds, n_ss = problem.n_ds, problem.n_ss
    heel_off = float(out["heel_off_time"].ravel()[0]) if problem.n_toe else scalar["step_time"]
    ends = (0.0, scalar["ds_time"], heel_off, scalar["step_time"])
    counts = (n_ds, n_ss, problem.n_toe)[: len(problem.structure.phases)]
    t = np.concatenate([np.linspace(ends[i], ends[i + 1], n) for i, n in enumerate(counts)])
    phase = np.concatenate([np.full(n, int(s.phase)) for s, n in zip(problem.structure.phases, counts)])
    grf = out["grf"]
    zmp = np.full(len(t), np.nan)
    zmp[n_ds:] = centre_of_pressure(grf[n_ds:, 1], grf[n_ds:, 2])  # heel_1 is at x = 0
    zmp[phase == Phase.TOE] = problem.biped.sole_length  # the toe's force alone, at toe_1 (x = Lp)
    motion = Motion(
        t=t,
        phase=phase,
        qpos=out["qpos"],
        qvel=out["qvel"],
        qacc=out["qacc"],
        tau=out["tau"],
        grf=grf,
        zmp=zmp,
        n_ds=n_ds,
        impulse=out["impulse"].ravel(),
        reach=out["reach"].ravel(),
        arm_periodicity=out["arm_periodicity"].ravel(),
        structure=problem.structure,
        **scalar,
    )
    return Evaluation(
        x=np.array(x, float),
        motion=motion,
        criterion=float(c[0]),
        constraints=g,
        groups=fns.transcription.groups,
        equalities=h,
    )


def judge(problem: GaitProblem, evaluation: Evaluation) -> LawReport:
    """MuJoCo's laws (:mod:`armswing_mj.robot.laws`) at an evaluation's samples, on the problem's model
    with the step's shoulder spring and the problem's limits."""
    b = problem.biped
    b.set_stiffness(evaluation.motion.stiffness)
    return Judge(b.model, b.limits, b.torque_max).check(evaluation.motion)
