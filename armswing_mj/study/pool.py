"""One task per gait file over a process pool (the push study, the validation of many gaits)."""

from __future__ import annotations

import concurrent.futures
from collections.abc import Callable, Sequence

from armswing_mj.robot.workers import pool_options, stop


def map_tasks(
    task: Callable, arguments: Sequence[tuple], *, workers: int = 1, progress: Callable[[int, int], None] | None = None
) -> list:
    """``[task(*a) for a in arguments]``, in their order, on ``workers`` spawned processes (in this one if
    1); ``progress(done, total)`` after each task, in the order they finish."""
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if workers == 1:
        results = []
        for i, a in enumerate(arguments):
            results.append(task(*a))
            if progress is not None:
                progress(i + 1, len(arguments))
        return results
    pool = concurrent.futures.ProcessPoolExecutor(workers, **pool_options())
    try:
        futures = [pool.submit(task, *a) for a in arguments]
        for i, f in enumerate(concurrent.futures.as_completed(futures)):
            f.result()
            if progress is not None:
                progress(i + 1, len(arguments))
        results = [f.result() for f in futures]
    except BaseException:  # Ctrl-C, SIGTERM, or a task's error: the workers stop at once, the queue is not drained
        stop(pool)
        raise
    pool.shutdown(wait=True)
    return results
