"""The controller of a gait in MuJoCo: the gait's feedforward torques plus a joint PD on its reference.

One PD law (:func:`pd_feedback`) and one gain schedule (:class:`GainSchedule`) serve the replay
validator (which runs the law inside MuJoCo as affine actuators) and the gym env's
:class:`ReferenceController`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from armswing_mj.robot.gaitfile import Gait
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

    def gains(self, actuator_names, phase: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd), (M, nu) each, for reference phases and step indices (M,)."""
        m = len(phase)
        kp, kd = np.empty((m, len(actuator_names))), np.empty((m, len(actuator_names)))
        for a, name in enumerate(actuator_names):
            if name.startswith("ankle"):
                # the joint's label in step k: odd steps swap legs, so ankle_2 is the stance ankle there
                label_1 = (name.endswith("_1")) == (step % 2 == 0)
                stance = (phase == 1) & label_1
                kp[:, a] = np.where(stance, self.stance_ankle[0], self.free_ankle[0])
                kd[:, a] = np.where(stance, self.stance_ankle[1], self.free_ankle[1])
            else:
                kp[:, a], kd[:, a] = self.shoulder if name.startswith("shoulder") else self.leg
        return kp, kd


def pd_feedback(kp: np.ndarray, kd: np.ndarray, q_ref: np.ndarray, q: np.ndarray, qd_ref: np.ndarray,
                qd: np.ndarray) -> np.ndarray:
    """The feedback torque kp (q_ref - q) + kd (qd_ref - qd), N m, elementwise over (..., nu)."""
    return kp * (q_ref - q) + kd * (qd_ref - qd)


class ReferenceController:
    """tau = tau_ff(t) + :func:`pd_feedback` on the actuated joints of the gait, clipped to the
    torque limits; gains by joint role (:class:`GainSchedule`, as in the replay).

    Call it with the time since the gait's start (s) and the state (qpos (nq,), qvel (nv,)) to get
    the action (nu,) in N m, in the gait's actuator order (the env's action order).
    """

    def __init__(self, gait: Gait, schedule: GainSchedule | None = None, torque_limit: np.ndarray | None = None):
        self.reference = Reference(gait)
        self.schedule = schedule if schedule is not None else GainSchedule()
        physics = self.reference.physics
        self.actuators = physics.actuator_names
        self.dofs = physics.actuated
        self.limit = torque_limit

    def __call__(self, t: float, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        ref = self.reference.sample(np.array([t]))
        kp, kd = self.schedule.gains(self.actuators, ref.phase, ref.step)
        tau = (ref.tau + pd_feedback(kp, kd, ref.qpos[:, self.dofs], qpos[self.dofs], ref.qvel[:, self.dofs],
                                     qvel[self.dofs]))[0]
        return tau if self.limit is None else np.clip(tau, -self.limit, self.limit)
