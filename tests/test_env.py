"""The gymnasium environment: ArmSwingWalkerEnv and its registered ids (ArmSwingWalker-v1, -Residual-v1, -Control-v1)."""

import pathlib
import subprocess
import sys
import warnings

import gymnasium
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.model import model_path
from armswing_mj.robot.phases import CONTACTS
from armswing_mj.walk.control import ReferenceController, step_labels
from armswing_mj.walk.env import CONTROL_ENV_ID, ENV_ID, REFERENCE_GAIT, RESIDUAL_ENV_ID
from armswing_mj.walk.reference import Reference

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"
COMMITTED = sorted(p.stem for p in GAITS.glob("[!.]*.npz"))
MODES = ("active", "bound", "passive")
#: Registered defaults: each mode without a reference, each mode's 1 m/s gait (and the spring) with one.
DEFAULTS = [{"arm_mode": m} for m in MODES] + [
    {"reference_gait": str(GAITS / f"{g}.npz")} for g in ("active_1.0", "bound_1.0", "passive_1.0", "passive_1.0_k250")
]


def gait_path(name):
    return str(GAITS / f"{name}.npz")


def make(mode=None, gait=None, **kwargs):
    if mode is not None:
        kwargs["arm_mode"] = mode
    if gait is not None:
        kwargs["reference_gait"] = gait_path(gait)
    return gymnasium.make(CONTROL_ENV_ID, **kwargs)


@pytest.mark.parametrize("mode, obs, act, joints", [("active", 25, 8, 8), ("bound", 21, 6, 6), ("passive", 25, 6, 8)])
def test_spaces_follow_the_model(mode, obs, act, joints):
    env = make(mode)
    assert env.observation_space.shape == (obs,) and env.observation_space.dtype == np.float64
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (act,), np.float32)  # normalised by default
    bound = env.unwrapped.model.actuator_ctrlrange[:, 1]
    assert np.array_equal(env.unwrapped.torque_bound, bound)
    torque_mode = make(mode, normalize_actions=False)
    assert np.array_equal(torque_mode.action_space.high, bound.astype(np.float32))
    assert np.array_equal(torque_mode.action_space.low, -bound.astype(np.float32))
    assert make(mode, exclude_current_positions_from_observation=False).observation_space.shape == (obs + 1,)
    gait = f"{mode}_1.0"
    assert make(gait=gait).observation_space.shape == (obs + 2,)  # + stride phase
    full = make(gait=gait, reference_in_observation=True, exclude_current_positions_from_observation=False)
    assert full.observation_space.shape == (obs + 1 + 2 + 2 * joints,)
    structure = full.unwrapped.observation_structure
    n = (obs - 3) // 2  # nq = nv: obs = (nq - 1) + nv + 4 contact flags
    assert structure == {
        "skipped_qpos": 0,
        "qpos": n,
        "qvel": n,
        "contact": 4,
        "phase": 2,
        "q_ref": joints,
        "qd_ref": joints,
    }
    assert sum(v for k, v in structure.items() if k != "skipped_qpos") == full.observation_space.shape[0]


CHECKED = [(CONTROL_ENV_ID, k) for k in DEFAULTS] + [(ENV_ID, {}), (RESIDUAL_ENV_ID, {})]


@pytest.mark.parametrize(
    "env_id, kwargs",
    CHECKED,
    ids=[pathlib.Path(str(next(iter(k.values())))).stem if k else i.split("/")[1] for i, k in CHECKED],
)
def test_gymnasium_and_sb3_checkers_pass_without_warnings_at_the_registered_defaults(env_id, kwargs):
    env = gymnasium.make(env_id, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the render check makes the env in every declared mode, "human" too, which needs a display:
        # the off-screen modes are checked in test_off_screen_render_modes_pass_the_render_checker
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env)


@pytest.mark.parametrize("gait", ["active_1.0", "passive_1.0"])
def test_checkers_pass_in_residual_mode_with_the_reference_observed(gait):
    env = make(
        gait=gait,
        residual=True,
        reference_in_observation=True,
        exclude_current_positions_from_observation=False,
        tracking_reward_weight=0.5,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env)


def test_torque_actions_draw_only_the_normalisation_advice():
    env = make("active", normalize_actions=False)
    for checker, unwrap in ((check_env, True), (sb3_check_env, False)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if unwrap:
                checker(env.unwrapped, skip_render_check=True)
            else:
                checker(env)
        messages = [str(w.message) for w in caught]
        assert len(messages) == 1 and "symmetric and normalized" in messages[0], messages


def test_registration_by_module_prefix_without_import():
    code = (
        "import gymnasium; env = gymnasium.make('armswing_mj.walk.env:armswing_mj/ArmSwingWalkerControl-v1', "
        "arm_mode='bound'); print(env.action_space.shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(6,)"


def test_seeded_runs_are_identical():
    runs = []
    for _ in range(2):
        env = make(gait="active_1.0", tracking_reward_weight=0.5)
        obs, _ = env.reset(seed=123, options={"phase": 0.3})
        actions = np.random.default_rng(7).uniform(-0.2, 0.2, size=(50, 8))
        trace = [obs]
        for a in actions:
            obs, reward, *_ = env.step(a)
            trace += [obs, np.array([reward])]
        runs.append(np.concatenate(trace))
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("mode", ["active", "passive"])
def test_reward_is_the_sum_of_its_terms_over_a_random_rollout(mode):
    env = make(mode) if mode == "passive" else make(gait="active_1.0", tracking_reward_weight=0.5)
    env.reset(seed=0)
    env.action_space.seed(0)
    resets = 0
    u = env.unwrapped
    for _ in range(1000):
        x_before = u.x_position
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs.dtype == np.float64 and obs.shape == env.observation_space.shape
        assert np.all(np.isfinite(obs)) and obs in env.observation_space
        assert reward == info["reward_speed"] + info["reward_ctrl"] + info["reward_survive"] + info["reward_tracking"]
        assert info["x_velocity"] * u.dt == pytest.approx(info["x_position"] - x_before, abs=1e-12)
        applied = u.data.actuator_force / u.torque_bound
        assert info["reward_ctrl"] == pytest.approx(-0.1 * np.sum(applied**2), rel=1e-12)
        assert info["torque_squared"] == pytest.approx(np.sum(u.data.actuator_force**2), rel=1e-12)
        assert info["reward_survive"] == (1.0 if u.is_healthy else 0.0)
        if terminated or truncated:
            env.reset()
            resets += 1
    assert resets >= 1  # random torques do fall, and termination catches it


def test_unhealthy_without_termination_earns_no_survival_reward():
    env = make("bound", terminate_when_unhealthy=False)
    env.reset(seed=0)
    env.action_space.seed(1)
    unhealthy = 0
    for _ in range(1500):
        *_, terminated, _, info = env.step(env.action_space.sample())
        assert not terminated
        if not env.unwrapped.is_healthy:
            unhealthy += 1
            assert info["reward_survive"] == 0.0
    assert unhealthy > 0


@pytest.mark.slow
@pytest.mark.parametrize("gait", COMMITTED)
def test_reference_controller_walks_twenty_steps_at_the_defaults(gait):
    """Every committed gait walks 20 steps in the env at its registered defaults (normalised actions,
    the arms read from the gait) under the gait's feedforward torques plus the replay's PD, its reference
    clock synchronised with the contacts; its torques in N m enter through ``action_from_torque``."""
    g = load_gait(GAITS / f"{gait}.npz")
    env = gymnasium.make(CONTROL_ENV_ID, reference_gait=g)
    env.reset(seed=1)
    u = env.unwrapped
    control = ReferenceController(g, torque_limit=u.torque_bound)
    x0 = u.data.qpos[0]
    while control.clock.step < 20:
        tau = control(u.data.time, u.data.qpos, u.data.qvel, u.contact_flags())
        *_, terminated, truncated, _ = env.step(u.action_from_torque(tau))
        assert not terminated, f"fell at t = {u.data.time:.3f} s, step {control.clock.step}"
        assert not truncated
    assert u.data.qpos[0] - x0 == pytest.approx(20 * g.step_length, rel=0.15)


@pytest.mark.parametrize("gait", ["active_1.0", "bound_1.2", "passive_1.0_k250"])
def test_residual_zero_action_applies_the_reference_controllers_torque(gait):
    """ctrl = clip(controller torque + action torque) at every step; the controller run outside the env,
    on the same states and contacts, gives the torque of the zero action exactly, and the biped walks."""
    g = load_gait(GAITS / f"{gait}.npz")
    env = gymnasium.make(CONTROL_ENV_ID, reference_gait=g, residual=True)
    env.reset(seed=2)
    u = env.unwrapped
    x0, bound = u.x_position, u.torque_bound
    control = ReferenceController(g, torque_limit=bound)
    rng = np.random.default_rng(0)
    while control.clock.step < 3:
        tau = control(u.data.time, u.data.qpos, u.data.qvel, u.contact_flags())
        assert np.array_equal(u.reference_torque(), tau)
        assert u.reference_time == control.clock.time
        residual = control.clock.step == 2 and rng.random() < 0.5  # a third step with some residual actions
        action = rng.uniform(-0.02, 0.02, size=u.model.nu) if residual else np.zeros(u.model.nu)
        *_, terminated, _, _ = env.step(action)
        expected = np.clip(tau + action * u.residual_scale * bound, -bound, bound)  # 0.1 of the bound
        assert np.allclose(u.data.ctrl, expected, rtol=0, atol=1e-12)
        assert not terminated
    assert u.x_position - x0 == pytest.approx(3 * g.step_length, rel=0.15)


@pytest.mark.parametrize("gait", ["active_1.0", "bound_0.8", "passive_1.0"])
@pytest.mark.parametrize("phase", [0.0, 0.1, 0.37, 0.5, 0.81, 0.999])
def test_phase_reset_starts_on_the_references_state(gait, phase):
    g = load_gait(GAITS / f"{gait}.npz")
    env = make(gait=gait, reset_noise_scale=0.0)
    obs, info = env.reset(seed=0, options={"phase": phase})
    u = env.unwrapped
    t = phase * 2 * g.step_time
    ref = Reference(g).sample(np.array([t]))
    assert np.array_equal(u.data.qpos, ref.qpos[0]) and np.array_equal(u.data.qvel, ref.qvel[0])
    assert info["reference_time"] == pytest.approx(t, abs=1e-12)
    assert obs[-2:] == pytest.approx([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], abs=1e-12)
    # on the floor as the reference says: in DS the front heel and the rear toe, in SS the stance foot
    step = int(ref.step[0])
    labels = step_labels(step)
    on = ("heel_1", "toe_2") if t - step * g.step_time < g.ds_time else ("heel_1", "toe_1")
    z = {name: u.data.site(name).xpos[2] for name in CONTACTS}
    assert all(abs(z[labels[k]]) < 1e-6 for k in on), z
    assert min(z.values()) > -1e-6
    assert (step == 1) == (phase >= 0.5)


@pytest.mark.parametrize("gait", ["active_1.0", "bound_1.2", "passive_1.0_k250"])
def test_the_second_step_of_the_stride_is_the_first_with_the_legs_swapped(gait):
    g = load_gait(GAITS / f"{gait}.npz")
    env = make(gait=gait, reset_noise_scale=0.0)
    u = env.unwrapped
    swap_q, root_x = u.physics.joint_swap, u.physics.qpos_index("root_x")
    for phase in (0.0, 0.2, 0.4, 0.499):
        env.reset(options={"phase": phase})
        qpos, qvel = u.data.qpos.copy(), u.data.qvel.copy()
        env.reset(options={"phase": phase + 0.5})
        shifted = qpos[swap_q]
        shifted[root_x] += g.step_length
        assert u.data.qpos == pytest.approx(shifted, abs=1e-9)
        assert u.data.qvel == pytest.approx(qvel[swap_q], abs=1e-9)


def test_phase_reset_walks_with_the_residual_controller():
    env = make(gait="active_1.0", residual=True)
    u = env.unwrapped
    for phase in (0.3, 0.8):
        env.reset(seed=4, options={"phase": phase})
        start = u.clock.step
        while u.clock.step < start + 2:
            *_, terminated, _, _ = env.step(np.zeros(8))
            assert not terminated


@pytest.mark.parametrize(
    "options, message",
    [
        ({"phase": 1.0}, r"phase' must be a number in \[0, 1\).*got 1.0"),
        ({"phase": -0.1}, r"must be a number in \[0, 1\).*got -0.1"),
        ({"phase": float("nan")}, r"must be a number in \[0, 1\).*got nan"),
        ({"phase": "half"}, r"must be a number in \[0, 1\).*got 'half'"),
        ({"phase": True}, r"must be a number in \[0, 1\).*got True"),
        ({"phse": 0.5}, r"keys among \['phase'\], got \['phse'\]"),
    ],
)
def test_bad_phase_options(options, message):
    env = make(gait="bound_1.0")
    with pytest.raises(ValueError, match=message):
        env.reset(options=options)
    with pytest.raises(ValueError, match=r"needs a reference gait.*got phase 0.5"):
        make("bound").reset(options={"phase": 0.5})


@pytest.mark.parametrize("gait", COMMITTED)
def test_mode_stiffness_and_speed_come_from_the_gait(gait):
    g = load_gait(GAITS / f"{gait}.npz")
    u = make(gait=gait).unwrapped
    assert u.arms == g.arms and u.arm_mode == g.mode and u.shoulder_stiffness == g.stiffness
    assert u.target_speed == g.speed
    assert u.model.nu == len(g.meta.actuator_names)
    if g.arms.has_shoulders:
        assert u.model.jnt_stiffness[u.model.joint("shoulder_1").id] == g.stiffness
    same = make(gait=gait, arm_mode=g.mode, shoulder_stiffness=g.stiffness).unwrapped
    assert same.arms == g.arms
    assert make(gait=gait, target_speed=0.5).unwrapped.target_speed == 0.5  # an explicit target stays


@pytest.mark.parametrize(
    "gait, kwargs, message",
    [
        (
            "active_1.0",
            {"arm_mode": "bound"},
            r"arm_mode contradicts the reference gait: expected 'active'.*got 'bound'",
        ),
        ("bound_1.0", {"arm_mode": "passive"}, r"expected 'bound'.*got 'passive'"),
        (
            "passive_1.0_k250",
            {"shoulder_stiffness": 100.0},
            r"shoulder_stiffness contradicts the reference gait: expected 250 N m/rad.*got 100.0",
        ),
        ("passive_1.0", {"shoulder_stiffness": 250}, r"expected 0 N m/rad.*got 250"),
    ],
)
def test_keywords_contradicting_the_gait_are_refused(gait, kwargs, message):
    with pytest.raises(ValueError, match=message):
        make(gait=gait, **kwargs)


def test_without_a_reference_the_arm_keywords_work():
    u = make("passive", shoulder_stiffness=250.0).unwrapped
    assert u.arms.mode == "passive" and u.model.jnt_stiffness[u.model.joint("shoulder_2").id] == 250.0
    assert make().unwrapped.arm_mode == "active" and make().unwrapped.target_speed == 1.0
    for name in ("residual", "reference_in_observation"):
        with pytest.raises(ValueError, match=rf"{name}=True needs a reference gait.*got reference_gait=None"):
            make("active", **{name: True})


def test_reference_in_observation_is_the_reference_at_the_reference_time():
    g = load_gait(GAITS / "passive_1.0.npz")
    env = make(gait="passive_1.0", reference_in_observation=True)
    u = env.unwrapped
    ref = Reference(g)
    joints = u.physics.joints
    actuated = ["hip_1", "knee_1", "ankle_1", "hip_2", "knee_2", "ankle_2", "shoulder_1", "shoulder_2"]
    assert list(np.array(u.physics.joint_names)[joints]) == actuated
    obs, info = env.reset(seed=0, options={"phase": 0.6})
    assert obs.shape == (25 + 2 + 16,)
    for k in range(400):
        expected = ref.sample(np.array([info["reference_time"]]))
        assert obs[-16:-8] == pytest.approx(expected.qpos[0, joints], abs=1e-12)
        assert obs[-8:] == pytest.approx(expected.qvel[0, joints], abs=1e-12)
        phase = np.pi * info["reference_time"] / g.step_time
        assert obs[-18:-16] == pytest.approx([np.sin(phase), np.cos(phase)], abs=1e-12)
        if k < 399:
            obs, _, _, _, info = env.step(u.action_from_torque(u.reference_torque()))
    assert info["reference_time"] == pytest.approx(0.6 * 2 * g.step_time + 399 * u.dt, abs=0.05)


def test_com_velocity_integrates_to_the_com_displacement():
    env = make(gait="active_1.0", residual=True)
    env.reset(seed=0)
    u = env.unwrapped
    torso = u.model.body("torso").id
    start, velocities = u.data.subtree_com[torso][0], []
    for _ in range(1000):
        *_, info = env.step(np.zeros(8))
        velocities.append(info["com_velocity"])
    mean = (u.data.subtree_com[torso][0] - start) / (1000 * u.dt)
    assert np.mean(velocities) == pytest.approx(mean, abs=2e-3)
    assert 0.8 < mean < 1.2  # the 1 m/s gait


def test_episodes_end_at_a_simulated_duration_and_render_at_most_60_fps():
    for frame_skip in (1, 2, 10, 100):  # 2 kHz, 1 kHz, 200 Hz: 60 fps; 20 Hz: 20 fps
        env = make("bound", frame_skip=frame_skip, episode_duration=0.05)
        env.reset(seed=0)
        assert env.unwrapped.metadata["render_fps"] == min(60, round(1 / env.unwrapped.dt))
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
    both = make("active", render_mode="rgbd_tuple", width=320, height=240)
    both.reset(seed=0)
    pair = both.render()
    assert np.array_equal(pair[0], image) and np.array_equal(pair[1], d)


@pytest.mark.parametrize("mode", ["rgb_array", "depth_array"])
def test_off_screen_render_modes_pass_the_render_checker(mode):
    env = make(gait="active_1.0", render_mode=mode, width=64, height=48)
    env.unwrapped.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env_render_passive_checker(env.unwrapped)  # what check_env's render check runs in each mode


def test_human_render_mode_is_native(monkeypatch):
    """The human mode is declared: gymnasium.make keeps it (no HumanRendering wrapper over rgb_array). Its
    window needs a display (one is named here; the env is not reset, which would open it)."""
    monkeypatch.setenv("DISPLAY", ":99")
    env = make("bound", render_mode="human")
    assert env.unwrapped.render_mode == "human" and "human" in env.unwrapped.metadata["render_modes"]
    wrapper = env
    while wrapper is not env.unwrapped:
        assert not isinstance(wrapper, gymnasium.wrappers.HumanRendering)
        wrapper = wrapper.env


def test_human_render_mode_without_a_display_is_a_one_line_error(monkeypatch):
    """Without a display a window cannot open (MuJoCo's GLFW would abort the process): refused at
    construction, naming the off-screen mode."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ValueError, match="render_mode 'human' opens a window: expected a display") as exc:
        gymnasium.make(CONTROL_ENV_ID, arm_mode="bound", render_mode="human")
    assert "\n" not in str(exc.value) and "rgb_array" in str(exc.value)


def test_the_xml_file_holds_the_physics(tmp_path):
    xml = tmp_path / "weak.xml"
    xml.write_text(model_path().read_text().replace('ctrlrange="-150 150"', 'ctrlrange="-100 100"'))
    env = make("bound", xml_file=str(xml))
    assert np.array_equal(env.unwrapped.torque_bound, np.full(6, 100.0))
    env.reset(seed=0)
    env.step(np.ones(6))
    assert np.array_equal(env.unwrapped.data.ctrl, np.full(6, 100.0))
    assert make("bound", xml_file=str(model_path())).observation_space == make("bound").observation_space


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_vector_envs(mode):
    envs = gymnasium.make_vec(CONTROL_ENV_ID, num_envs=2, vectorization_mode=mode, arm_mode="bound")
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 21)
    obs, reward, *_ = envs.step(np.zeros((2, 6), np.float32))
    assert obs.shape == (2, 21) and reward.shape == (2,)
    envs.close()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"arm_mode": "wings"}, "arm mode must be one of"),
        ({"arm_mode": "active", "target_speed": -1.0}, "target_speed must be a finite number >= 0"),
        ({"arm_mode": "active", "frame_skip": 0}, "frame_skip must be a positive integer"),
        ({"arm_mode": "bound", "reference_gait": str(GAITS / "active_1.0.npz")}, "arm_mode contradicts the reference"),
        ({"reference_gait": 3}, "reference_gait must be a gait file path, a Gait or None; got int"),
        ({"healthy_angle_range": (0.8, -0.8)}, r"healthy_angle_range must be \(low, high\).*got \(0.8, -0.8\)"),
        ({"healthy_z_range": 0.6}, r"healthy_z_range must be \(low, high\).*got 0.6"),
        ({"normalize_actions": "yes"}, "normalize_actions must be True or False, got 'yes'"),
        ({"ctrl_cost_weight": float("inf")}, "ctrl_cost_weight must be a finite number >= 0"),
        ({"residual_scale": 0.0}, "residual_scale must be a finite number > 0"),
        ({"residual_scale": 1.5}, r"residual_scale must be in \(0, 1\]"),
        ({"render_mode": "ascii"}, "render_mode must be None or one of human, rgb_array"),
        ({"xml_file": "no/such.xml"}, "xml_file must be an existing MJCF file, got 'no/such.xml'"),
    ],
)
@pytest.mark.filterwarnings("ignore:.*not in the possible render_modes")  # gymnasium.make's, before our error
def test_bad_options(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gymnasium.make(CONTROL_ENV_ID, **kwargs)


def test_the_options_table_lists_every_option_at_its_declared_default():
    """EnvOptions' docstring table is the env's argument reference: one row per option, at its default."""
    import ast
    import dataclasses

    from armswing_mj.walk.env_options import EnvOptions

    rows = {}
    for line in EnvOptions.__doc__.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith("``"):
            names = [n.strip().strip("`") for n in cells[0].split(",")]
            values = ast.literal_eval(f"({cells[1].replace('``', '')},)")
            rows.update(zip(names, values))
    defaults = {f.name: f.default for f in dataclasses.fields(EnvOptions) if f.init}
    assert rows == defaults


def test_bad_actions_and_torques():
    u = make("bound").unwrapped
    u.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be 6 finite numbers \(shape \(6,\)\), got \[nan"):
        u.step(np.full(6, np.nan))
    with pytest.raises(ValueError, match=r"torque must be 6 finite numbers \(shape \(6,\)\), got \[1.0, 2.0\]"):
        u.action_from_torque([1.0, 2.0])
    with pytest.raises(ValueError, match="reference_torque.. needs a reference gait"):
        u.reference_torque()
    tau = np.array([150.0, -75.0, 0.0, 1.5, 300.0, -150.0])
    assert u.action_from_torque(tau) == pytest.approx(tau / 150.0, rel=1e-15)
    assert make("bound", normalize_actions=False).unwrapped.action_from_torque(tau) == pytest.approx(tau, rel=0)


def test_a_blown_up_simulation_ends_the_episode_and_pays_no_survival():
    """MuJoCo's instability reset (here a generalised force of 1e15 set from outside after 0.05 s, as a push
    the env refuses would be: bad QACC, the state back to qpos0, the time to 0) looks like a healthy
    standing biped; the env must not pay for it: the step terminates even with terminate_when_unhealthy
    False, info names the warning, no survive reward, and the episode's time never runs backwards."""
    env = make("active", terminate_when_unhealthy=False)
    env.reset(seed=0)
    last, ended = 0.0, None
    for i in range(20000):
        if i == 50:
            env.unwrapped.data.qfrc_applied[:] = 1e15
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        assert info["time"] >= last, (i, info["time"], last)
        last = info["time"]
        if terminated or truncated:
            ended = (terminated, info)
            break
    assert ended is not None and ended[0], "the episode never ended"
    info = ended[1]
    assert "BADQACC" in info["unstable"], info.get("unstable")
    assert info["reward_survive"] == 0.0 and not env.unwrapped.is_healthy
    env.reset(seed=1)
    assert env.unwrapped.is_healthy  # a reset clears it


@pytest.mark.parametrize(
    "mode, residual", [("bound", False), ("active", False), ("passive", False), ("active", True), ("active", "the id")]
)
def test_no_action_in_the_box_costs_more_than_a_healthy_step_earns(mode, residual):
    """The control cost of every corner of the action box (the largest torques: each at its bound, or the
    reference's plus the residual's, clipped) stays below the healthy reward, so that staying up always
    pays more than falling (0 after the fall); at the default weight at most 0.1 nu = 0.8."""
    env = make(gait=f"{mode}_1.0", residual=True) if residual else make(mode)
    if residual == "the id":
        env = gymnasium.make(RESIDUAL_ENV_ID)  # the residual id at its 10 ms period on 1 ms steps
    u = env.unwrapped
    nu = u.model.nu
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * nu)).reshape(nu, -1).T
    worst = 0.0
    for corner in corners:
        env.reset(seed=0)
        *_, info = env.step(corner)
        worst = max(worst, -info["reward_ctrl"])
    assert 0 < worst <= 0.1 * nu + 1e-12 and worst < u.reward_weights.healthy


@pytest.mark.parametrize("env_id", [CONTROL_ENV_ID, ENV_ID, RESIDUAL_ENV_ID])
def test_a_random_policy_s_healthy_steps_earn_more_than_falling(env_id):
    """A uniformly random policy (active arms, torques anywhere in the box; at the residual id a random
    residual) at each id's period: every healthy step's reward is positive, above the 0 that termination
    leaves it, so falling early never pays; without a reference it falls."""
    env = gymnasium.make(env_id, arm_mode="active") if env_id == CONTROL_ENV_ID else gymnasium.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)
    healthy, falls = [], 0
    for _ in range(3000):
        *_, reward, terminated, truncated, info = env.step(env.action_space.sample())
        if info["reward_survive"] > 0:
            healthy.append(reward)
        if terminated or truncated:
            falls += terminated
            env.reset()
    assert (falls >= 1 or env_id == RESIDUAL_ENV_ID) and len(healthy) > 100
    assert min(healthy) > 0 and np.mean(healthy) > 0


WALKED = [
    (CONTROL_ENV_ID, {"frame_skip": 2}),
    (CONTROL_ENV_ID, {"frame_skip": 10}),
    (CONTROL_ENV_ID, {"frame_skip": 20}),
    (RESIDUAL_ENV_ID, {}),
    (RESIDUAL_ENV_ID, {"frame_skip": 8}),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    "env_id, kwargs", WALKED, ids=[f"{i.split('/')[1]}-{k.get('frame_skip', 'default')}" for i, k in WALKED]
)
def test_the_zero_residual_walks_twenty_steps_at_every_registered_period(env_id, kwargs):
    """Residual mode with the zero action at policy periods of 1, 5 and 10 ms on the MJCF's 0.5 ms steps, and
    at the residual id's 10 ms (and 8 ms) on 1 ms steps: the reference controller runs at 1 ms inside each
    step (held over 5 ms it would ring and fall), so the biped walks 20 steps, each about a step length."""
    g = load_gait(GAITS / "active_1.0.npz")
    env = gymnasium.make(
        env_id, reference_gait=g, residual=True, episode_duration=30.0, max_episode_steps=100_000, **kwargs
    )
    env.reset(seed=1)
    u = env.unwrapped
    x0, zero = u.x_position, np.zeros(u.model.nu)
    while u.clock.step < 20:
        *_, terminated, truncated, _ = env.step(zero)
        assert not terminated and not truncated, f"fell at t = {u.data.time:.3f} s, step {u.clock.step}"
    assert u.x_position - x0 == pytest.approx(20 * g.step_length, rel=0.15)


@pytest.mark.parametrize("phase", [0.0, 0.3, 0.6])
def test_the_first_observation_s_contact_flags_are_the_feet_the_state_stands_on(phase):
    """reset()'s observation is its state's (a zero-time forward gives the same but for the flags), and its
    contact flags are the feet on the floor (within 10 um: the reset places them within 1 um), which MuJoCo
    lists as contacts only once a step has pressed them in: the stance foot's heel and toe in single
    support, the front heel and the rear toe in double support."""
    env = make(gait="active_1.0", reset_noise_scale=0.0)
    obs, _ = env.reset(seed=0, options={"phase": phase})
    u = env.unwrapped
    mujoco.mj_forward(u.model, u.data)
    flags = u.physics.on_floor(u.data)
    assert np.array_equal(obs, u._get_obs(flags))
    single = (phase % 0.5) * 2 * u.gait.step_time > u.gait.ds_time
    stance = 2 if phase >= 0.5 else 0  # foot 1 in the first step, foot 2 (the legs swapped) in the second
    expected = np.zeros(4)
    if single:
        expected[stance : stance + 2] = 1.0
        assert np.array_equal(flags, expected), flags
    else:  # the front heel and the rear toe (at the landing the rear foot is still flat: its heel too)
        expected[[0, 3] if phase < 0.5 else [2, 1]] = 1.0
        assert np.array_equal(flags * expected, expected) and flags.sum() <= 3, flags
    env.step(np.zeros(u.model.nu))
    assert np.array_equal(u.contact_flags() * expected, expected)  # pressed in: MuJoCo's contacts agree


@pytest.mark.parametrize(
    "env_id, dt, timestep, steps",
    [(ENV_ID, 0.01, 0.001, 1000), (RESIDUAL_ENV_ID, 0.01, 0.001, 1000), (CONTROL_ENV_ID, 0.001, 0.0005, None)],
)
def test_registered_ids_hold_their_period_and_episode(env_id, dt, timestep, steps):
    """The RL ids: a 10 ms policy period on 1 ms physics steps and 1,000-step episodes of 10 s (TimeLimit and
    episode_duration agree); the control id: the class's 1 ms on the MJCF's 0.5 ms, ended by its 20 s."""
    env = gymnasium.make(env_id)
    u = env.unwrapped
    assert u.dt == pytest.approx(dt, rel=1e-12) and u.model.opt.timestep == pytest.approx(timestep, rel=1e-12)
    assert env.spec.max_episode_steps == steps
    assert u.episode_duration == pytest.approx(dt * steps if steps else 20.0, rel=1e-12)
    assert u.residual == (env_id == RESIDUAL_ENV_ID)


def test_the_residual_id_s_reference_is_the_committed_1_m_s_active_optimum():
    """The packaged reference (package data, for installs without the repository) is gaits/active_1.0.npz."""
    assert REFERENCE_GAIT.read_bytes() == (GAITS / "active_1.0.npz").read_bytes()
    env = gymnasium.make(RESIDUAL_ENV_ID)
    assert env.unwrapped.gait.arms.mode == "active" and env.unwrapped.gait.speed == pytest.approx(1.0)


@pytest.mark.parametrize("timestep", [0.002, 0.0007, 0, -0.001, "1ms", True])
def test_a_timestep_that_does_not_divide_the_control_period_is_refused(timestep):
    with pytest.raises(ValueError, match="timestep must be"):
        gymnasium.make(CONTROL_ENV_ID, arm_mode="bound", timestep=timestep)


@pytest.mark.slow
@pytest.mark.parametrize("gait", sorted(p.stem for p in GAITS.glob("*.npz")))
def test_every_committed_gait_walks_on_the_rl_ids_1_ms_physics_steps(gait):
    """On 1 ms steps MuJoCo softens the MJCF's 1 ms contact time constant to 2 ms (two steps at least): the
    zero residual still walks each committed gait 20 steps of about its step length, its feet sinking less
    than 1 cm (they sink 0.6-2.8 mm on the MJCF's 0.5 ms steps, 1.3-6.2 mm on 1 ms: docs/rl/index.md)."""
    g = load_gait(GAITS / f"{gait}.npz")
    env = gymnasium.make(RESIDUAL_ENV_ID, reference_gait=g, episode_duration=30.0, max_episode_steps=3000)
    env.reset(seed=1)
    u = env.unwrapped
    x0, zero, depth = u.x_position, np.zeros(u.model.nu), 0.0
    while u.clock.step < 20:
        *_, terminated, truncated, _ = env.step(zero)
        assert not terminated and not truncated, f"fell at t = {u.data.time:.3f} s, step {u.clock.step}"
        depth = max([depth] + [-u.data.contact[i].dist for i in range(u.data.ncon)])
    assert u.x_position - x0 == pytest.approx(20 * g.step_length, rel=0.15)
    assert depth < 0.01
