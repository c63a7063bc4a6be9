"""Gymnasium environment of the planar biped, for control and RL on arm swing: the ids
``armswing_mj/ArmSwingWalker-v1`` (RL), ``armswing_mj/ArmSwingWalkerResidual-v1`` (RL on the reference
controller) and ``armswing_mj/ArmSwingWalkerControl-v1`` (control at 1 ms), registered on import."""

from __future__ import annotations

from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import utils
from gymnasium.envs.mujoco import MujocoEnv

from armswing_mj.robot.model import build_spec, load_model, model_path
from armswing_mj.robot.params import check_number
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.control import PhaseClock, ReferenceController
from armswing_mj.walk.env_actions import Actions
from armswing_mj.walk.env_ids import CONTROL_ENV_ID, ENV_ID, REFERENCE_GAIT, RESIDUAL_ENV_ID  # registers them
from armswing_mj.walk.env_observation import Observation
from armswing_mj.walk.env_options import MAX_PUSH_IMPULSE, RENDER_MODES, EnvOptions, reset_phase
from armswing_mj.walk.env_period import PolicyPeriods, policy_loop
from armswing_mj.walk.env_pushes import draw_pushes, push_force
from armswing_mj.walk.env_reward import RewardWeights, reward_terms
from armswing_mj.walk.push import torso_wrench
from armswing_mj.walk.reference import Reference

#: Frames per second of the env's renders at most.
MAX_RENDER_FPS = 60

__all__ = ["CONTROL_ENV_ID", "ENV_ID", "REFERENCE_GAIT", "RESIDUAL_ENV_ID", "ArmSwingWalkerEnv"]


class ArmSwingWalkerEnv(MujocoEnv, utils.EzPickle):
    """The 9-link planar biped of Kaddar et al. (2015) walking on a floor, torque controlled.

    The physics is the MJCF's (``models/biped2d.xml``: 0.5 ms steps, stiff heel and toe
    contacts; ``timestep=0.001`` for the RL ids' 1 ms); this class holds only the task. Its defaults are the
    control id's; the RL ids set a 10 ms policy period on 1 ms steps and 1,000-step episodes (docs/env.md). Options and ``info`` keys are named as in
    gymnasium's MuJoCo walkers (Walker2d-v5) where they mean the same; where the meaning differs
    the name says ours (``speed_reward_weight``, ``reward_speed``: see Rewards).

    With a reference gait (``reference_gait``: a gait file of ``armswing optimize`` or a
    :class:`~armswing_mj.robot.gaitfile.Gait`) the env reads the arm mode, the shoulder stiffness
    and the target speed from the gait, starts episodes on the gait's state (at the stride phase
    ``reset(options={"phase": p})`` asks), keeps a reference clock (below) and owns a
    :class:`~armswing_mj.walk.control.ReferenceController` (:meth:`reference_torque`; the
    ``residual`` action mode adds the action to it).

    ## Reference time
    The reference of a gait covers step k in [k T, (k + 1) T), legs relabelled in odd steps
    (:class:`~armswing_mj.walk.reference.Reference`); the stride is two steps, 2 T. The env's
    reference time is a :class:`~armswing_mj.walk.control.PhaseClock` advanced every 1 ms with the
    contacts (``contact_flags()``): it jumps to single support at the toe impact, to the next step at the
    heel landing, and waits at a step's end for a late landing, as the clock of a ReferenceController
    driven by ``contact_flags()``. It starts at ``p 2 T`` on ``reset(options={"phase": p})`` (0 by
    default); ``info["reference_time"]``.

    ## Control period
    ``frame_skip`` 2 by default: a 1 ms control period (the RL ids: 10 steps of 1 ms, 10 ms); the policy
    acts once every ``frame_skip`` physics steps. Inside a step the reference controller (residual mode),
    the reference clock and the pushes run at 1 ms (one physics step where 1 ms is not a whole number of
    them), whatever the policy's period: the stance ankle holds the whole body as an inverted pendulum
    and needs a servo stiffer than m g l (800 N m/rad), which rings when held over 2.5 ms or more (a
    reference controller run at the policy's period falls within 4 steps), while at 1 ms it walks every
    committed gait for 20 steps (tests/test_env.py), and the zero residual walks at any ``frame_skip``.

    ## Action space
    ``Box(-1, 1, (nu,), float32)`` by default: the action is the joint torque divided by the
    actuator's ``ctrlrange`` bound (150 N m legs, 60 N m shoulders). With
    ``normalize_actions=False`` it is the torque in N m, ``Box(-bound, bound)``. The torque is
    clipped to ``ctrlrange`` (MuJoCo would clamp it too); a non-finite action raises ValueError
    (MuJoCo would zero it silently). :meth:`action_from_torque` turns torques in N m (a
    ReferenceController's output) into the action of either mode.

    | mode    | actions (in order)                                                   |
    |---------|----------------------------------------------------------------------|
    | bound   | hip_1, knee_1, ankle_1, hip_2, knee_2, ankle_2                       |
    | passive | same as bound (the shoulders swing freely, optional spring)          |
    | active  | same, then shoulder_1, shoulder_2                                    |

    With ``residual=True`` (needs a reference gait) the action commands ``residual_scale`` (default
    0.1) of the bound (``Box(-1, 1)`` normalised, else ``Box(-scale bound, scale bound)`` N m), added to
    the reference controller's torque (:meth:`reference_torque`, recomputed every 1 ms inside the step)
    and the sum clipped to ``ctrlrange``: the zero action walks the gait, and a policy's exploration
    starts as a perturbation of it, not a replacement.

    ## Observation space
    ``Box(low, high, (n,), float64)``, each entry clipped to its bounds: 10 m or rad for
    positions and angles, 50 m/s or rad/s for rates (a walking biped stays far inside;
    finite bounds keep the space checkable), [0, 1] for flags and [-1, 1] for phases. In order
    (``observation_structure`` holds the sizes by name):

    | entries                           | what                                             | unit       |
    |-----------------------------------|--------------------------------------------------|------------|
    | 1 (root_x observed, see below)    | root_x                                           | m          |
    | nq - 1                            | qpos without root_x: root_z, root_pitch, joints  | m, rad     |
    | nv                                | qvel: root_x, root_z, root_pitch rates, joints   | m/s, rad/s |
    | 4                                 | contact flags of heel_1, toe_1, heel_2, toe_2    | 0 or 1     |
    | 2 (with a reference)              | sin, cos of 2 pi t_ref / (2 T), the stride phase | 1          |
    | nj (``reference_in_observation``) | q_ref: the reference's joint angles at t_ref     | rad        |
    | nj (``reference_in_observation``) | qd_ref: the reference's joint rates at t_ref     | rad/s      |

    The contact flags are MuJoCo's contacts; reset's are the feet within 10 um of the floor (a reset
    places them within 1 um, and MuJoCo lists a contact only once a step has pressed it in).

    root_x is observed with ``exclude_current_positions_from_observation=False`` (excluded by
    default: the task is the same wherever the biped is), bounded by 10 m + 50 m/s x
    ``episode_duration`` (the distance at the rate bound).

    joints: hip_1, knee_1, ankle_1, hip_2, knee_2, ankle_2, then shoulder_1, shoulder_2 for active
    and passive arms (nj = 8; 6 bound); q_ref, qd_ref in the env's labels (the reference's legs
    swapped in odd steps). n = 25 (active), 21 (bound) or 25 (passive) by default, plus 2 with a
    reference gait, plus 2 nj with ``reference_in_observation``, plus 1 with root_x.

    ## Rewards
    ``reward = speed + ctrl + survive + tracking``, each term in ``info`` as ``reward_*``:

    - ``reward_speed``: ``speed_reward_weight * exp(-((v - V) / 0.2)^2)``, v the forward velocity
      of the centre of mass (m/s), V ``target_speed``: a bell around the target speed, not
      Walker2d's ``forward_reward_weight * x_velocity``, which grows with any speed (hence the
      name; faster than V earns less here).
    - ``reward_ctrl``: ``-ctrl_cost_weight * sum((tau / bound)^2)``, tau the applied torques (the
      mean over the step's 1 ms periods), each over its actuator's bound, whatever the action mode: at
      most ``ctrl_cost_weight * nu`` (0.8 with active arms at the default 0.1), below
      ``healthy_reward`` (1), so that a healthy step always earns more than the 0 of having fallen.
      ``info["torque_squared"]`` is the step's mean tau^T tau, N^2 m^2 (the paper's sthenic integrand).
    - ``reward_survive``: ``healthy_reward`` while healthy (see Episode end), else 0.
    - ``reward_tracking`` (with a reference and ``tracking_reward_weight`` > 0, else 0):
      ``tracking_reward_weight * exp(-|q - q_ref(t_ref)|^2 / 0.1)`` over the joints (rad).

    ``info`` also holds ``x_position`` (root_x, m), ``z_distance_from_origin`` (root_z minus the
    model's, m), ``x_velocity`` (root_x's displacement over the step / dt, m/s),
    ``com_velocity`` (v, m/s), ``hip_height`` (m), ``torso_pitch`` (rad), ``time`` (simulated
    time since reset, s) and, with a reference, ``reference_time`` (t_ref, s). v and the contact
    flags are MuJoCo's at the start of the step's last physics substep (0.5 ms before its end).

    ## Starting state
    The reference gait's state at the reference time ``p 2 T`` of ``reset(options={"phase": p})``,
    p in [0, 1), 0 by default (the gait's initial state; p >= 0.5: the second step, legs
    swapped, root_x shifted by a step length): qpos and qvel as the reference gives them, so the
    feet the reference has on the floor stand on it (in double support the front heel and the rear
    toe, in single support the stance foot: their contact sites within 1 um of z = 0; a turning
    foot's sphere dips r (1 - cos) <= 0.8 mm into the floor, about as deep as the contacts sink
    while walking, 0.9 mm at most with gaits/active_1.0.npz). Without a reference gait: standing
    straight with both feet flat. Then uniform noise of ``reset_noise_scale`` on every qpos and
    qvel entry (m, rad, m/s, rad/s), the base lifted by the same amount so that no foot starts
    deeper in the floor.

    ## Episode end
    Unhealthy when the state is not finite, the hip height leaves ``healthy_z_range`` (m) or
    root_pitch leaves ``healthy_angle_range`` (rad, open intervals); terminated then if
    ``terminate_when_unhealthy``. A step in which MuJoCo gave up on the simulation (a bad-QACC,
    bad-QPOS, bad-QVEL or bad-CTRL warning: MuJoCo then resets the state to ``qpos0`` and the time to
    0) is terminated whatever ``terminate_when_unhealthy`` says, unhealthy (no survive reward) until
    the next reset, with ``info["unstable"]`` naming the warning; the time it reports runs on, never
    back. Truncated when the simulated time since reset reaches
    ``episode_duration`` (s, default 20: a duration, so the episode is as long at every
    ``frame_skip``; no TimeLimit wrapper is registered).

    ## Rendering
    ``render_mode`` ``"human"`` (a window: needs a display), ``"rgb_array"``, ``"depth_array"``,
    ``"rgbd_tuple"`` (off-screen, EGL without a display), through gymnasium's MujocoEnv, from the camera
    ``camera_name`` (``"side"`` follows the centre of mass). ``render_fps`` is 1 / dt capped at 60: above
    60 Hz a video of every step plays slower than real time by the ratio (16.7 x at 1 kHz).

    ## Arguments
    :class:`~armswing_mj.walk.env_options.EnvOptions` tables each with its default, unit and meaning.

    ## Pushes
    With ``push_impulse=(low, high)``, one push in each ``push_interval`` s of the episode, at a
    uniformly random time of the interval (its last 50 ms left out), of a uniformly random impulse
    in [low, high] N s, forward or backward with equal chance: the horizontal force impulse / 50 ms
    on the torso at the height of the whole body's centre of mass for 50 ms, as
    :mod:`armswing_mj.walk.push` pushes in the push study. The schedule is drawn at reset from the
    env's seeded ``np_random`` (the same seed, the same pushes: ``env.unwrapped.push_schedule``);
    ``info["push_force"]`` is the force of the step, N.

    Bad values raise ValueError saying what was expected and what came.
    """

    metadata: ClassVar[dict] = {"render_modes": RENDER_MODES}

    def __init__(self, **options: Any):
        """``options``: the keyword options of the table above (:class:`~armswing_mj.walk.env_options.EnvOptions`
        declares each with its default and validates it)."""
        utils.EzPickle.__init__(self, **options)
        options = EnvOptions.of(options)
        self.options, self.gait = options, options.gait
        for name in EnvOptions.ATTRIBUTES:
            setattr(self, name, getattr(options, name))
        self.arm_mode, self.shoulder_stiffness = self.arms.mode, self.arms.stiffness
        self.reward_weights = RewardWeights(
            speed=options.speed_reward_weight,
            ctrl=options.ctrl_cost_weight,
            healthy=options.healthy_reward,
            tracking=options.tracking_reward_weight,
            target_speed=options.target_speed,
        )
        self.push_schedule = np.zeros((0, 3))
        self._unstable = ""  # MuJoCo's warnings of an unstable step, until the next reset
        MujocoEnv.__init__(
            self,
            str(self.xml_file),
            int(options.frame_skip),
            observation_space=None,
            render_mode=options.render_mode,
            width=int(options.width),
            height=int(options.height),
            camera_name=options.camera_name,
        )
        self.metadata = {"render_modes": RENDER_MODES, "render_fps": min(MAX_RENDER_FPS, int(np.round(1.0 / self.dt)))}
        m = self.model
        self.physics = Physics(m)
        self.reference = None
        self.controller = None
        if self.gait is not None:
            self.physics.check_gait(self.gait)
            self.reference = Reference(self.gait)
            self.controller = ReferenceController(self.gait, torque_limit=self.torque_bound)
        self.clock = PhaseClock(self.gait) if self.gait is not None else None
        self.loop = policy_loop(m, self.data, self.physics, self.clock, self.frame_skip)
        reference, periods = self.reference_torque if self.residual else None, self.frame_skip // self.loop.frame_skip
        self.periods = PolicyPeriods(self.loop, self.actions, periods, reference=reference, push=self._push)
        self._start_phase = 0.0
        self._root_x, self._root_z = self.physics.qpos_index("root_x"), self.physics.qpos_index("root_z")
        self._joints = self.physics.joints
        self._torso = m.body("torso").id
        self.observe = Observation(
            m,
            self.physics,
            exclude_root_x=self.exclude_current_positions_from_observation,
            with_phase=self.reference is not None,
            reference_in_observation=self.reference_in_observation,
            episode_duration=self.episode_duration,
        )
        self.observation_space, self.observation_structure = self.observe.space, self.observe.structure

    def _initialize_simulation(self):
        if self.xml_file == model_path().resolve():
            model = load_model(self.arms)
        else:
            model = build_spec(self.arms, xml_path=self.xml_file).compile()
        if self.timestep is not None:
            model.opt.timestep = self.timestep
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _set_action_space(self):
        scale = self.residual_scale if self.residual else 1.0
        self.actions = Actions(self.model.actuator_ctrlrange, normalize=self.normalize_actions, scale=scale)
        self.action_space = self.actions.space
        return self.action_space

    # actions
    @property
    def torque_bound(self) -> np.ndarray:
        """(nu,) |torque| bound of each actuator, N m: the MJCF's ``ctrlrange``."""
        return self.actions.bound.copy()

    def torque(self, action) -> np.ndarray:
        """The torques (nu,) in N m an action commands (in residual mode: on top of the reference
        controller's), before the clip to ``ctrlrange``; ValueError for a non-finite action (MuJoCo
        would silently zero it and log a warning)."""
        return self.actions.torque(action)

    def action_from_torque(self, tau) -> np.ndarray:
        """The action (nu,) that commands the torques ``tau`` (nu,) in N m: tau / bound with
        normalised actions, tau itself with ``normalize_actions=False`` (in residual mode the
        torque added to the reference controller's). Torques beyond ``ctrlrange`` give actions
        beyond the action space; ``step()`` clips their torque."""
        return self.actions.action(tau)

    def reference_torque(self) -> np.ndarray:
        """The reference controller's torques (nu,) in N m at the present state and reference time:
        the gait's feedforward plus the PD on its reference, clipped to ``ctrlrange``."""
        if self.controller is None:
            raise ValueError(
                "reference_torque() needs a reference gait: expected an env made with "
                "reference_gait=PATH or a Gait, got reference_gait=None"
            )
        return self.controller(self.clock.time, self.data.qpos, self.data.qvel)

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
        return float(self.data.qpos[self._root_x])

    @property
    def z_distance_from_origin(self) -> float:
        """root_z minus the model's (standing straight), m."""
        return float(self.data.qpos[self._root_z] - self.init_qpos[self._root_z])

    @property
    def com_velocity(self) -> float:
        """Forward velocity of the centre of mass, m/s (``mj_subtreeVel``: MuJoCo fills
        ``subtree_linvel`` only on request)."""
        mujoco.mj_subtreeVel(self.model, self.data)
        return float(self.data.subtree_linvel[self._torso][0])

    @property
    def target_speed(self) -> float:
        """V, m/s: the centre of the speed reward's bell (the gait's speed unless given)."""
        return self.reward_weights.target_speed

    @property
    def reference_time(self) -> float | None:
        """t_ref, s: the time of the reference clock (None without a reference gait)."""
        return self.clock.time if self.clock is not None else None

    def contact_flags(self) -> np.ndarray:
        """(4,) 1.0 where heel_1, toe_1, heel_2, toe_2 touch the floor."""
        return self.physics.touching(self.data)

    @property
    def is_healthy(self) -> bool:
        """A finite state, the hip height inside ``healthy_z_range`` and the torso pitch inside
        ``healthy_angle_range``."""
        d = self.data
        if self._unstable or not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            return False
        (z_low, z_high), (a_low, a_high) = self.healthy_z_range, self.healthy_angle_range
        return bool(z_low < self.hip_height < z_high and a_low < self.torso_pitch < a_high)

    @property
    def healthy_reward(self) -> float:
        """``healthy_reward`` (the option) while healthy, else 0."""
        return self.reward_weights.healthy if self.is_healthy else 0.0

    def _reference_sample(self):
        return self.reference.sample(np.array([self.clock.time]))

    def _get_obs(self, flags: np.ndarray | None = None, ref=None) -> np.ndarray:
        phase = None if self.reference is None else np.pi * self.clock.time / self.gait.step_time  # 2 pi t / (2 T)
        if self.reference_in_observation and ref is None:
            ref = self._reference_sample()
        return self.observe(self.data, self.contact_flags() if flags is None else flags, phase, ref)

    def step(self, action):
        """One policy period (``frame_skip`` physics steps) of ``action``: the action's torque held, and in
        residual mode added to the reference controller's, which runs at its own period inside (1 ms, or
        one physics step where ``frame_skip`` is not a whole number of 1 ms), as do the reference clock and the pushes."""
        x_before = self.x_position
        period = self.periods.run(self.torque(action))
        if period.unstable:
            self._unstable = period.unstable
        mujoco.mj_rnePostConstraint(self.model, self.data)  # as MujocoEnv.do_simulation: cfrc_ext for the user
        x_after = self.x_position
        flags = self.contact_flags()
        ref = None
        if self.reference is not None and (self.reference_in_observation or self.reward_weights.tracking > 0):
            ref = self._reference_sample()
        velocity = self.com_velocity
        healthy = self.is_healthy
        error = None if ref is None else self.data.qpos[self._joints] - ref.qpos[0, self._joints]
        terms = reward_terms(
            self.reward_weights, velocity=velocity, effort=period.effort, healthy=healthy, tracking_error=error
        )
        reward = terms["reward_speed"] + terms["reward_ctrl"] + terms["reward_survive"] + terms["reward_tracking"]
        terminated = (not healthy) and self.terminate_when_unhealthy
        info = {
            "x_position": x_after,
            "z_distance_from_origin": self.z_distance_from_origin,
            "x_velocity": (x_after - x_before) / self.dt,
            **terms,
            "torque_squared": period.torque_squared,
            "com_velocity": velocity,
            "push_force": period.force,
            **self._state_info(),
        }
        if self.render_mode == "human":
            self.render()
        if self._unstable:
            terminated = True
            info["unstable"] = f"MuJoCo's {self._unstable} warning: the simulation was reset, the episode ends"
        truncated = bool(self.data.time >= self.episode_duration - 0.5 * self.dt)
        return self._get_obs(flags, ref), reward, terminated, truncated, info

    def _state_info(self) -> dict[str, float]:
        info = {"hip_height": self.hip_height, "torso_pitch": self.torso_pitch, "time": float(self.data.time)}
        if self.clock is not None:
            info["reference_time"] = self.clock.time
        return info

    # reset
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset, seeded as gymnasium's envs; ``options={"phase": p}`` (with a reference gait) starts
        on the reference's state at p in [0, 1) of its stride (two steps, 2 T)."""
        self._start_phase = reset_phase(options, has_reference=self.reference is not None)
        return super().reset(seed=seed, options=options)

    def reset_model(self) -> np.ndarray:
        scale = self.reset_noise_scale
        if self.reference is not None:
            t0 = 2.0 * self.gait.step_time * self._start_phase
            start = self.reference.sample(np.array([t0]))
            qpos, qvel = start.qpos[0].copy(), start.qvel[0].copy()
            self.clock = self.loop.clock = PhaseClock(self.gait)
            self.clock.step = int(start.step[0])
            self.clock.local = max(0.0, t0 - self.clock.step * self.gait.step_time)
            self.controller.reset()
        else:
            qpos, qvel = self.init_qpos.copy(), self.init_qvel.copy()
        qpos = qpos + self.np_random.uniform(-scale, scale, size=self.model.nq)
        qpos[self._root_z] += scale  # the noise never pushes a foot deeper into the floor
        qvel = qvel + self.np_random.uniform(-scale, scale, size=self.model.nv)
        self.set_state(qpos, qvel)
        self._unstable = ""
        self.periods.clock_last = float(self.data.time)
        self.push_schedule = draw_pushes(
            self.np_random, duration=self.episode_duration, interval=self.push_interval, impulse=self.push_impulse
        )
        self.periods.pushes = len(self.push_schedule) > 0
        return self._get_obs(self.physics.on_floor(self.data))  # the feet the state stands on, none pressed in yet

    def schedule_push(self, impulse: float, *, start: float | None = None) -> None:
        """Add a push of ``impulse`` N s (positive: forward) to the episode's schedule, starting at simulated
        time ``start`` s (None: now), as the Pushes section's (50 ms on the torso); until the next reset."""
        value = check_number(impulse, name="impulse", unit="N s", minimum=-MAX_PUSH_IMPULSE)
        if value > MAX_PUSH_IMPULSE:
            raise ValueError(f"impulse must be at most {MAX_PUSH_IMPULSE:g} N s; got {impulse!r}")
        at = float(self.data.time) if start is None else check_number(start, name="start", unit="s")
        row = np.array([[at, abs(value), 1.0 if value >= 0 else -1.0]])
        self.push_schedule = np.vstack([self.push_schedule, row])
        self.periods.pushes = True

    def _push(self, t: float) -> float:
        """Set the torso's xfrc_applied for the push acting at time ``t`` (zero if none); its force, N."""
        force = push_force(self.push_schedule, t)
        self.data.xfrc_applied[self._torso] = torso_wrench(self.data, self._torso, force) if force else 0.0
        return force

    def _get_reset_info(self):
        return {
            "x_position": self.x_position,
            "z_distance_from_origin": self.z_distance_from_origin,
            **self._state_info(),
        }
