"""env.step() throughput of the RL ids against gymnasium's Walker2d-v5 at the same control period, same run.

Each with random actions, resetting at an episode's end, through ``gymnasium.make`` (the same wrappers:
TimeLimit, OrderEnforcing, PassiveEnvChecker). Ours ``armswing_mj/ArmSwingWalker-v1`` (1 ms physics steps,
10 ms policy period by default) and Walker2d-v5 (2 ms steps, 8 ms by default), both at 8 and 10 ms; the ratio
is steps per second of ours over Walker2d's (issue 34's goal: at least 1.0x), the median of ``--repeats``
interleaved runs. Then the residual id (the reference controller at 1 ms inside each step) and the
vectorised throughput with 2 envs on the 2 cores: ``gymnasium.vector`` sync and async, and SB3's
``SubprocVecEnv``.
Run: ``python benchmarks/bench_env.py [--steps N] [--repeats R]``.
"""

import argparse
import os
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium
import numpy as np

from armswing_mj.walk.env import ENV_ID, RESIDUAL_ENV_ID


def steps_per_second(env, n: int) -> float:
    """Steps per wall second of ``n`` random actions (drawn beforehand), resetting at each episode's end."""
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(n)]
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return n / (time.perf_counter() - start)


def _median_rates(makers: dict, n: int, repeats: int) -> dict[str, float]:
    envs = {name: make() for name, make in makers.items()}
    rates: dict[str, list[float]] = {name: [] for name in envs}
    for _ in range(repeats):  # interleaved: a slow spell of the machine hits both
        for name, env in envs.items():
            rates[name].append(steps_per_second(env, n))
    return {name: statistics.median(r) for name, r in rates.items()}


def compare(period_ms: int, n: int, repeats: int) -> float:
    ours_skip, walker_skip = period_ms, period_ms // 2  # 1 ms and 2 ms physics steps
    rates = _median_rates(
        {
            "ours": lambda: gymnasium.make(ENV_ID, frame_skip=ours_skip),
            "walker": lambda: gymnasium.make("Walker2d-v5", frame_skip=walker_skip),
        },
        n,
        repeats,
    )
    a, b = rates["ours"], rates["walker"]
    print(
        f"period {period_ms:2d} ms: ArmSwingWalker-v1 {a:8.0f} steps/s ({a * period_ms / 1e3:5.1f} sim s/s), "
        f"Walker2d-v5 {b:8.0f} steps/s ({b * period_ms / 1e3:5.1f} sim s/s); ratio {a / b:.2f}x",
        flush=True,
    )
    return a / b


def vector_steps_per_second(kind: str, n: int, env_id: str = ENV_ID, num_envs: int = 2) -> float:
    """Env steps per wall second (all envs) of a vector env of ``num_envs`` envs, random actions."""
    if kind == "sb3":
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import SubprocVecEnv

        envs = make_vec_env(env_id, n_envs=num_envs, seed=0, vec_env_cls=SubprocVecEnv)
        space = envs.action_space
        step, close = envs.step, envs.close
        envs.reset()
    else:
        envs = gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode=kind)
        envs.reset(seed=0)
        space = envs.single_action_space
        step, close = envs.step, envs.close
    rng = np.random.default_rng(0)
    actions = rng.uniform(space.low, space.high, size=(n, num_envs, *space.shape)).astype(np.float32)
    start = time.perf_counter()
    for a in actions:
        step(a)
    rate = num_envs * n / (time.perf_counter() - start)
    close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps per run (default 5000)")
    parser.add_argument("--repeats", type=int, default=5, help="interleaved runs, median taken (default 5)")
    args = parser.parse_args()
    for period_ms in (8, 10):
        compare(period_ms, args.steps, args.repeats)
    residual = _median_rates({"r": lambda: gymnasium.make(RESIDUAL_ENV_ID)}, args.steps, args.repeats)["r"]
    print(f"ArmSwingWalkerResidual-v1 (10 ms, reference controller at 1 ms inside): {residual:8.0f} steps/s")
    for kind in ("sync", "async", "sb3"):
        label = {"sync": "gymnasium.vector sync ", "async": "gymnasium.vector async", "sb3": "SB3 SubprocVecEnv    "}
        rate = vector_steps_per_second(kind, args.steps // 2)
        print(f"{label[kind]}, 2 envs of ArmSwingWalker-v1: {rate:8.0f} env steps/s", flush=True)
    rate = vector_steps_per_second("sb3", args.steps // 4, env_id=RESIDUAL_ENV_ID)
    print(f"SB3 SubprocVecEnv, 2 envs of ArmSwingWalkerResidual-v1: {rate:8.0f} env steps/s")


if __name__ == "__main__":
    main()
