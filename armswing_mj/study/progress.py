"""Progress of a running study: a :class:`StudyProgress` record each time the count of finished points changes."""

from __future__ import annotations

import dataclasses
import pathlib
import time

from armswing_mj.study.storage import collect


@dataclasses.dataclass(frozen=True)
class StudyProgress:
    """Where a study stands: ``done`` of ``total`` points finished (``total``: the planned points, or
    the finished and drafted ones once a scan's refinement has added more; ``resumed`` of them from an
    earlier run), ``failed`` of those not converged, ``one_sided`` more solved from one neighbour only
    (a draft waiting for the other side), ``elapsed`` seconds since this run began."""

    done: int
    total: int
    resumed: int
    failed: int
    one_sided: int
    elapsed: float


def report_progress(
    out: pathlib.Path, total: int, before: int, start: float, sink, seen: dict, chains: list[str] | None = None
) -> None:
    """Call ``sink`` with a :class:`StudyProgress` when the count of finished or one-sided points changes."""
    rows = collect(out, chains)
    done = len(rows)
    drafts = len([p for p in out.glob("drafts/*/[0-9][0-9][0-9].json") if chains is None or p.parent.name in chains])
    if sink is None or (done, drafts) == seen.get("done"):
        return
    seen["done"] = (done, drafts)
    failed = sum(r["status"] != "converged" for r in rows)
    sink(StudyProgress(done, max(total, done + drafts), before, failed, drafts, time.perf_counter() - start))
