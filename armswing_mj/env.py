"""Gymnasium environment ``armswing_mj/ArmSwingWalker-v0``: the planar biped, for control and RL on arm swing."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv

from armswing_mj.gaitfile import Gait, load_gait
from armswing_mj.model import check_mode, check_stiffness, load_model, model_path
from armswing_mj.reference import Reference

CONTACT_SITES = ("heel_1", "toe_1", "heel_2", "toe_2")
POSITION_BOUND = 10.0  # m or rad, observation bound of qpos entries
RATE_BOUND = 50.0  # m/s or rad/s, observation bound of qvel entries


class ArmSwingWalkerEnv(MujocoEnv, utils.EzPickle):
    """The 9-link planar biped of Kaddar et al. (2015) walking on a floor, torque controlled.

    The physics is the MJCF's (``models/biped2d.xml``: 0.5 ms steps, stiff heel and toe
    contacts); this class holds only the task. With a reference gait (a gait file of
    ``armswing optimize``) episodes start on the gait's initial state and the
    observation carries the reference's stride phase; :class:`armswing_mj.control.ReferenceController`
    walks the gait in this env.

    ## Action space
    Joint torques in N m, one per actuator of the arm mode, bounded by the actuators'
    ``ctrlrange`` (150 N m legs, 60 N m shoulders). With ``normalize_actions=True`` the
    action is the torque divided by that bound, in [-1, 1] (what RL libraries expect;
    gymnasium's checker recommends it and warns otherwise):

    | mode    | actions (in order)                                                   |
    |---------|----------------------------------------------------------------------|
    | bound   | hip_1, knee_1, ankle_1, hip_2, knee_2, ankle_2                       |
    | passive | same as bound (the shoulders swing freely, optional spring)          |
    | active  | same, then shoulder_1, shoulder_2                                    |

    ## Observation space
    ``Box(low, high, (n,), float64)``, each entry clipped to its bounds: 10 m or rad for
    positions and angles, 50 m/s or rad/s for rates (a walking biped stays far inside;
    finite bounds keep the space checkable), [0, 1] for flags and phases:

    | entries            | what                                              | unit       |
    |--------------------|---------------------------------------------------|------------|
    | nq - 1             | qpos without root_x: root_z, root_pitch, joints   | m, rad     |
    | nv                 | qvel: root_x, root_z, root_pitch rates, joints    | m/s, rad/s |
    | 4                  | contact flags of heel_1, toe_1, heel_2, toe_2     | 0 or 1     |
    | 2 (with reference) | sin, cos of 2 pi t / (2 T), the stride phase       | 1          |

    n = 25 (active), 21 (bound) or 25 (passive), plus 2 with a reference gait.

    ## Rewards
    ``reward = speed + ctrl + healthy + tracking``, each term in ``info`` as ``reward_*``:

    - speed: ``speed_reward_weight * exp(-((v - V) / 0.2)^2)``, v the forward velocity of
      the centre of mass (m/s), V ``target_speed``.
    - ctrl: ``-ctrl_cost_weight * tau^T tau``, the sthenic cost of the paper (N^2 m^2) per step.
    - healthy: ``healthy_reward`` while not fallen.
    - tracking (with a reference and ``tracking_reward_weight`` > 0):
      ``tracking_reward_weight * exp(-|q - q_ref|^2 / 0.1)`` over the joints (rad).

    ## Episode end
    Terminated when the hip height leaves ``healthy_z_range`` (m) or |root_pitch| exceeds
    ``healthy_pitch_max`` (rad); truncated at 1000 steps (registration).

    ## Starting state
    The reference gait's initial state, or standing straight with both feet flat, plus
    uniform noise of ``reset_noise_scale`` on every qpos and qvel entry (m, rad, m/s,
    rad/s), the base lifted by the same amount so that no foot starts in the floor.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array", "depth_array"]}

    def __init__(self, arm_mode: str = "active", shoulder_stiffness: float = 0.0, target_speed: float = 1.0,
                 reference_gait: str | Gait | None = None, frame_skip: int = 10, speed_reward_weight: float = 1.0,
                 ctrl_cost_weight: float = 1e-4, healthy_reward: float = 1.0, tracking_reward_weight: float = 0.0,
                 healthy_z_range: tuple[float, float] = (0.6, 1.1), healthy_pitch_max: float = 0.8,
                 reset_noise_scale: float = 5e-3, normalize_actions: bool = False, render_mode: str | None = None,
                 width: int = 480, height: int = 480, camera: str = "side"):
        utils.EzPickle.__init__(self, arm_mode, shoulder_stiffness, target_speed, reference_gait, frame_skip,
                                speed_reward_weight, ctrl_cost_weight, healthy_reward, tracking_reward_weight,
                                healthy_z_range, healthy_pitch_max, reset_noise_scale, normalize_actions, render_mode,
                                width, height, camera)
        self.arm_mode = check_mode(arm_mode)
        self.shoulder_stiffness = check_stiffness(shoulder_stiffness)
        if not (np.isfinite(target_speed) and target_speed >= 0):
            raise ValueError(f"target_speed must be a finite number >= 0 in m/s, got {target_speed!r}")
        if not (isinstance(frame_skip, int) and frame_skip >= 1):
            raise ValueError(f"frame_skip must be a positive integer, got {frame_skip!r}")
        self.gait = load_gait(reference_gait) if isinstance(reference_gait, str) else reference_gait
        if self.gait is not None and (self.gait.mode != self.arm_mode or self.gait.stiffness != self.shoulder_stiffness):
            raise ValueError(f"reference gait is for {self.gait.mode} arms with k = {self.gait.stiffness}; "
                             f"the env has {self.arm_mode} arms with k = {self.shoulder_stiffness}")
        self.reference = Reference(self.gait) if self.gait is not None else None
        self.target_speed = float(target_speed)
        self.speed_reward_weight = speed_reward_weight
        self.ctrl_cost_weight = ctrl_cost_weight
        self.healthy_reward_value = healthy_reward
        self.tracking_reward_weight = tracking_reward_weight
        self.healthy_z_range = healthy_z_range
        self.healthy_pitch_max = healthy_pitch_max
        self.reset_noise_scale = reset_noise_scale
        self.normalize_actions = bool(normalize_actions)
        size = load_model(self.arm_mode, self.shoulder_stiffness)
        n_phase = 2 if self.reference is not None else 0
        high = np.concatenate([np.full(size.nq - 1, POSITION_BOUND), np.full(size.nv, RATE_BOUND),
                               np.ones(len(CONTACT_SITES) + n_phase)])
        low = np.concatenate([-high[:size.nq - 1 + size.nv], np.zeros(len(CONTACT_SITES)), -np.ones(n_phase)])
        MujocoEnv.__init__(self, str(model_path()), frame_skip,
                           observation_space=spaces.Box(low, high, dtype=np.float64),
                           render_mode=render_mode, width=width, height=height, camera_name=camera)
        self.metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": int(np.round(1.0 / self.dt))}
        m = self.model
        self._root_z = m.joint("root_z").qposadr[0]
        self._pitch = m.joint("root_pitch").qposadr[0]
        self._joints = np.array([m.joint(j).qposadr[0] for j in range(m.njnt) if not m.joint(j).name.startswith("root")])
        self._torso = m.body("torso").id
        self._hip_height = float(m.body("torso").pos[2])
        self._contact_geoms = [m.geom(s).id for s in CONTACT_SITES]
        self._floor = m.geom("floor").id

    def _set_action_space(self):
        low, high = self.model.actuator_ctrlrange.T
        self._torque_bound = high.copy()
        if self.normalize_actions:
            self.action_space = spaces.Box(-1.0, 1.0, (self.model.nu,), np.float32)
        else:
            self.action_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
        return self.action_space

    def torque(self, action) -> np.ndarray:
        """Joint torques (nu,) in N m of an action."""
        action = np.asarray(action, dtype=np.float64)
        return action * self._torque_bound if self.normalize_actions else action

    def _initialize_simulation(self):
        import mujoco

        model = load_model(self.arm_mode, self.shoulder_stiffness)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    # named read-outs
    @property
    def hip_height(self) -> float:
        """Height of the hip (torso frame) above the floor, m."""
        return self._hip_height + float(self.data.qpos[self._root_z])

    @property
    def torso_pitch(self) -> float:
        """root_pitch, rad (positive: leaning forward)."""
        return float(self.data.qpos[self._pitch])

    @property
    def com_velocity(self) -> float:
        """Forward velocity of the centre of mass, m/s."""
        return float(self.data.subtree_linvel[self._torso][0])

    def contact_flags(self) -> np.ndarray:
        """(4,) 1.0 where heel_1, toe_1, heel_2, toe_2 touch the floor."""
        flags = np.zeros(len(CONTACT_SITES))
        d = self.data
        for i in range(d.ncon):
            pair = (d.contact.geom1[i], d.contact.geom2[i])
            if self._floor in pair:
                other = pair[1] if pair[0] == self._floor else pair[0]
                if other in self._contact_geoms:
                    flags[self._contact_geoms.index(other)] = 1.0
        return flags

    @property
    def is_healthy(self) -> bool:
        low, high = self.healthy_z_range
        return bool(low < self.hip_height < high and abs(self.torso_pitch) < self.healthy_pitch_max)

    def _get_obs(self) -> np.ndarray:
        parts = [self.data.qpos.flat[1:], self.data.qvel.flat, self.contact_flags()]
        if self.reference is not None:
            phase = 2 * np.pi * self.data.time / (2 * self.gait.step_time)
            parts.append(np.array([np.sin(phase), np.cos(phase)]))
        obs = np.concatenate(parts).astype(np.float64)
        return np.clip(obs, self.observation_space.low, self.observation_space.high)

    def step(self, action):
        self.do_simulation(self.torque(action), self.frame_skip)
        velocity = self.com_velocity
        terms = {
            "reward_speed": self.speed_reward_weight * float(np.exp(-(((velocity - self.target_speed) / 0.2) ** 2))),
            "reward_ctrl": -self.ctrl_cost_weight * float(np.sum(self.data.actuator_force**2)),
            "reward_healthy": self.healthy_reward_value if self.is_healthy else 0.0,
            "reward_tracking": 0.0,
        }
        if self.reference is not None and self.tracking_reward_weight > 0:
            ref = self.reference.sample(np.array([self.data.time]))
            err = self.data.qpos[self._joints] - ref.qpos[0, self._joints]
            terms["reward_tracking"] = self.tracking_reward_weight * float(np.exp(-np.sum(err**2) / 0.1))
        reward = terms["reward_speed"] + terms["reward_ctrl"] + terms["reward_healthy"] + terms["reward_tracking"]
        terminated = not self.is_healthy
        info = {**terms, "x_position": float(self.data.qpos[0]), "com_velocity": velocity,
                "hip_height": self.hip_height, "torso_pitch": self.torso_pitch, "time": float(self.data.time)}
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), reward, terminated, False, info

    def reset_model(self) -> np.ndarray:
        scale = self.reset_noise_scale
        if self.gait is not None:
            qpos, qvel = self.gait.qpos[0].copy(), self.gait.qvel[0].copy()
        else:
            qpos, qvel = self.init_qpos.copy(), self.init_qvel.copy()
        qpos = qpos + self.np_random.uniform(-scale, scale, size=self.model.nq)
        qpos[self._root_z] += scale  # the noise never pushes a foot into the floor
        qvel = qvel + self.np_random.uniform(-scale, scale, size=self.model.nv)
        self.set_state(qpos, qvel)
        return self._get_obs()

    def _get_reset_info(self):
        return {"x_position": float(self.data.qpos[0]), "hip_height": self.hip_height}
