"""Wall time of the V = 1.0 m/s active-arm solve, cold and warm, and of its gradients.

1. Cold: from the default initial guess (goal on 2 cores: under 30 s).
2. Warm: from the optimum at 0.9 m/s, solved first in the same run (goal: under 10 s).
3. Gradient: one forward-difference Jacobian of [C, g] (what the solver uses,
   one evaluation per variable for criterion and constraints together) against
   scipy's own 2-point differences of the criterion and the constraints taken
   separately (two evaluations per variable), as a ratio, same point.

Run: ``python benchmarks/bench_optimize.py``.
"""

import time

import numpy as np
import scipy.optimize

from optim.export import gait_from_result
from optim.guess import initial_guess
from optim.pipeline import optimize, warm_start
from optim.problem import GaitProblem
from optim.solver import _Cache


def report(label, result):
    print(f"{label:28s} {result.status.value:10s} C {result.criterion:8.2f}  iterations {result.iterations:4d}  "
          f"evaluations {result.evaluations:6d}  max violation {result.max_violation:.1e}  {result.seconds:6.1f} s")


def main() -> None:
    _, cold = optimize("active", 1.0)
    report("active 1.0 cold (guess)", cold)
    p09, r09 = optimize("active", 0.9)
    report("active 0.9 cold (for warm)", r09)
    problem = GaitProblem("active", 1.0)
    warm = optimize("active", 1.0, x0=warm_start(gait_from_result(p09, r09), problem))[1]
    report("active 1.0 warm from 0.9", warm)

    x = initial_guess(problem.biped, problem.layout, 1.0)
    start = time.perf_counter()
    for _ in range(5):
        _Cache(problem, 1.0, 1e-6).jacobian(x)
    ours = (time.perf_counter() - start) / 5
    start = time.perf_counter()
    for _ in range(5):
        scipy.optimize.approx_fprime(x, lambda z: problem.evaluate(z).criterion, 1e-6)
        scipy.optimize.approx_fprime(x, lambda z: problem.evaluate(z).constraints, 1e-6)
    theirs = (time.perf_counter() - start) / 5
    start = time.perf_counter()
    for _ in range(20):
        problem.evaluate(x)
    one = (time.perf_counter() - start) / 20
    print(f"one evaluation {one * 1e3:.2f} ms; shared forward-difference Jacobian {ours * 1e3:.0f} ms; "
          f"separate scipy differences {theirs * 1e3:.0f} ms; ratio {theirs / ours:.2f}x")


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
