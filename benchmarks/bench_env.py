"""env.step() throughput of ArmSwingWalker-v0 against gymnasium's Walker2d-v5, same run, same frame_skip.

Both with random actions, resetting on termination. The ratio is steps per second
of ours over Walker2d's (goal at least 0.8x). Walker2d's timestep is 2 ms and ours
0.5 ms (stiff heel/toe contacts, see models/biped2d.xml), so the same frame_skip
simulates 4x less time per step here: simulated seconds per wall second are printed
too. Then the vectorised throughput with 2 envs, sync and async.
Run: ``python benchmarks/bench_env.py``.
"""

import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium
import numpy as np

import armswing_mj.walk.env  # noqa: F401  (registers the env)


def steps_per_second(env, n: int = 3000) -> float:
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(n)]
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return n / (time.perf_counter() - start)


def vector_steps_per_second(mode: str, n: int = 1000) -> float:
    envs = gymnasium.make_vec("armswing_mj/ArmSwingWalker-v0", num_envs=2, vectorization_mode=mode, arm_mode="active")
    envs.reset(seed=0)
    actions = np.zeros((2, 8), np.float32)
    start = time.perf_counter()
    for _ in range(n):
        envs.step(actions)
    rate = 2 * n / (time.perf_counter() - start)
    envs.close()
    return rate


def main() -> None:
    for frame_skip in (4, 10):
        ours = gymnasium.make("armswing_mj/ArmSwingWalker-v0", arm_mode="active", frame_skip=frame_skip)
        walker = gymnasium.make("Walker2d-v5", frame_skip=frame_skip)
        a, b = steps_per_second(ours), steps_per_second(walker)
        dt_a, dt_b = ours.unwrapped.dt, walker.unwrapped.dt
        print(
            f"frame_skip {frame_skip:2d}: ArmSwingWalker {a:8.0f} steps/s ({a * dt_a:5.1f} sim s/s), "
            f"Walker2d-v5 {b:8.0f} steps/s ({b * dt_b:5.1f} sim s/s); ratio {a / b:.2f}x"
        )
    for mode in ("sync", "async"):
        print(f"vector env, 2 envs, {mode:5s}: {vector_steps_per_second(mode):8.0f} env steps/s (frame_skip 10)")


if __name__ == "__main__":
    main()
