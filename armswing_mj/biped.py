"""The biped of one arm mode: MuJoCo model, data, named indices and read-outs."""

from __future__ import annotations

import mujoco
import numpy as np

from armswing_mj.kinematics import BipedKinematics
from armswing_mj.model import check_mode, load_model
from armswing_mj.params import ARM_JOINTS, DEFAULT_LIMITS, GEOMETRY, ROOT_JOINTS, BipedGeometry, GaitLimits


class Biped:
    """A MuJoCo model of the biped with the indices the dynamics needs.

    Attributes:
      mode, stiffness: arm mode and shoulder spring (N m/rad).
      model: the model, contact and constraints disabled (for ``mj_inverse``:
        eq. 1 adds the ground reactions itself).
      data: scratch data for that model.
      kin: :class:`BipedKinematics`.
      joint_names: (nq,) names in qpos order; actuator_names: (nu,).
      actuated: (nu,) dof of each actuator; unactuated: the other dofs
        (the base, and the shoulders of passive arms); base: the 3 root dofs;
        arms: the shoulder dofs (empty for bound arms).
      B: (nv, nu) actuation matrix, gear 1.
    """

    def __init__(self, mode: str = "active", stiffness: float = 0.0, *,
                 geometry: BipedGeometry = GEOMETRY, limits: GaitLimits = DEFAULT_LIMITS):
        self.mode = check_mode(mode)
        self.model = load_model(mode, stiffness)
        self.stiffness = float(stiffness)
        self.geometry = geometry
        self.limits = limits
        self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        self.data = mujoco.MjData(self.model)
        self.kin = BipedKinematics(self.model)
        m = self.model
        self.nq, self.nv, self.nu = m.nq, m.nv, m.nu
        self.joint_names = tuple(m.joint(j).name for j in range(m.njnt))
        self.actuator_names = tuple(m.actuator(a).name for a in range(m.nu))
        self.actuated = np.array([m.jnt_dofadr[m.actuator_trnid[a, 0]] for a in range(m.nu)], dtype=int)
        self.unactuated = np.array([i for i in range(m.nv) if i not in set(self.actuated)], dtype=int)
        self.base = np.array([m.joint(n).dofadr[0] for n in ROOT_JOINTS], dtype=int)
        self.arms = np.array([m.joint(n).dofadr[0] for n in ARM_JOINTS if n in self.joint_names], dtype=int)
        self.passive_arms = np.array([i for i in self.arms if i not in set(self.actuated)], dtype=int)
        self.B = np.zeros((m.nv, m.nu))
        self.B[self.actuated, np.arange(m.nu)] = m.actuator_gear[:, 0]
        self.torque_max = np.array([limits.torque_max(n) for n in self.actuator_names])

    def index(self, joint: str) -> int:
        """qpos (= qvel) index of a joint by name."""
        try:
            return self.joint_names.index(joint)
        except ValueError:
            raise ValueError(f"no joint {joint!r} in the {self.mode} model; joints are {', '.join(self.joint_names)}") from None

    def check_batch(self, name: str, array: np.ndarray, width: int) -> np.ndarray:
        """``array`` as float (N, width); ValueError naming the expected shape otherwise."""
        a = np.asarray(array, dtype=float)
        if a.ndim == 1:
            a = a[None]
        if a.ndim != 2 or a.shape[1] != width:
            raise ValueError(f"{name} must have shape ({width},) or (N, {width}) for the {self.mode} model; "
                             f"got shape {np.shape(array)}")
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
        return d.subtree_com[self.model.body("torso").id][[0, 2]].copy()

    def total_mass(self) -> float:
        """kg."""
        return float(self.model.body_subtreemass[0])

