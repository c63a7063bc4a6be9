"""Study throughput: gaits solved per minute with 1 and 2 local workers (the speed-up), same run.

The quick study (3 speeds, bound and active arms: two chains) into fresh folders,
once with 1 worker and once with 2. Run: ``python benchmarks/bench_study.py``.
"""

import os
import tempfile
import time

os.environ.setdefault("MUJOCO_GL", "egl")

from armswing_mj.study.defaults import QUICK_CONFIG
from armswing_mj.study.execute import run_study


def main() -> None:
    rates = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            rows = run_study(QUICK_CONFIG, out, executor="local", workers=workers)
            minutes = (time.perf_counter() - start) / 60
        rates[workers] = len(rows) / minutes
        print(f"{workers} worker(s): {len(rows)} gaits in {minutes * 60:.0f} s, {rates[workers]:.1f} gaits/min")
    print(f"speed-up with 2 workers: {rates[2] / rates[1]:.2f}x")


if __name__ == "__main__":
    main()
