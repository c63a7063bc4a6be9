"""Cost of one torque/reaction split, as a ratio to one raw ``mj_inverse`` call, same model, same run.

The split is batched over samples, as the optimiser calls it, on the states it
sees: the double- and single-support samples of the default initial gait at
1 m/s. Two batch sizes: the optimiser's (11 DS, 31 SS samples), where numpy's
fixed cost per call dominates, and 1,001 samples (the phase sampled finely,
as the replay's reference would be), which shows the marginal cost per sample.
Goal: at most 5x one ``mj_inverse``. Run: ``python benchmarks/bench_dynamics.py``.
"""

import time

import mujoco
import numpy as np

from armswing_mj.optim.guess import initial_guess
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot import dynamics as dyn


def per_call(fn, repeats: int) -> float:
    fn()
    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        best = min(best, (time.perf_counter() - start) / repeats)
    return best


def measure(mode: str, n_ds: int, n_ss: int) -> tuple[float, float, float]:
    """(mj_inverse s, DS split s per sample, SS split s per sample)."""
    problem = GaitProblem(mode, 1.0, n_ds=n_ds, n_ss=n_ss)
    biped = problem.biped
    motion = problem.builder.build(initial_guess(biped, problem.layout, 1.0))
    n = motion.n_ds
    ds_state = (motion.qpos[:n], motion.qvel[:n], motion.qacc[:n])
    ss_state = (motion.qpos[n:], motion.qvel[n:], motion.qacc[n:])
    m, d = biped.model, biped.data
    d.qpos[:], d.qvel[:], d.qacc[:] = motion.qpos[0], motion.qvel[0], motion.qacc[0]
    raw = per_call(lambda: mujoco.mj_inverse(m, d), 20000)
    repeats = max(3, 3000 // n_ds)
    ds = per_call(lambda: dyn.split_double_support(biped, *ds_state), repeats) / n_ds
    ss = per_call(lambda: dyn.split_single_support(biped, *ss_state), repeats) / n_ss
    return raw, ds, ss


def main() -> None:
    print(f"{'mode':7s} {'samples DS/SS':>14s} {'mj_inverse us':>14s} {'DS us/sample':>13s} {'ratio':>6s} "
          f"{'SS us/sample':>13s} {'ratio':>6s}")
    for mode in ("bound", "active"):
        for n_ds, n_ss in ((11, 31), (1001, 1001)):
            raw, ds, ss = measure(mode, n_ds, n_ss)
            print(f"{mode:7s} {f'{n_ds}/{n_ss}':>14s} {raw * 1e6:14.2f} {ds * 1e6:13.2f} {ds / raw:6.2f} "
                  f"{ss * 1e6:13.2f} {ss / raw:6.2f}")

if __name__ == "__main__":
    main()
