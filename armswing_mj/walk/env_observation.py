"""The env's observation: its layout, bounds and vector (the Observation space table of
:class:`~armswing_mj.walk.env.ArmSwingWalkerEnv`)."""

from __future__ import annotations

import mujoco
import numpy as np
from gymnasium import spaces

from armswing_mj.robot.phases import CONTACTS
from armswing_mj.robot.physics import Physics

#: Observation bound of qpos entries, m or rad (root_x: :attr:`Observation.x_bound`), and of qvel entries,
#: m/s or rad/s: a walking biped stays far inside; finite bounds keep the space checkable.
POSITION_BOUND = 10.0
RATE_BOUND = 50.0


class Observation:
    """The observation's parts, in order: qpos (root_x left out when ``exclude_root_x``), qvel, the four
    contact flags, the stride phase (sin, cos; with a reference gait) and q_ref, qd_ref (with
    ``reference_in_observation``); each entry clipped to the space's bounds.

    ``space``: the gymnasium Box; ``structure``: the parts' sizes by name (and ``skipped_qpos``).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        physics: Physics,
        *,
        exclude_root_x: bool,
        with_phase: bool,
        reference_in_observation: bool,
        episode_duration: float,
    ):
        root_x = physics.qpos_index("root_x")
        self.joints = physics.joints
        self.qpos = np.array([i for i in range(model.nq) if i != root_x or not exclude_root_x], dtype=int)
        self.reference_in_observation = reference_in_observation
        nj = len(self.joints)
        position_high = np.full(model.nq, POSITION_BOUND)
        position_high[root_x] = POSITION_BOUND + RATE_BOUND * episode_duration  # at the rate bound all episode
        parts = {
            "qpos": position_high[self.qpos],
            "qvel": np.full(model.nv, RATE_BOUND),
            "contact": np.ones(len(CONTACTS)),
            "phase": np.ones(2 if with_phase else 0),
            "q_ref": np.full(nj if reference_in_observation else 0, POSITION_BOUND),
            "qd_ref": np.full(nj if reference_in_observation else 0, RATE_BOUND),
        }
        self.high = np.concatenate(list(parts.values()))
        self.low = -self.high
        start = len(parts["qpos"]) + len(parts["qvel"])
        self.low[start : start + len(CONTACTS)] = 0.0
        self.structure = {"skipped_qpos": int(exclude_root_x), **{name: len(v) for name, v in parts.items()}}
        self.space = spaces.Box(self.low, self.high, dtype=np.float64)

    def __call__(self, data: mujoco.MjData, flags: np.ndarray, phase: float | None, ref=None) -> np.ndarray:
        """The observation (n,): ``flags`` (4,) the contact flags, ``phase`` the stride phase in rad
        (2 pi t_ref / (2 T); None without a reference), ``ref`` the reference's sample at t_ref (one row;
        with ``reference_in_observation``)."""
        parts = [data.qpos[self.qpos], data.qvel, flags]
        if phase is not None:
            parts.append(np.array([np.sin(phase), np.cos(phase)]))
        if self.reference_in_observation:
            parts += [ref.qpos[0, self.joints], ref.qvel[0, self.joints]]
        return np.clip(np.concatenate(parts).astype(np.float64), self.low, self.high)
