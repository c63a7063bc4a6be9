"""Gymnasium environment ``armswing_mj/ArmSwingWalker-v0``: the planar biped, for control and RL on arm swing."""

from __future__ import annotations

import os
from typing import ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.mujoco import MujocoEnv

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait, load_gait
from armswing_mj.robot.model import load_model, model_path
from armswing_mj.robot.physics import CONTACTS, Physics
from armswing_mj.walk.reference import Reference

#: Width of the speed reward's bell, m/s, and of the tracking reward's, rad^2.
SPEED_REWARD_WIDTH = 0.2
TRACKING_REWARD_WIDTH = 0.1
#: Frames per second of the env's renders at most.
MAX_RENDER_FPS = 60
POSITION_BOUND = 10.0  # m or rad, observation bound of qpos entries
RATE_BOUND = 50.0  # m/s or rad/s, observation bound of qvel entries


class ArmSwingWalkerEnv(MujocoEnv, utils.EzPickle):
    """The 9-link planar biped of Kaddar et al. (2015) walking on a floor, torque controlled.

    The physics is the MJCF's (``models/biped2d.xml``: 0.5 ms steps, stiff heel and toe
    contacts); this class holds only the task. With a reference gait (a gait file of
    ``armswing optimize``) episodes start on the gait's initial state and the
    observation carries the reference's stride phase; :class:`armswing_mj.walk.control.ReferenceController`
    walks the gait in this env (given ``contact_flags()``, its reference clock follows the biped's
    toe impacts and heel landings).

    ## Control period
    ``frame_skip`` 2 by default: a 1 ms control period. The stance ankle holds the whole body
    as an inverted pendulum and needs a servo stiffer than m g l (800 N m/rad); held over 2.5 ms
    (``frame_skip`` 5) or 5 ms (10) that servo rings, and the reference controller falls within
    4 steps, while at 1 ms it walks every committed gait for 20 steps (tests/test_env.py).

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

    A non-finite action raises ValueError (MuJoCo would zero it silently).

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
    ``healthy_pitch_max`` (rad); truncated when the simulated time reaches ``episode_duration``
    (s, default 20: a duration, so the episode is as long at every ``frame_skip``).

    ## Rendering
    ``render_fps`` is the control rate 1 / dt capped at 60 frames per second: above 60 Hz a video
    of every step plays slower than real time by the ratio (3.3 x at the default 200 Hz).

    ## Starting state
    The reference gait's initial state, or standing straight with both feet flat, plus
    uniform noise of ``reset_noise_scale`` on every qpos and qvel entry (m, rad, m/s,
    rad/s), the base lifted by the same amount so that no foot starts in the floor.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array", "depth_array"]}

    def __init__(self, arm_mode: str = "active", shoulder_stiffness: float = 0.0, target_speed: float = 1.0,
                 reference_gait: str | Gait | None = None, frame_skip: int = 2, speed_reward_weight: float = 1.0,
                 ctrl_cost_weight: float = 1e-4, healthy_reward: float = 1.0, tracking_reward_weight: float = 0.0,
                 healthy_z_range: tuple[float, float] = (0.6, 1.1), healthy_pitch_max: float = 0.8,
                 reset_noise_scale: float = 5e-3, normalize_actions: bool = False, render_mode: str | None = None,
                 width: int = 480, height: int = 480, camera: str = "side", episode_duration: float = 20.0):
        utils.EzPickle.__init__(self, arm_mode, shoulder_stiffness, target_speed, reference_gait, frame_skip,
                                speed_reward_weight, ctrl_cost_weight, healthy_reward, tracking_reward_weight,
                                healthy_z_range, healthy_pitch_max, reset_noise_scale, normalize_actions, render_mode,
                                width, height, camera, episode_duration)
        self.arms = ArmConfig(arm_mode, shoulder_stiffness)  # the one parse of the env's arms
        self.arm_mode, self.shoulder_stiffness = self.arms.mode, self.arms.stiffness
        if not (np.isfinite(target_speed) and target_speed >= 0):
            raise ValueError(f"target_speed must be a finite number >= 0 in m/s, got {target_speed!r}")
        if not (isinstance(episode_duration, (int, float)) and np.isfinite(episode_duration) and episode_duration > 0):
            raise ValueError(f"episode_duration must be a finite number > 0 in s, got {episode_duration!r}")
        self.episode_duration = float(episode_duration)
        if not (isinstance(frame_skip, int) and frame_skip >= 1):
            raise ValueError(f"frame_skip must be a positive integer, got {frame_skip!r}")
        if isinstance(reference_gait, (str, os.PathLike)):
            reference_gait = load_gait(reference_gait)
        elif reference_gait is not None and not isinstance(reference_gait, Gait):
            raise ValueError(f"reference_gait must be a gait file path, a Gait or None; got {type(reference_gait).__name__}")
        self.gait = reference_gait
        if self.gait is not None and self.gait.arms != self.arms:
            raise ValueError(f"reference gait is for {self.gait.arms}; the env has {self.arms}")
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
        self.physics = Physics.of(self.arms)
        size = self.physics.model
        n_phase = 2 if self.reference is not None else 0
        high = np.concatenate([np.full(size.nq - 1, POSITION_BOUND), np.full(size.nv, RATE_BOUND),
                               np.ones(len(CONTACTS) + n_phase)])
        low = np.concatenate([-high[:size.nq - 1 + size.nv], np.zeros(len(CONTACTS)), -np.ones(n_phase)])
        MujocoEnv.__init__(self, str(model_path()), frame_skip,
                           observation_space=spaces.Box(low, high, dtype=np.float64),
                           render_mode=render_mode, width=width, height=height, camera_name=camera)
        self.metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": min(MAX_RENDER_FPS, int(np.round(1.0 / self.dt)))}
        m = self.model
        self._torso = m.body("torso").id
        self._contact_geoms = [m.geom(s).id for s in CONTACTS]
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
        """Joint torques (nu,) in N m of an action; ValueError for a non-finite one (MuJoCo would
        silently zero it and log a warning)."""
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (self.model.nu,) or not np.all(np.isfinite(action)):
            raise ValueError(f"action must be {self.model.nu} finite numbers, got {action.tolist()}")
        return action * self._torque_bound if self.normalize_actions else action

    def _initialize_simulation(self):
        import mujoco

        model = load_model(self.arms)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    # named read-outs
    @property
    def hip_height(self) -> float:
        """Height of the hip (torso frame) above the floor, m."""
        return float(self.physics.hip_height(self.data.qpos))

    @property
    def torso_pitch(self) -> float:
        """root_pitch, rad (positive: leaning forward)."""
        return float(self.physics.torso_pitch(self.data.qpos))

    @property
    def x_position(self) -> float:
        """root_x, m."""
        return float(self.physics.joint(self.data.qpos, "root_x"))

    def _positions(self) -> np.ndarray:
        """qpos without root_x (the observation is invariant to the walked distance)."""
        return np.delete(self.data.qpos, self.physics.qpos_index("root_x"))

    @property
    def com_velocity(self) -> float:
        """Forward velocity of the centre of mass, m/s."""
        return float(self.data.subtree_linvel[self._torso][0])

    def contact_flags(self) -> np.ndarray:
        """(4,) 1.0 where heel_1, toe_1, heel_2, toe_2 touch the floor."""
        flags = np.zeros(len(CONTACTS))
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
        parts = [self._positions(), self.data.qvel.flat, self.contact_flags()]
        if self.reference is not None:
            phase = 2 * np.pi * self.data.time / (2 * self.gait.step_time)
            parts.append(np.array([np.sin(phase), np.cos(phase)]))
        obs = np.concatenate(parts).astype(np.float64)
        return np.clip(obs, self.observation_space.low, self.observation_space.high)

    def step(self, action):
        self.do_simulation(self.torque(action), self.frame_skip)
        velocity = self.com_velocity
        terms = {
            "reward_speed": self.speed_reward_weight * float(np.exp(-(((velocity - self.target_speed) / SPEED_REWARD_WIDTH) ** 2))),
            "reward_ctrl": -self.ctrl_cost_weight * float(np.sum(self.data.actuator_force**2)),
            "reward_healthy": self.healthy_reward_value if self.is_healthy else 0.0,
            "reward_tracking": 0.0,
        }
        if self.reference is not None and self.tracking_reward_weight > 0:
            ref = self.reference.sample(np.array([self.data.time]))
            joints = self.physics.joints
            err = self.data.qpos[joints] - ref.qpos[0, joints]
            terms["reward_tracking"] = self.tracking_reward_weight * float(np.exp(-np.sum(err**2) / TRACKING_REWARD_WIDTH))
        reward = terms["reward_speed"] + terms["reward_ctrl"] + terms["reward_healthy"] + terms["reward_tracking"]
        terminated = not self.is_healthy
        info = {**terms, "x_position": self.x_position, "com_velocity": velocity,
                "hip_height": self.hip_height, "torso_pitch": self.torso_pitch, "time": float(self.data.time)}
        if self.render_mode == "human":
            self.render()
        truncated = self.data.time >= self.episode_duration - 0.5 * self.dt
        return self._get_obs(), reward, terminated, truncated, info

    def reset_model(self) -> np.ndarray:
        scale = self.reset_noise_scale
        if self.gait is not None:
            qpos, qvel = self.gait.qpos[0].copy(), self.gait.qvel[0].copy()
        else:
            qpos, qvel = self.init_qpos.copy(), self.init_qvel.copy()
        qpos = qpos + self.np_random.uniform(-scale, scale, size=self.model.nq)
        qpos[self.physics.qpos_index("root_z")] += scale  # the noise never pushes a foot into the floor
        qvel = qvel + self.np_random.uniform(-scale, scale, size=self.model.nv)
        self.set_state(qpos, qvel)
        return self._get_obs()

    def _get_reset_info(self):
        return {"x_position": self.x_position, "hip_height": self.hip_height}


#: The env's id. Importing this module registers it (gymnasium >= 1.0 loads no plugin entry points), so
#: ``gymnasium.make("armswing_mj.walk.env:armswing_mj/ArmSwingWalker-v0")`` works without an import; the
#: package itself does not import gymnasium (the optimiser's workers never need it).
ENV_ID = "armswing_mj/ArmSwingWalker-v0"
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point=ArmSwingWalkerEnv)
