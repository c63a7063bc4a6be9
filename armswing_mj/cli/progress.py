"""Progress and logging of the ``armswing`` command: bars on a terminal, lines elsewhere, on stderr."""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Callable

log = logging.getLogger("armswing")

#: Solver iterations between two progress lines when stderr is not a terminal (no bar).
LINE_EVERY = 25
#: Off a terminal, a job over many gaits logs a line at most this often, s (and at its end).
LINE_SECONDS = 10.0
_FORMAT = "{l_bar}{bar}| {n:.1f}/{total} [{elapsed}<{remaining}{postfix}]"


def setup_logging(level: int) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False


def _bars() -> bool:
    """Progress as live bars: stderr is a terminal and INFO is shown (else progress is logged as lines)."""
    return sys.stderr.isatty() and log.isEnabledFor(logging.INFO) and not log.isEnabledFor(logging.DEBUG)


class SolveProgress:
    """Progress of a multi-start solve: one bar (or, off a terminal, a line every :data:`LINE_EVERY`
    iterations) per start and stage, labelled with it, counting its iterations with C and the violation."""

    def __init__(self) -> None:
        self.label: str | None = None
        self.bar = None

    def __call__(self, row) -> None:
        fresh = row.label != self.label
        self.label = row.label
        text = f"C {row.criterion:9.2f} N^2 m s, violation {row.violation:.1e}"
        if _bars():
            from tqdm import tqdm

            if fresh or self.bar is None:
                self.close()
                self.bar = tqdm(desc=row.label, unit=" it", file=sys.stderr, leave=False)
            self.bar.update(row.iteration - self.bar.n)
            self.bar.set_postfix_str(text, refresh=False)
        elif fresh or row.iteration % LINE_EVERY == 0 or log.isEnabledFor(logging.DEBUG):
            log.info("  %-34s iteration %4d  %s  %6.1f s", row.label, row.iteration, text, row.seconds)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class StudyBar:
    """Progress of a study or scan in points of the plan (a :class:`~armswing_mj.study.progress.StudyProgress`
    each time it changes): a point is finished once solved from both its neighbours, so a point solved from
    one side counts half. The ETA is tqdm's, from the rate of this run's progress (a live bar on a terminal,
    else a line at each change)."""

    def __init__(self, label: str) -> None:
        self.label, self.bar = label, None

    def __call__(self, p) -> None:
        from tqdm import tqdm

        done = p.done + p.one_sided / 2
        postfix = f"{p.done} finished, {p.one_sided} solved from one side, {p.failed} failed"
        if _bars():
            if self.bar is None:
                self.bar = tqdm(
                    desc=self.label,
                    total=p.total,
                    initial=p.resumed,
                    unit=" point",
                    file=sys.stderr,
                    bar_format=_FORMAT,
                )
            self.bar.update(done - self.bar.n)
            self.bar.set_postfix_str(postfix)
        else:
            log.info(
                tqdm.format_meter(
                    done - p.resumed,
                    p.total - p.resumed,
                    p.elapsed,
                    prefix=self.label,
                    unit=" point",
                    postfix=postfix,
                    ncols=110,
                    bar_format=_FORMAT,
                )
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def per_gait(label: str, job: Callable[[Callable[[int, int], None]], object]) -> tuple:
    """``job(progress)`` under a bar that counts gait files (``progress(done, total)``; off a terminal a line
    at most every :data:`LINE_SECONDS` and at the end); (its result, wall s)."""
    from tqdm import tqdm

    start = time.perf_counter()
    state: dict = {"bar": None, "logged": -LINE_SECONDS}

    def progress(done: int, total: int) -> None:
        elapsed = time.perf_counter() - start
        if _bars():
            if state["bar"] is None:
                state["bar"] = tqdm(desc=label, total=total, unit=" gait", file=sys.stderr)
            state["bar"].update(done - state["bar"].n)
        elif done == total or elapsed - state["logged"] >= LINE_SECONDS:
            state["logged"] = elapsed
            log.info(tqdm.format_meter(done, total, elapsed, prefix=label, unit=" gait", ncols=110))

    try:
        result = job(progress)
    finally:
        if state["bar"] is not None:
            state["bar"].close()
    return result, time.perf_counter() - start
