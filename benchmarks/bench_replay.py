"""Replay speed: simulated seconds per wall second without rendering, and rendering frames per second.

Same run, same gait (gaits/active_1.0.npz, 10 steps): the whole ``simulate`` call
(model build, reference, one ``mujoco.rollout``), the rollout alone, and as a
reference the raw cost of ``mj_step`` on the replay model in a Python loop with
the same controls (what a naive per-step controller would pay). Goal: at least
200x real time; MuJoCo's own step at the replay's 0.5 ms (chosen for the contact
accuracy, see simulate.py) bounds it near 75x. Batch: the three committed bound gaits (6 copies
each, so every thread has work) in one ``simulate_many`` call on 1 and 2 threads (plan, rollout and
decoding included; a ``mujoco.rollout`` call per gait, on a thread pool), as simulated steps per
second against bare ``mj_step`` on one thread doing the same simulations: each gait's replay model,
timestep, initial state and controls, in a Python loop with nothing else (goals: >= 0.9 per thread,
>= 1.7 with 2 threads); each the fastest of :data:`REPEATS` runs. Printed beside it: the extra steps one rollout call over the whole batch
would take (one ``nstep``: every run as long as the longest). Bare ``mj_step`` from the
gait's first state without controls is printed too: that robot collapses and lies on the floor,
a cheaper contact workload than walking, so it overstates what MuJoCo alone would take. The whole-body walker (the default walkability controller, a QP
per 1 ms control period in Python, so not inside ``mujoco.rollout``): its simulated steps per second
against bare ``mj_step`` on its own model, one walk, and many walks on a process pool of 2 (the
``armswing validate`` and study batches). Rendering: 640x480 frames per second through
``mujoco.Renderer`` (EGL), with and without the reference ghost.
Run: ``python benchmarks/bench_replay.py``.
"""

import os
import pathlib
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: off-screen rendering

import mujoco
import numpy as np

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.viz.render import GaitRenderer
from armswing_mj.walk.simulate import replay_model, replay_plan, simulate, simulate_many
from armswing_mj.walk.walker import walk, walker_model

GAIT = pathlib.Path(__file__).resolve().parents[1] / "gaits" / "active_1.0.npz"
#: The batch and its bare reference are each timed this many times, the fastest kept (a shared
#: machine's other load only ever slows a run down).
REPEATS = 3


def main(steps: int = 10) -> None:
    gait = load_gait(GAIT)
    start = time.perf_counter()
    run = simulate(gait, steps)
    whole = time.perf_counter() - start
    sim_time = run.time[-1]
    model = replay_model(gait)
    start = time.perf_counter()
    simulate(gait, steps, model=model)
    no_build = time.perf_counter() - start
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = gait.qpos[0], gait.qvel[0]
    n = len(run.time)
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    loop = time.perf_counter() - start
    print(f"simulated {sim_time:.2f} s ({n} steps of {model.opt.timestep * 1e3:.1f} ms)")
    print(f"  simulate(), model build included: {sim_time / whole:7.1f} x real time")
    print(f"  simulate(), prebuilt model:       {sim_time / no_build:7.1f} x real time")
    print(
        f"  bare mj_step Python loop:         {sim_time / loop:7.1f} x real time (ratio simulate/loop "
        f"{loop / no_build:.2f})"
    )
    distinct = [load_gait(p) for p in sorted(GAIT.parent.glob("bound_*.npz"))]
    batch = distinct * 6
    steps_total = sum(round(steps * g.step_time / model.opt.timestep) for g in batch)
    plans = [replay_plan(g, steps) for g in distinct]
    bare = max(_bare_rate(plans) for _ in range(REPEATS))
    bound_model = replay_model(batch[0])
    bound_data = mujoco.MjData(bound_model)
    bound_data.qpos[:], bound_data.qvel[:] = batch[0].qpos[0], batch[0].qvel[0]
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(bound_model, bound_data)
    collapsing = n / (time.perf_counter() - start)
    print(
        f"  bare mj_step, the batch's simulations: {bare:9.0f} steps/s (a collapsing robot without "
        f"controls: {collapsing:.0f} steps/s)"
    )
    padded = len(batch) * max(round(steps * g.step_time / model.opt.timestep) for g in batch)
    print(
        f"  one rollout call over the batch would take {padded / steps_total - 1:.1%} more steps than its "
        f"{steps_total} (every run padded to the longest)"
    )
    for threads in (1, 2):
        seconds = []
        for _ in range(REPEATS):
            start = time.perf_counter()
            simulate_many(batch, steps, threads=threads)
            seconds.append(time.perf_counter() - start)
        rate = steps_total / min(seconds)
        print(
            f"  batch of {len(batch)} bound gaits, {threads} thread{'s' if threads > 1 else ''}: "
            f"{rate:9.0f} steps/s = {rate / bare:4.2f} x bare mj_step (goal {0.9 if threads == 1 else 1.7:g})"
        )
    walker = walker_model(gait)
    wdata = mujoco.MjData(walker)
    wdata.qpos[:], wdata.qvel[:] = gait.qpos[0], gait.qvel[0]
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(walker, wdata)
    bare_walker = n / (time.perf_counter() - start)
    start = time.perf_counter()
    walked = walk(gait, steps, model=walker)
    rate = len(walked.time) / (time.perf_counter() - start)
    print(
        f"  whole-body walker, one walk:      {rate:9.0f} steps/s = {rate / bare_walker:5.3f} x bare mj_step "
        f"({walked.time[-1] / (len(walked.time) / rate):.2f} x real time)"
    )
    import concurrent.futures
    import multiprocessing

    paths = [str(p) for p in sorted(GAIT.parent.glob("*_1.0.npz"))] * 2
    start = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        total = sum(pool.map(_walk_steps, paths, [steps] * len(paths)))
    rate = total / (time.perf_counter() - start)
    print(
        f"  whole-body walker, {len(paths)} walks on 2 processes: {rate:9.0f} steps/s = "
        f"{rate / bare_walker:5.3f} x bare mj_step (one process)"
    )
    for ghost in (False, True):
        rend = GaitRenderer(gait, width=640, height=480)
        idx = np.linspace(0, n - 1, 60).astype(int)
        rend.frame(run.qpos[0])
        start = time.perf_counter()
        for i in idx:
            rend.frame(run.qpos[i], run.qpos_ref[i] if ghost else None)
        fps = len(idx) / (time.perf_counter() - start)
        rend.close()
        print(f"  rendering 640x480 {'with' if ghost else 'without'} ghost: {fps:6.1f} frames/s")


def _bare_rate(plans) -> float:
    """Steps per second of bare ``mj_step`` in a Python loop on one thread over the simulations of
    ``plans`` (:func:`~armswing_mj.walk.simulate.replay_plan`: each one's model, state at t = 0 and
    controls): MuJoCo's own cost of the batch's work."""
    steps, seconds = 0, 0.0
    for plan in plans:
        data = mujoco.MjData(plan.model)
        mujoco.mj_setState(plan.model, data, plan.state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        start = time.perf_counter()
        for u in plan.ctrl:
            data.ctrl[:] = u
            mujoco.mj_step(plan.model, data)
        seconds += time.perf_counter() - start
        steps += len(plan.ctrl)
    return steps / seconds


def _walk_steps(path: str, steps: int) -> int:
    """The MuJoCo steps of one whole-body walk (a pool task)."""
    return len(walk(load_gait(path), steps).time)


if __name__ == "__main__":
    main()
