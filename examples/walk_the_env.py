"""The residual id walking the packaged 1 m/s active-arm optimum under its reference controller (the zero
residual action), then one random residual episode beside it, then the same two on 2 envs at once
(gymnasium.vector and SB3's SubprocVecEnv), with their steps per second.

Run: python examples/walk_the_env.py
"""

import time

import gymnasium
import numpy as np

from armswing_mj.walk.env import RESIDUAL_ENV_ID  # importing it registers the ids


def episode(env, policy, steps: int) -> tuple[float, int]:
    """(return, steps survived) of one episode of at most ``steps`` steps under ``policy(obs)``."""
    obs, _ = env.reset(seed=0)
    total = 0.0
    for n in range(1, steps + 1):
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += float(reward)
        if terminated or truncated:
            return total, n
    return total, steps


def main() -> None:
    env = gymnasium.make(RESIDUAL_ENV_ID)  # 10 ms policy period, 1,000-step episodes
    zero = np.zeros(env.action_space.shape)
    rng = np.random.default_rng(0)
    for name, policy in (
        ("zero residual", lambda obs: zero),
        ("random residual", lambda obs: rng.uniform(-1, 1, zero.shape)),
    ):
        total, steps = episode(env, policy, 1000)  # 10 s at the 10 ms policy period
        print(f"{name}: return {total:.1f} over {steps} steps")
    env.close()
    vectors = {
        "gymnasium.vector (async)": lambda: gymnasium.make_vec(RESIDUAL_ENV_ID, num_envs=2, vectorization_mode="async"),
        "SB3 SubprocVecEnv": _sb3_envs,
    }
    for name, make in vectors.items():
        envs = make()
        envs.reset()
        actions = np.zeros((2, *zero.shape), np.float32)
        start = time.perf_counter()
        for _ in range(500):
            envs.step(actions)
        print(f"{name}, 2 envs of the zero residual: {1000 / (time.perf_counter() - start):.0f} env steps/s")
        envs.close()


def _sb3_envs():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    return make_vec_env(RESIDUAL_ENV_ID, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)


if __name__ == "__main__":
    main()
