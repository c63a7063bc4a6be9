"""Push robustness, beyond the paper: the largest horizontal impulse on the torso after which a gait,
walking under the phase-synchronised controller of :mod:`armswing_mj.walk.control` (the
:class:`~armswing_mj.walk.control.ReferenceController` law of the gym env: feedforward plus joint PD,
its reference clock reset at the toe impact and the heel landing, :class:`~armswing_mj.walk.loop.ClosedLoop`'s
1 ms control period), still
completes its steps.

The controller is the phase-synchronised one, not the replay's time-indexed one: under a time-indexed
reference the committed 1 m/s gaits fall after pushes of 0-1.75 N s in every phase (a push shifts
the step's timing and the reference does not wait), which measures the clock, not the gait.

A push is a constant horizontal force on the torso, applied at the height of the whole body's centre
of mass, for :data:`PUSH_DURATION` s, starting at a named instant of step :data:`PUSH_STEP` (after
four steps of settling); its size is its impulse in N s. The biped survives it if it completes
:data:`STEPS_AFTER` more steps (heel landings) without a fall (hip below 0.5 m or |torso pitch| above
0.8 rad, the validator's :class:`~armswing_mj.walk.checks.Thresholds`) within
:data:`TIME_ALLOWANCE` times their nominal duration. The largest surviving impulse is found by
bisection on a grid of :data:`RESOLUTION` N s in [0, :data:`MAX_IMPULSE`]; the runs of a round
step in lockstep, their references sampled in one call. Recovery: the steps after the pushed one
until the steps' rms joint tracking error is back, for good, within :data:`RECOVERY_TOLERANCE` of
the step before the push.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.model import load_model
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.checks import Thresholds
from armswing_mj.walk.control import GainSchedule, PhaseClock, pd_feedback
from armswing_mj.walk.loop import ClosedLoop
from armswing_mj.walk.reference import Reference

#: Duration of a push, s.
PUSH_DURATION = 0.05
#: The step (counted from 0) in which the push starts (after four steps in which the phase-synchronised
#: walk settles to its own steady tracking error), and the steps the biped must complete after it.
PUSH_STEP = 4
STEPS_AFTER = 10
#: A step has recovered when its rms tracking error is at most this factor times the step's before
#: the push (the steady walk repeats its error to 1e-3 rad from step to step).
RECOVERY_TOLERANCE = 1.05
#: The steps must be done within this many times their nominal duration (else the biped stalled).
TIME_ALLOWANCE = 1.5
#: The bisection's upper end and resolution, N s (45 kg at 1 m/s carry about 45 N s).
MAX_IMPULSE = 64.0
RESOLUTION = 1.0
#: Where in the step a push starts, as (fraction of double support, fraction of single support):
#: the middle of double support, and 20%, 50%, 80% into single support.
PHASES = {
    "double support": (0.5, 0.0),
    "early single support": (1.0, 0.2),
    "mid single support": (1.0, 0.5),
    "late single support": (1.0, 0.8),
}
DIRECTIONS = {"forward": 1.0, "backward": -1.0}


@dataclasses.dataclass(frozen=True)
class Push:
    """A push: where in the step (a key of :data:`PHASES`), which way (forward, backward), how hard (N s)."""

    phase: str
    direction: str
    impulse: float

    def __post_init__(self):
        if self.phase not in PHASES:
            raise ValueError(f"push phase must be one of {', '.join(PHASES)}; got {self.phase!r}")
        if self.direction not in DIRECTIONS:
            raise ValueError(f"push direction must be forward or backward; got {self.direction!r}")
        if isinstance(self.impulse, bool) or not (
            isinstance(self.impulse, int | float) and math.isfinite(self.impulse) and self.impulse >= 0
        ):
            raise ValueError(f"push impulse must be a finite number >= 0 in N s; got {self.impulse!r}")

    def start(self, gait: Gait) -> float:
        """The reference time at which the push starts, s: in step :data:`PUSH_STEP`, at its phase."""
        ds, ss = PHASES[self.phase]
        return PUSH_STEP * gait.step_time + ds * gait.ds_time + ss * (gait.step_time - gait.ds_time)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """One pushed walk: survived, the time (s) of a fall or stall if not, the steps completed, and the
    joints' rms tracking error of each step (rad)."""

    survived: bool
    end_time: float | None
    steps: int
    step_rms: np.ndarray

    def recovery(self) -> int | None:
        """Steps after the pushed one until the step rms is back, and stays to the walk's end, within
        :data:`RECOVERY_TOLERANCE` of the step's before the push; None if not within the walk (or it fell)."""
        if not self.survived:
            return None
        high = self.step_rms[PUSH_STEP + 1 :] > RECOVERY_TOLERANCE * self.step_rms[PUSH_STEP - 1]
        if high[-1]:
            return None
        return int(np.flatnonzero(high)[-1]) + 2 if high.any() else 1


def walk_pushed(gait: Gait, pushes: Sequence[Push], *, schedule: GainSchedule | None = None) -> list[Outcome]:
    """Walk ``gait`` once per push from its initial state, all walks in lockstep; their outcomes.

    The push acts from its start on the walk's own reference clock (so it lands at the same phase of
    the step however the earlier steps were timed); ``schedule``: the controller's gains."""
    schedule = schedule if schedule is not None else GainSchedule()
    model = load_model(gait.arms)
    physics, reference = Physics(model), Reference(gait)
    physics.check_gait(gait)
    dofs, limit = physics.actuated, physics.torque_limit
    steps = PUSH_STEP + 1 + STEPS_AFTER
    deadline = TIME_ALLOWANCE * steps * gait.step_time
    th = Thresholds()
    torso = model.body("torso").id
    n = len(pushes)
    loops = [ClosedLoop(model, mujoco.MjData(model), physics, PhaseClock(gait)) for _ in range(n)]
    datas, clocks = [lp.data for lp in loops], [lp.clock for lp in loops]
    for d in datas:
        d.qpos[:], d.qvel[:] = gait.qpos[0], gait.qvel[0]
        mujoco.mj_forward(model, d)
    starts = np.array([p.start(gait) for p in pushes])
    wrench = [_wrench(model, reference, p, s, torso) for p, s in zip(pushes, starts)]
    pushing, pushed_at = np.zeros(n, dtype=bool), np.zeros(n)
    err2, count = np.zeros((n, steps)), np.zeros((n, steps))
    end: list[float | None] = [None] * n
    running = list(range(n))
    while running:
        t_ref = np.array([clocks[i].time for i in running])
        ref = reference.sample(t_ref)
        kp, kd = schedule.gains(physics.actuator_names, ref.phase, ref.step)
        q = np.array([datas[i].qpos[dofs] for i in running])
        qd = np.array([datas[i].qvel[dofs] for i in running])
        tau = np.clip(ref.tau + pd_feedback(kp, kd, ref.qpos[:, dofs], q, ref.qvel[:, dofs], qd), -limit, limit)
        still = []
        for j, i in enumerate(running):
            d, clock = datas[i], clocks[i]
            k = min(clock.step, steps - 1)
            err2[i, k] += np.sum((q[j] - ref.qpos[j, dofs]) ** 2)
            count[i, k] += len(dofs)
            if not pushing[i] and clock.time >= starts[i]:
                pushing[i], pushed_at[i] = True, d.time  # from here on the push keeps to simulated time
            d.xfrc_applied[torso] = wrench[i] if pushing[i] and d.time < pushed_at[i] + PUSH_DURATION else 0.0
            loops[i].tick(tau[j])
            if loops[i].down(th) or d.time > deadline:
                end[i] = float(d.time)
            elif clock.step < steps:
                still.append(i)
        running = still
    rms = np.sqrt(err2 / np.maximum(count, 1))
    return [Outcome(end[i] is None, end[i], min(clocks[i].step, steps), rms[i]) for i in range(n)]


def torso_wrench(data: mujoco.MjData, torso: int, force: float) -> np.ndarray:
    """The torso's ``xfrc_applied`` (6,) of a horizontal force ``force`` (N, +x forward) at the height of
    the whole body's centre of mass: at the torso's own centre of mass (where MuJoCo applies it) the
    force and the moment (z_com - z_torso) force about y, the heights of ``data``'s positions."""
    return np.array([force, 0.0, 0.0, 0.0, (data.subtree_com[0, 2] - data.xipos[torso, 2]) * force, 0.0])


def _wrench(model: mujoco.MjModel, reference: Reference, push: Push, start: float, torso: int) -> np.ndarray:
    """The push as the torso's ``xfrc_applied`` (6,): :func:`torso_wrench` of F = +-impulse /
    :data:`PUSH_DURATION`, the heights from the reference at the push's start."""
    data = mujoco.MjData(model)
    data.qpos[:] = reference.sample(np.array([start])).qpos[0]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return torso_wrench(data, torso, DIRECTIONS[push.direction] * push.impulse / PUSH_DURATION)


@dataclasses.dataclass(frozen=True)
class Robustness:
    """The largest surviving impulse of one gait, phase and direction (N s, on the :data:`RESOLUTION`
    grid), the smallest failing one, the recovery at the largest (steps; None: not within the walk),
    the walks run, and a status: ``bounded`` (the largest survives, the smallest failing fails),
    ``falls unpushed`` (impulse 0 fails), ``beyond range`` (:data:`MAX_IMPULSE` survives)."""

    phase: str
    direction: str
    max_impulse: float
    min_failing: float | None
    recovery: int | None
    status: str
    walks: int


def robustness(
    gait: Gait,
    cases: Sequence[tuple[str, str]],
    *,
    schedule: GainSchedule | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[Robustness]:
    """:class:`Robustness` of ``gait`` for each (phase, direction), the bisections advanced together
    (a round's walks in lockstep); ``progress(round, open cases)`` after each round."""
    ends = walk_pushed(gait, [Push(ph, d, x) for ph, d in cases for x in (0.0, MAX_IMPULSE)], schedule=schedule)
    zero, top = ends[0::2], ends[1::2]
    lo = [MAX_IMPULSE if t.survived else 0.0 for t in top]
    hi: list[float | None] = [None if t.survived else MAX_IMPULSE for t in top]
    best = [t if t.survived else z for z, t in zip(zero, top)]
    walks = [2] * len(cases)
    rounds = 0
    while True:
        open_ = [i for i in range(len(cases)) if zero[i].survived and hi[i] is not None and hi[i] - lo[i] > RESOLUTION]
        if not open_:
            break
        mids = [RESOLUTION * math.floor((lo[i] + hi[i]) / 2 / RESOLUTION) for i in open_]
        outcomes = walk_pushed(gait, [Push(*cases[i], m) for i, m in zip(open_, mids)], schedule=schedule)
        for i, m, o in zip(open_, mids, outcomes):
            walks[i] += 1
            if o.survived:
                lo[i], best[i] = m, o
            else:
                hi[i] = m
        rounds += 1
        if progress is not None:
            progress(rounds, len(open_))
    out = []
    for i, (ph, d) in enumerate(cases):
        if not zero[i].survived:
            out.append(Robustness(ph, d, float("nan"), 0.0, None, "falls unpushed", walks[i]))
        else:
            out.append(
                Robustness(
                    ph, d, lo[i], hi[i], best[i].recovery(), "beyond range" if hi[i] is None else "bounded", walks[i]
                )
            )
    return out
