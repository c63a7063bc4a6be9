"""env.step() throughput of ArmSwingWalker-v0 against gymnasium's Walker2d-v5, same run.

Both with random actions, resetting on termination, compared at the same frame_skip and at the same
control period (what an RL user compares: 8 ms is Walker2d's default). The ratio is steps per second of
ours over Walker2d's (issue goal at the same period: at least 1.0x). Walker2d's timestep is 2 ms and
ours 0.5 ms (stiff heel/toe contacts, see models/biped2d.xml), so the same period takes 4x the physics
steps here: simulated seconds per wall second are printed too. Then the vectorised throughput with 2
envs, sync and async.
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


def _compare(label: str, ours_frames: int, walker_frames: int) -> None:
    ours = gymnasium.make("armswing_mj/ArmSwingWalker-v0", arm_mode="active", frame_skip=ours_frames)
    walker = gymnasium.make("Walker2d-v5", frame_skip=walker_frames)
    a, b = steps_per_second(ours), steps_per_second(walker)
    dt_a, dt_b = ours.unwrapped.dt, walker.unwrapped.dt
    print(
        f"{label}: ArmSwingWalker {a:8.0f} steps/s ({a * dt_a:5.1f} sim s/s, {dt_a * 1e3:g} ms), "
        f"Walker2d-v5 {b:8.0f} steps/s ({b * dt_b:5.1f} sim s/s, {dt_b * 1e3:g} ms); ratio {a / b:.2f}x"
    )


def main() -> None:
    for frame_skip in (4, 10):
        _compare(f"frame_skip {frame_skip:2d}  ", frame_skip, frame_skip)
    for period_ms in (8, 10):
        _compare(f"period {period_ms:2d} ms  ", period_ms * 2, period_ms // 2)
    for mode in ("sync", "async"):
        print(f"vector env, 2 envs, {mode:5s}: {vector_steps_per_second(mode):8.0f} env steps/s (frame_skip 10)")


if __name__ == "__main__":
    main()
