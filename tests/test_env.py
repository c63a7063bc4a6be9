"""The gymnasium environment armswing_mj/ArmSwingWalker-v0."""

import pathlib
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.walk.control import ReferenceController
from armswing_mj.walk.env import ENV_ID

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"
CASES = [("active", None), ("active", "active_1.0"), ("bound", None), ("bound", "bound_1.0"), ("passive", None),
         ("passive", "passive_1.0")]


def make(mode, gait=None, **kwargs):
    ref = str(GAITS / f"{gait}.npz") if gait else None
    return gymnasium.make(ENV_ID, arm_mode=mode, reference_gait=ref, **kwargs)


@pytest.mark.parametrize("mode, obs, act", [("active", 25, 8), ("bound", 21, 6), ("passive", 25, 6)])
def test_spaces_follow_the_model(mode, obs, act):
    env = make(mode)
    assert env.observation_space.shape == (obs,) and env.observation_space.dtype == np.float64
    assert env.action_space.shape == (act,)
    model = env.unwrapped.model
    assert np.array_equal(env.action_space.high, model.actuator_ctrlrange[:, 1].astype(np.float32))
    assert make(mode, normalize_actions=True).action_space.high.max() == 1.0
    assert make("active", "active_1.0").observation_space.shape == (27,)  # + stride phase


@pytest.mark.parametrize("mode, gait", CASES)
def test_check_env_without_warnings(mode, gait):
    env = make(mode, gait, normalize_actions=True, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_torque_actions_draw_only_the_normalisation_advice():
    env = make("active", render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 1 and "symmetric and normalized" in messages[0]


def test_registration_by_module_prefix_without_import():
    code = ("import gymnasium; env = gymnasium.make('armswing_mj.walk.env:armswing_mj/ArmSwingWalker-v0', arm_mode='bound'); "
            "print(env.action_space.shape)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(6,)"


def test_seeded_runs_are_identical():
    runs = []
    for _ in range(2):
        env = make("active", "active_1.0")
        obs, _ = env.reset(seed=123)
        actions = np.random.default_rng(7).uniform(-20, 20, size=(50, 8))
        trace = [obs]
        for a in actions:
            obs, reward, *_ = env.step(a)
            trace += [obs, np.array([reward])]
        runs.append(np.concatenate(trace))
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("mode", ["active", "passive"])
def test_reward_is_the_sum_of_its_terms_over_a_random_rollout(mode):
    env = make(mode, None if mode == "passive" else "active_1.0", tracking_reward_weight=0.5)
    env.reset(seed=0)
    env.action_space.seed(0)
    resets = 0
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs.dtype == np.float64 and obs.shape == env.observation_space.shape
        assert np.all(np.isfinite(obs)) and obs in env.observation_space
        assert reward == info["reward_speed"] + info["reward_ctrl"] + info["reward_healthy"] + info["reward_tracking"]
        if terminated or truncated:
            env.reset()
            resets += 1
    assert resets >= 1  # random torques do fall, and termination catches it


@pytest.mark.parametrize("gait", sorted(p.stem for p in GAITS.glob("[!.]*.npz")))
def test_reference_controller_walks_twenty_steps_at_the_defaults(gait):
    """Every committed gait walks 20 steps in the env at its registered defaults under the gait's
    feedforward torques plus the replay's PD, its reference clock synchronised with the contacts."""
    g = load_gait(GAITS / f"{gait}.npz")
    env = gymnasium.make(ENV_ID, arm_mode=g.mode, shoulder_stiffness=g.stiffness, reference_gait=g)
    env.reset(seed=1)
    u = env.unwrapped
    control = ReferenceController(g, torque_limit=u.action_space.high.astype(float))
    x0 = u.data.qpos[0]
    while control.clock.step < 20:
        *_, terminated, truncated, _ = env.step(control(u.data.time, u.data.qpos, u.data.qvel, u.contact_flags()))
        assert not terminated, f"fell at t = {u.data.time:.3f} s, step {control.clock.step}"
        assert not truncated
    assert u.data.qpos[0] - x0 == pytest.approx(20 * g.step_length, rel=0.15)


def test_episodes_end_at_a_simulated_duration_and_render_at_most_60_fps():
    for frame_skip in (1, 2, 10):
        env = make("bound", frame_skip=frame_skip, episode_duration=0.05)
        env.reset(seed=0)
        assert env.unwrapped.metadata["render_fps"] <= 60
        steps, truncated = 0, False
        while not truncated:
            *_, truncated, _ = env.step(np.zeros(env.action_space.shape))
            steps += 1
        assert steps * env.unwrapped.dt == pytest.approx(0.05)
    with pytest.raises(ValueError, match="episode_duration"):
        make("bound", episode_duration=0)


def test_rgb_and_depth_frames_show_the_biped():
    rgb = make("active", render_mode="rgb_array", width=320, height=240)
    rgb.reset(seed=0)
    image = rgb.render()
    assert image.shape == (240, 320, 3) and image.std() > 20
    # the biped (grey torso, coloured limbs) stands in the middle column, not sky-blue
    centre = image[40:200, 140:180].reshape(-1, 3).astype(float)
    assert np.any(np.abs(centre[:, 2] - centre[:, 0]) < 20)
    depth = make("active", render_mode="depth_array", width=320, height=240)
    depth.reset(seed=0)
    d = depth.render()
    assert d.shape == (240, 320) and np.ptp(d) > 0


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs(mode):
    envs = gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, arm_mode="bound")
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 21)
    obs, reward, *_ = envs.step(np.zeros((2, 6), np.float32))
    assert obs.shape == (2, 21) and reward.shape == (2,)
    envs.close()


@pytest.mark.parametrize("kwargs, message", [
    ({"arm_mode": "wings"}, "arm mode must be one of"),
    ({"arm_mode": "active", "target_speed": -1.0}, "target_speed must be a finite number >= 0"),
    ({"arm_mode": "active", "frame_skip": 0}, "frame_skip must be a positive integer"),
    ({"arm_mode": "bound", "reference_gait": str(GAITS / "active_1.0.npz")}, "reference gait is for active arms"),
])
def test_bad_options(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gymnasium.make(ENV_ID, **kwargs)
