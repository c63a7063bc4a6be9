"""A policy of the env judged as the reference controller is (armswing_mj.walk.env_evaluation), and the env's
scheduled pushes it runs on."""

import gymnasium
import numpy as np
import pytest

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.walk.env import CONTROL_ENV_ID, REFERENCE_GAIT, RESIDUAL_ENV_ID
from armswing_mj.walk.env_evaluation import arm_swing, episodes, evaluation_env, robustness, survives, walk
from armswing_mj.walk.push import PUSH_DURATION, Push
from armswing_mj.walk.push import robustness as study_robustness


def zero(obs):
    return np.zeros(8, np.float32)


def residual_env():
    return evaluation_env(RESIDUAL_ENV_ID)


def test_a_scheduled_push_delivers_its_impulse():
    """The force of a push of J N s over its 50 ms integrates to J (each 1 ms period holds the force of its
    start: 50 whole periods), backward pushes pulling back; the push is gone at the next reset."""
    env = gymnasium.make(CONTROL_ENV_ID, arm_mode="bound")
    env.reset(seed=0)
    u = env.unwrapped
    zero_action = np.zeros(u.model.nu)
    for impulse in (20.0, -12.5):
        u.schedule_push(impulse, start=float(u.data.time) + 0.01)
        forces = [env.step(zero_action)[4]["push_force"] for _ in range(100)]
        assert sum(forces) * u.dt == pytest.approx(impulse, rel=1e-9)
        assert sum(f != 0 for f in forces) == round(PUSH_DURATION / u.dt)
    env.reset(seed=0)
    assert len(u.push_schedule) == 0


@pytest.mark.parametrize("impulse", [float("nan"), 1e3, -1e3, "twenty", None])
def test_a_bad_push_is_refused(impulse):
    env = gymnasium.make(CONTROL_ENV_ID, arm_mode="bound")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="impulse must be"):
        env.unwrapped.schedule_push(impulse)


def test_the_reference_controller_walks_and_a_hard_push_fells_it():
    """The zero residual walks 20 steps from the gait's initial state; 64 N s forward in double support (four
    times the push study's largest survived there) fells it, and 0 N s does not."""
    done = walk(residual_env, zero, 20)
    assert done.steps == 20 and not done.fell and done.torque_squared > 0
    assert survives(residual_env, zero, Push("double support", "forward", 0.0))
    assert not survives(residual_env, zero, Push("double support", "forward", 64.0))


def test_arm_swing_recovers_a_swing_sampled_at_a_waiting_clock():
    """q = m + A cos(pi t / T - phi) sampled at uneven times, a held clock repeating some: the least-squares
    fundamental is A and phi to round-off; the peak-to-peak of whole strides is 2 A to the sampling."""
    T, A, phi = 0.7, 0.4, 0.9
    rng = np.random.default_rng(0)
    t = np.sort(np.concatenate([rng.uniform(0, 10 * T, 4000), np.full(200, 5.3 * T)]))
    q = 0.1 + A * np.cos(np.pi * t / T - phi)
    swing = arm_swing(q, t, T)
    assert swing.amplitude == pytest.approx(A, rel=1e-9) and swing.phase == pytest.approx(phi, rel=1e-9)
    assert swing.peak_to_peak == pytest.approx(2 * A, rel=1e-3)
    with pytest.raises(ValueError, match="at least one whole stride"):
        arm_swing(q[t < 5 * T], t[t < 5 * T], T)


@pytest.mark.slow
def test_the_env_s_push_protocol_measures_what_the_push_study_does():
    """The reference controller's largest survived impulse in double support, forward and backward (the two
    hardest cases), by the env's protocol (1 ms physics, the push at the first 10 ms policy step after its
    instant) and by the push study's walker (0.5 ms, at the instant): within 4 N s of each other (the two
    differ by 0-3 N s over the eight cases of docs/rl/index.md; the bisection resolves 1 N s)."""
    cases = [("double support", "forward"), ("double support", "backward")]
    env_side = robustness(residual_env, zero, cases)
    study_side = study_robustness(load_gait(REFERENCE_GAIT), cases)
    for a, b in zip(env_side, study_side):
        assert a.status == b.status == "bounded"
        assert abs(a.max_impulse - b.max_impulse) <= 4.0, (a, b)


def test_episodes_count_falls_apart_from_time_limits():
    """The reference controller (the zero residual) walks a 0.5 s episode to its time limit: 50 policy steps
    of 10 ms, no fall; pushes of 150 N s every second fell it before its 5 s are out, each episode a fall."""
    zero = np.zeros(gymnasium.make(RESIDUAL_ENV_ID).action_space.shape, np.float32)
    calm = episodes(RESIDUAL_ENV_ID, lambda obs: zero, (0, 1), episode_duration=0.5)
    assert (calm.mean_length, calm.falls) == (50.0, 0) and calm.mean_return > 0
    pushed = {"push_impulse": (150.0, 150.0), "push_interval": 1.0, "episode_duration": 5.0}
    wild = episodes(RESIDUAL_ENV_ID, lambda obs: zero, (0, 1), **pushed)
    assert wild.falls == 2 and wild.mean_length < 500
