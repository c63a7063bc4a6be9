"""The joint-PD controller of a gait in MuJoCo (the gait's feedforward torques plus a joint PD on its
reference) and the phase clock that synchronises a reference with the walking biped's contact events.

One PD law (:func:`pd_feedback`) and one gain schedule (:class:`GainSchedule`) serve the first
validator (``armswing replay --controller joint-pd``, which runs the law inside MuJoCo as affine
actuators on the time-indexed reference), the push study and the gym env's
:class:`ReferenceController`, whose reference follows a :class:`PhaseClock`. The replay's default
walkability controller, :mod:`armswing_mj.walk.wholebody`, runs on the same clock.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.phases import CONTACTS, WALK, Phase
from armswing_mj.walk.reference import Reference


@dataclasses.dataclass(frozen=True)
class GainSchedule:
    """Joint PD gains: kp in N m/rad, kd in N m s/rad, by joint role.

    leg: hips and knees, always. stance_ankle: the ankle of the flat stance foot in
    single support, which holds the whole body up as an inverted pendulum (m g l
    ~ 400 N m/rad: the servo must be stiffer than gravity's toppling stiffness).
    free_ankle: the other ankles (swing foot, feet turning on heel or toe in double
    support), which move feet of 0.012 kg m^2: stiff gains there ring with the
    contact springs. shoulder: actuated arms.
    """

    leg: tuple[float, float] = (300.0, 40.0)
    stance_ankle: tuple[float, float] = (800.0, 30.0)
    free_ankle: tuple[float, float] = (50.0, 1.0)
    shoulder: tuple[float, float] = (100.0, 5.0)

    def scaled(self, factor: float) -> GainSchedule:
        """Every gain times ``factor`` (the replay's ``--gain-scale``)."""
        return GainSchedule(
            **{f.name: tuple(factor * g for g in getattr(self, f.name)) for f in dataclasses.fields(self)}
        )

    def gains(self, actuator_names, phase: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd), (M, nu) each, for reference phases and step indices (M,): rows of :meth:`table`."""
        kp, kd = self.table(tuple(actuator_names))
        rows = np.asarray(phase, int), np.asarray(step, int) % 2
        return kp[rows], kd[rows]

    @functools.lru_cache(maxsize=16)  # noqa: B019 (a frozen schedule: a few, for the process's life)
    def table(self, actuator_names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd), (2, 2, nu) each: the gains by phase (:class:`Phase`) and step parity (odd steps swap the
        legs, so ankle_2 is the stance ankle there), computed once per actuator list (a controller's every
        period reads two rows)."""
        kp, kd = np.empty((2, 2, len(actuator_names))), np.empty((2, 2, len(actuator_names)))
        for phase in (spec.phase for spec in WALK.phases):
            for parity in (0, 1):
                for a, name in enumerate(actuator_names):
                    stance = phase == Phase.SINGLE and name.endswith("_1") == (parity == 0)
                    if name.startswith("ankle"):
                        gains = self.stance_ankle if stance else self.free_ankle
                    else:
                        gains = self.shoulder if name.startswith("shoulder") else self.leg
                    kp[phase, parity, a], kd[phase, parity, a] = gains
        kp.flags.writeable = kd.flags.writeable = False
        return kp, kd


def step_labels(step: int) -> dict[str, str]:
    """The contact geom of each gait label (heel_1, toe_1, heel_2, toe_2) in step ``step``: odd steps
    swap the legs."""
    swap = {"1": "2", "2": "1"}
    return {f"{p}_{i}": f"{p}_{swap[i] if step % 2 else i}" for p in ("heel", "toe") for i in "12"}


#: A held reference stops this far before the step's end, s, so that it stays in the step.
HOLD_EPSILON = 1e-9


class PhaseClock:
    """The reference time of a walking biped, reset at its contact events.

    Step k's reference runs from k T. In double support the front foot turns down about its heel; its
    toe's touching the floor (the toe impact, label toe_1, after ``min_double`` of the double-support
    time) starts single support: the clock jumps to k T + Tds. In single support the swing heel's
    landing (label heel_2, after ``min_single`` of the single-support time) starts step k + 1: the
    clock jumps to (k + 1) T. A step whose landing has not come by its end holds its end (the
    reference waits for the biped), or with ``wait=False`` goes on into the next step (the reference
    keeps its pace; a late heel lands into the next double support). So the reference never drifts from the biped by more than one
    phase's timing error, whatever happened in earlier steps.

    Attributes: step (k), local (the time within the step, s), time (k T + local, s).
    """

    def __init__(
        self, gait: Gait, *, min_double: float = 0.5, min_single: float = 0.5, wait: bool = True, toe_wait: float = 0.0
    ):
        self.step_time, self.ds_time = gait.step_time, gait.ds_time
        self.min_double, self.min_single, self.wait, self.toe_wait = min_double, min_single, wait, toe_wait
        self.waited = 0.0
        self.step, self.local = 0, 0.0

    @property
    def time(self) -> float:
        return self.step * self.step_time + self.local

    def advance(self, dt: float, touching) -> float:
        """Advance by ``dt`` s given which contact geoms touch the floor (a mapping name -> bool);
        returns the new reference time."""
        lab = step_labels(self.step)
        self.local += dt
        if self.local < self.ds_time:
            if touching[lab["toe_1"]] and self.local > self.min_double * self.ds_time:
                self.local = self.ds_time  # an early toe impact
        elif self.local - dt < self.ds_time and not touching[lab["toe_1"]] and self.waited < self.toe_wait:
            self.waited += dt  # a late toe impact: double support waits for it, up to toe_wait s
            self.local = self.ds_time - HOLD_EPSILON
        else:
            single = self.step_time - self.ds_time
            if touching[lab["heel_2"]] and self.local > self.ds_time + self.min_single * single:
                self.step, self.local, self.waited = self.step + 1, 0.0, 0.0  # the heel landing: the next step
            elif self.local > self.step_time - HOLD_EPSILON:
                if self.wait:
                    self.local = self.step_time - HOLD_EPSILON  # waiting for the heel
                else:
                    self.step, self.local, self.waited = self.step + 1, max(0.0, self.local - self.step_time), 0.0
        return self.time


def pd_feedback(
    kp: np.ndarray, kd: np.ndarray, q_ref: np.ndarray, q: np.ndarray, qd_ref: np.ndarray, qd: np.ndarray
) -> np.ndarray:
    """The feedback torque kp (q_ref - q) + kd (qd_ref - qd), N m, elementwise over (..., nu)."""
    return kp * (q_ref - q) + kd * (qd_ref - qd)


class ReferenceController:
    """tau = tau_ff(t_ref) + :func:`pd_feedback` on the actuated joints of the gait, clipped to the
    torque limits; gains by joint role (:class:`GainSchedule`, as in the replay).

    Call it with the time since the gait's start (s), the state (qpos (nq,), qvel (nv,)) and, for the
    phase-synchronised reference (:class:`PhaseClock`), which contact geoms touch the floor (a mapping
    name -> bool, or the env's ``contact_flags()`` in the order heel_1, toe_1, heel_2, toe_2); without
    them the reference is indexed by ``t``. Returns the action (nu,) in N m, in the gait's actuator
    order (the env's action order). Start each episode with a new controller or :meth:`reset`.
    """

    def __init__(self, gait: Gait, schedule: GainSchedule | None = None, torque_limit: np.ndarray | None = None):
        self.gait = gait
        self.reference = Reference(gait)
        self.schedule = schedule if schedule is not None else GainSchedule()
        physics = self.reference.physics
        self.actuators = physics.actuator_names
        self.dofs = physics.actuated
        self.limit = torque_limit
        self.reset()

    def reset(self) -> None:
        self.clock, self.last_time = PhaseClock(self.gait), 0.0

    def __call__(self, t: float, qpos: np.ndarray, qvel: np.ndarray, touching=None) -> np.ndarray:
        if touching is not None:
            if not hasattr(touching, "keys"):
                touching = dict(zip(CONTACTS, np.asarray(touching) > 0))
            t_ref = self.clock.advance(t - self.last_time, touching) if t > self.last_time else self.clock.time
            self.last_time = t
        else:
            t_ref = t
        ref = self.reference.sample(np.array([t_ref]), accelerations=False)
        kp, kd = self.schedule.gains(self.actuators, ref.phase, ref.step)
        tau = (
            ref.tau
            + pd_feedback(kp, kd, ref.qpos[:, self.dofs], qpos[self.dofs], ref.qvel[:, self.dofs], qvel[self.dofs])
        )[0]
        return tau if self.limit is None else np.clip(tau, -self.limit, self.limit)
