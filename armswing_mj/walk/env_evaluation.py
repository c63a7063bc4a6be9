"""A policy of the gymnasium env judged as the reference controller is: how many steps it walks, what effort
it spends, how its arms swing, and the push study's protocol (:mod:`armswing_mj.walk.push`) run in the env.

A policy is any ``policy(obs) -> action`` of an env with a reference gait (in residual mode the zero action
is the reference controller alone). Walks start on the gait's initial state without noise, so that a policy
and the reference controller meet the same walk; a walk's steps are the reference clock's heel landings.

The push protocol in the env: the push study's push (:class:`~armswing_mj.walk.push.Push`: 50 ms on the
torso at the centre of mass's height, in step 5 at a named instant of the reference clock), its survival
(:data:`~armswing_mj.walk.push.STEPS_AFTER` more steps within
:data:`~armswing_mj.walk.push.TIME_ALLOWANCE` times their nominal duration, a fall being the validator's
hip height and torso pitch, :class:`~armswing_mj.walk.checks.Thresholds`) and its bisection to
:data:`~armswing_mj.walk.push.RESOLUTION` N s in [0, :data:`~armswing_mj.walk.push.MAX_IMPULSE`]. Unlike
the study's lockstep walks the push starts at the first policy step at or after its instant (up to one
policy period, 10 ms at the RL ids, late) and the physics is the env's (1 ms steps at the RL ids); no
recovery is measured.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import gymnasium
import numpy as np

from armswing_mj.walk.checks import Thresholds
from armswing_mj.walk.push import (
    DIRECTIONS,
    MAX_IMPULSE,
    PUSH_STEP,
    RESOLUTION,
    STEPS_AFTER,
    TIME_ALLOWANCE,
    Push,
    Robustness,
)

#: A policy: the env's observation to its action.
Policy = Callable[[np.ndarray], np.ndarray]
#: An env factory: a new env (with a reference gait) for each walk.
EnvFactory = Callable[[], gymnasium.Env]
#: The longest walk, s of simulated time (the push protocol's 15 steps of at most 0.7 s, 1.5 times over).
WALK_DURATION = 60.0


def evaluation_env(env_id: str, **options) -> gymnasium.Env:
    """The env ``env_id`` (with ``options``) set for judging walks: no reset noise, the validator's fall as
    its end (:class:`~armswing_mj.walk.checks.Thresholds`: hip height and torso pitch), episodes of
    :data:`WALK_DURATION` s (no TimeLimit before)."""
    th = Thresholds()
    env = gymnasium.make(
        env_id,
        reset_noise_scale=0.0,
        healthy_z_range=(th.fall_height, 10.0),
        healthy_angle_range=(-th.fall_pitch, th.fall_pitch),
        **{"episode_duration": WALK_DURATION, **options},
        max_episode_steps=2**31 - 1,
    )
    return env


@dataclasses.dataclass(frozen=True)
class Episodes:
    """The env's own episodes of a policy (its task: reset noise, pushes, time limit as the env is made):
    mean return, mean length in policy steps, and how many ended terminated (a fall) rather than truncated."""

    mean_return: float
    mean_length: float
    falls: int


def episodes(env_id: str, policy: Policy, seeds: Sequence[int], **options) -> Episodes:
    """One episode of ``env_id`` (made with ``options``) per seed of ``seeds``, ``policy`` acting."""
    returns, lengths, falls = [], [], 0
    for seed in seeds:
        env = gymnasium.make(env_id, **options)
        obs, _ = env.reset(seed=seed)
        total, n, terminated, truncated = 0.0, 0, False, False
        while not (terminated or truncated):
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            total, n = total + float(reward), n + 1
        env.close()
        returns.append(total)
        lengths.append(n)
        falls += int(terminated)
    return Episodes(float(np.mean(returns)), float(np.mean(lengths)), falls)


@dataclasses.dataclass(frozen=True)
class Walk:
    """One walk of a policy: the steps completed (heel landings), whether it stopped by a fall or the time
    allowance, its return, the mean tau^T tau of its torques (N^2 m^2, the paper's integrand), and the
    shoulder_1 angle (rad) and reference time (s) at each policy step (empty without arms)."""

    steps: int
    fell: bool
    reward: float
    torque_squared: float
    shoulder: np.ndarray
    reference_time: np.ndarray


def walk(make_env: EnvFactory, policy: Policy, steps: int, *, push: Push | None = None) -> Walk:
    """Walk ``steps`` steps from the gait's initial state under ``policy``, with ``push`` if given (started
    at the first policy step whose reference time reaches the push's instant); stops at a fall (the
    env's end of episode: :func:`evaluation_env` makes it the validator's) or when the steps take longer
    than :data:`~armswing_mj.walk.push.TIME_ALLOWANCE` times their nominal duration."""
    env = make_env()
    u = env.unwrapped
    if u.gait is None:
        raise ValueError("walk() needs an env with a reference gait: expected reference_gait=PATH or a Gait, got None")
    obs, _ = env.reset(seed=0)
    physics = u.physics
    start = push.start(u.gait) if push is not None else math.inf
    deadline = TIME_ALLOWANCE * steps * u.gait.step_time
    shoulder = u.physics.qpos_index("shoulder_1") if "shoulder_1" in physics.joint_names else None
    angles, times = [], []
    total = effort = 0.0
    n, fell = 0, False
    while u.clock.step < steps and u.data.time <= deadline:
        if u.reference_time >= start:
            u.schedule_push(DIRECTIONS[push.direction] * push.impulse)
            start = math.inf
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        n, total, effort = n + 1, total + float(reward), effort + info["torque_squared"]
        if shoulder is not None:
            angles.append(float(u.data.qpos[shoulder]))
            times.append(u.reference_time)
        if terminated or truncated:
            fell = terminated
            break
    return Walk(u.clock.step, fell, total, effort / max(n, 1), np.array(angles), np.array(times))


def survives(make_env: EnvFactory, policy: Policy, push: Push) -> bool:
    """Whether ``policy`` walks the push study's :data:`~armswing_mj.walk.push.STEPS_AFTER` steps after
    ``push`` (in step :data:`~armswing_mj.walk.push.PUSH_STEP`, counted from 0)."""
    steps = PUSH_STEP + 1 + STEPS_AFTER
    return walk(make_env, policy, steps, push=push).steps >= steps


def robustness(
    make_env: EnvFactory,
    policy: Policy,
    cases: Sequence[tuple[str, str]],
    *,
    progress: Callable[[str], None] | None = None,
) -> list[Robustness]:
    """The largest surviving impulse of each (phase, direction), bisected as the push study's
    (:func:`armswing_mj.walk.push.robustness`), ``recovery`` None (not measured here)."""
    out = []
    for phase, direction in cases:
        if not survives(make_env, policy, Push(phase, direction, 0.0)):
            out.append(Robustness(phase, direction, float("nan"), 0.0, None, "falls unpushed", 1))
            continue
        if survives(make_env, policy, Push(phase, direction, MAX_IMPULSE)):
            out.append(Robustness(phase, direction, MAX_IMPULSE, None, None, "beyond range", 2))
            continue
        lo, hi, walks = 0.0, MAX_IMPULSE, 2
        while hi - lo > RESOLUTION:
            mid = RESOLUTION * math.floor((lo + hi) / 2 / RESOLUTION)
            lo, hi = (mid, hi) if survives(make_env, policy, Push(phase, direction, mid)) else (lo, mid)
            walks += 1
        out.append(Robustness(phase, direction, lo, hi, None, "bounded", walks))
        if progress is not None:
            progress(f"{phase}, {direction}: {lo:g} N s survived, {hi:g} N s falls ({walks} walks)")
    return out


@dataclasses.dataclass(frozen=True)
class Swing:
    """An arm's swing over whole strides: the amplitude (rad) and phase (rad) of its angle's fundamental at
    the stride frequency, q ~ mean + amplitude cos(2 pi t_ref / (2 T) - phase), and its peak-to-peak (rad)."""

    amplitude: float
    phase: float
    peak_to_peak: float


def arm_swing(angle: np.ndarray, reference_time: np.ndarray, step_time: float, *, skip: int = 4) -> Swing:
    """The :class:`Swing` of ``angle`` (M,) rad sampled at reference times ``reference_time`` (M,) s, over the
    whole strides (two steps, 2 T) after the first ``skip`` steps: the fundamental by least squares on
    (1, cos, sin) of the stride phase (the samples need not be uniform in it: a waiting clock repeats a
    phase)."""
    first = skip * step_time
    strides = math.floor((reference_time.max(initial=0.0) - first) / (2 * step_time)) if len(angle) else 0
    if strides < 1:
        raise ValueError(
            f"arm_swing needs at least one whole stride after {skip} steps; got reference times up to "
            f"{reference_time.max(initial=0.0):.3f} s with a step of {step_time:.3f} s"
        )
    keep = (reference_time >= first) & (reference_time < first + strides * 2 * step_time)
    theta = np.pi * reference_time[keep] / step_time
    basis = np.column_stack([np.ones_like(theta), np.cos(theta), np.sin(theta)])
    (_, a, b), *_ = np.linalg.lstsq(basis, angle[keep], rcond=None)
    return Swing(float(np.hypot(a, b)), float(np.arctan2(b, a)), float(np.ptp(angle[keep])))
