"""Progress of a running study: a line when the count of finished points changes."""

from __future__ import annotations

import pathlib
import sys
import time

from armswing_mj.study.storage import collect


def report_progress(out: pathlib.Path, total: int, before: int, start: float, sink, seen: dict,
                    chains: list[str] | None = None) -> None:
    """Print a progress bar line when the count of finished points changes."""
    rows = collect(out, chains)
    done = len(rows)
    drafts = len([p for p in out.glob("drafts/*/[0-9][0-9][0-9].json") if chains is None or p.parent.name in chains])
    if sink is None or (done, drafts) == seen.get("done"):
        return
    seen["done"] = (done, drafts)
    failed = sum(r["status"] != "converged" for r in rows)
    elapsed = time.perf_counter() - start
    new = done - before
    eta = f"{elapsed / new * (total - done):.0f} s" if new > 0 else "?"
    width = 30
    bar = "#" * round(width * done / max(total, 1))
    sink(f"[{bar:<{width}}] {done}/{total} finished ({drafts} more solved from one side), {failed} failed, "
         f"{elapsed:.0f} s elapsed, ETA {eta}")


def print_progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)
