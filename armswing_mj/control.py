"""A scripted controller for the gym env: a gait's feedforward torques plus a joint PD on its reference."""

from __future__ import annotations

import numpy as np

from armswing_mj.gaitfile import Gait
from armswing_mj.reference import Reference
from armswing_mj.replay import GainSchedule


class ReferenceController:
    """tau = tau_ff(t) + kp (q_ref(t) - q) + kd (qd_ref(t) - qd) on the actuated joints of the gait,
    clipped to the torque limits; gains by joint role (:class:`GainSchedule`, as in the replay).

    Call it with the time since the gait's start (s) and the state (qpos (nq,), qvel (nv,)) to get
    the action (nu,) in N m, in the gait's actuator order (the env's action order).
    """

    def __init__(self, gait: Gait, schedule: GainSchedule | None = None, torque_limit: np.ndarray | None = None):
        self.reference = Reference(gait)
        self.schedule = schedule if schedule is not None else GainSchedule()
        self.actuators = list(gait.meta["actuator_names"])
        names = list(gait.meta["joint_names"])
        self.dofs = np.array([names.index(a) for a in self.actuators])
        self.limit = torque_limit

    def __call__(self, t: float, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        ref = self.reference.sample(np.array([t]))
        kp, kd = self.schedule.gains(self.actuators, ref.phase, ref.step)
        tau = (ref.tau + kp * (ref.qpos[:, self.dofs] - qpos[self.dofs]) + kd * (ref.qvel[:, self.dofs] - qvel[self.dofs]))[0]
        return tau if self.limit is None else np.clip(tau, -self.limit, self.limit)
