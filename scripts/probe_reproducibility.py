"""Does this machine reach the committed optima? The first start of the default study's cold points
(bound and active arms at 0.7 m/s, the `paper` problem, the default guess) solved again here, against
what docs/study/'s gait files record of that start (their meta's solver starts).

The optimiser is chaotic (README, Reproducibility): where this machine's floating point differs from
the committed run's in a last bit, the same code reaches another local optimum, and a re-run of a
study differs from its committed table. Prints this machine (armswing_mj.study.machine) and per point
C and SLSQP iterations here and committed. About a minute.

Run: ``OMP_NUM_THREADS=1 python scripts/probe_reproducibility.py`` (one BLAS thread, as a study's workers).
"""

import pathlib
import time

from armswing_mj.optim.pipeline import optimize
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.study.machine import machine, machine_text

GAITS = pathlib.Path(__file__).resolve().parents[1] / "docs" / "study" / "gaits"
POINTS = (("bound", 0.7), ("active", 0.7))


def main() -> None:
    print(f"this machine: {machine_text(machine())}")
    same = True
    for mode, speed in POINTS:
        committed = load_gait(GAITS / f"{mode}_{speed}.npz").meta["solver"]["starts"][0]
        start = time.perf_counter()
        _, result = optimize(mode, speed, problem="paper", starts=1)
        here = result.starts[0]
        if here["label"] != committed["label"]:
            raise SystemExit(f"the first start of {mode} {speed} m/s is {here['label']!r} here, "
                             f"{committed['label']!r} in the committed gait: not the same start")
        equal = here["criterion"] == committed["criterion"] and here["iterations"] == committed["iterations"]
        same &= equal
        print(f"{mode} arms, {speed} m/s, start {here['label']!r}: here C {here['criterion']:.6f} in "
              f"{here['iterations']} iterations ({time.perf_counter() - start:.1f} s), committed C "
              f"{committed['criterion']:.6f} in {committed['iterations']} ({committed['seconds']:.1f} s): "
              f"{'the same' if equal else 'another path'}")
    print("this machine reproduces the committed starts" if same else
          "this machine takes other paths: a re-run of the committed studies gives other local optima")


if __name__ == "__main__":
    main()
