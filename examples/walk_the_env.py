"""The gymnasium env walking the committed 1 m/s active-arm gait under its reference controller (the zero
residual action), then one random residual episode beside it.

Run from the repository's root (it reads gaits/): python examples/walk_the_env.py
"""

import gymnasium
import numpy as np

import armswing_mj.walk.env  # noqa: F401 (registers armswing_mj/ArmSwingWalker-v0)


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
    env = gymnasium.make("armswing_mj/ArmSwingWalker-v0", reference_gait="gaits/active_1.0.npz", residual=True)
    zero = np.zeros(env.action_space.shape)
    rng = np.random.default_rng(0)
    for name, policy in (
        ("zero residual", lambda obs: zero),
        ("random residual", lambda obs: rng.uniform(-1, 1, zero.shape)),
    ):
        total, steps = episode(env, policy, 2000)  # 2 s at the 1 ms control period
        print(f"{name}: return {total:.1f} over {steps} steps")
    env.close()


if __name__ == "__main__":
    main()
