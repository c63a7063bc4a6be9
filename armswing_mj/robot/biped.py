"""The biped of one arm configuration for the dynamics: the model without contacts, scratch data,
kinematics, actuation matrix and the limits of the optimal gait."""

from __future__ import annotations

from typing import cast

import mujoco
import numpy as np

from armswing_mj.robot.arms import ArmConfig, as_arms
from armswing_mj.robot.kinematics import BipedKinematics
from armswing_mj.robot.model import load_model
from armswing_mj.robot.params import DEFAULT_LIMITS, GaitLimits
from armswing_mj.robot.physics import ROOT_JOINTS, Physics


class Biped(Physics):
    """The read-out of :class:`Physics` on a model of its own, for ``mj_inverse``.

    Attributes (besides :class:`Physics`'):
      arm_config: the :class:`ArmConfig` (a free stiffness: the model's spring is its start value;
        :meth:`set_stiffness` changes it).
      model: its own copy, contact and constraints disabled (eq. 1 adds the ground reactions itself).
      data: scratch data for that model. kin: :class:`BipedKinematics`. limits: :class:`GaitLimits`.
      nq, nv, nu; unactuated: the dofs without actuator (the base, and the shoulders of passive
        arms); base: the 3 root dofs; passive_arms: the shoulder dofs without motor.
      B: (nv, nu) actuation matrix, gear 1. torque_max: (nu,) N m, the MJCF's ctrlrange (the legs'
        ``limits.leg_torque_max`` if set).
    """

    def __init__(self, arms: ArmConfig | str = "active", *, limits: GaitLimits = DEFAULT_LIMITS):
        self.arm_config = as_arms(arms)
        super().__init__(load_model(self.arm_config))
        m = self.model
        self.limits = limits
        m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        self.data = mujoco.MjData(m)
        self.kin = BipedKinematics(m)
        self.nq, self.nv, self.nu = m.nq, m.nv, m.nu
        self.unactuated = np.array([i for i in range(m.nv) if i not in set(self.actuated)], dtype=int)
        self.base = self.dofs(ROOT_JOINTS)
        self.passive_arms = np.array([i for i in self.arm_dofs if i not in set(self.actuated)], dtype=int)
        self._shoulder_joints = np.array([m.dof_jntid[i] for i in self.arm_dofs], dtype=int)
        self.B = np.zeros((m.nv, m.nu))
        self.B[self.actuated, np.arange(m.nu)] = m.actuator_gear[:, 0]
        self.torque_max = self.torque_limit.copy()
        if limits.leg_torque_max is not None:  # a sensitivity's stronger (or weaker) leg motors
            legs = [i for i, name in enumerate(self.actuator_names) if not name.startswith("shoulder")]
            self.torque_max[legs] = limits.leg_torque_max

    @property
    def mode(self) -> str:
        return self.arm_config.mode

    @property
    def stiffness(self) -> float:
        """The shoulder spring of the model, N m/rad."""
        return float(self.model.jnt_stiffness[self._shoulder_joints[0]]) if self._shoulder_joints.size else 0.0

    def set_stiffness(self, stiffness: float) -> None:
        """Set the shoulder spring of this biped's model (a free stiffness at its present value)."""
        self.model.jnt_stiffness[self._shoulder_joints] = stiffness

    def check_batch(self, name: str, array: np.ndarray, width: int) -> np.ndarray:
        """``array`` as float (N, width); ValueError naming the expected shape otherwise."""
        a = np.asarray(array, dtype=float)
        if a.ndim == 1:
            a = a[None]
        if a.ndim != 2 or a.shape[1] != width:
            raise ValueError(
                f"{name} must have shape ({width},) or (N, {width}) for the {self.mode} model; "
                f"got shape {np.shape(array)}"
            )
        return a

    def mass_matrix(self, qpos: np.ndarray) -> np.ndarray:
        """Joint-space inertia D(q), (nv, nv), for one configuration (nq,)."""
        d = self.data
        d.qpos[:] = self.check_batch("qpos", qpos, self.nq)[0]
        mujoco.mj_fwdPosition(self.model, d)
        full = np.zeros((self.nv, self.nv))
        mujoco.mj_fullM(self.model, d, full)
        return full

    def com(self, qpos: np.ndarray) -> np.ndarray:
        """Centre of mass (x, z) of the whole biped for one configuration, m."""
        d = self.data
        d.qpos[:] = self.check_batch("qpos", qpos, self.nq)[0]
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        return cast(np.ndarray, d.subtree_com[self.model.body("torso").id][[0, 2]].copy())
