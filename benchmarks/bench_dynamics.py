"""Cost of one torque/reaction split, as a ratio to one raw ``mj_inverse`` call, same model, same run.

The split is batched over the samples of a phase, as the optimiser calls it,
on the states it sees: the double- and single-support samples of the default
initial gait at 1 m/s (11 and 31 samples). The per-sample cost of
``split_double_support`` and ``split_single_support`` is compared with one
``mj_inverse`` on the same model. Goal: at most 5x.
Run: ``python benchmarks/bench_dynamics.py``.
"""

import time

import mujoco
import numpy as np

from armswing_mj import dynamics as dyn
from optim.guess import initial_guess
from optim.problem import GaitProblem


def per_call(fn, repeats: int) -> float:
    fn()
    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        best = min(best, (time.perf_counter() - start) / repeats)
    return best


def main() -> None:
    print(f"{'mode':8s} {'mj_inverse us':>14s} {'SS split us/sample':>19s} {'ratio':>6s} {'DS split us/sample':>19s} {'ratio':>6s}")
    for mode in ("bound", "active"):
        problem = GaitProblem(mode, 1.0)
        biped = problem.biped
        motion = problem.builder.build(initial_guess(biped, problem.layout, 1.0))
        n = motion.n_ds
        ds_state = (motion.qpos[:n], motion.qvel[:n], motion.qacc[:n])
        ss_state = (motion.qpos[n:], motion.qvel[n:], motion.qacc[n:])
        m, d = biped.model, biped.data
        d.qpos[:], d.qvel[:], d.qacc[:] = motion.qpos[0], motion.qvel[0], motion.qacc[0]
        raw = per_call(lambda: mujoco.mj_inverse(m, d), 20000)
        ss = per_call(lambda: dyn.split_single_support(biped, *ss_state), 300) / len(ss_state[0])
        ds = per_call(lambda: dyn.split_double_support(biped, *ds_state), 300) / n
        print(f"{mode:8s} {raw * 1e6:14.2f} {ss * 1e6:19.2f} {ss / raw:6.2f} {ds * 1e6:19.2f} {ds / raw:6.2f}")


if __name__ == "__main__":
    main()
