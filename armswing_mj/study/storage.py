"""The rows of a study folder: one JSON file per finished point, drafts of half-finished ones, and
the results table rebuilt from them (docs/spec.md section 5).

``DIR/rows/<chain>/<index>.json`` holds a point's final row, ``DIR/drafts/<chain>/<index>.json`` the
first pass of the two-sided continuation; both are written atomically. ``DIR/results.csv``: CSV,
because a table of a few hundred rows opens directly in a spreadsheet, pandas or R, needs no extra
dependency, and diffs well under version control.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import pathlib

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.study.config import Chain

COLUMNS = ("chain", "index", "mode", "speed", "stiffness", "free_stiffness", "problem", "status", "criterion", "step_length",
           "step_time", "ds_ratio", "arm_amplitude", "arm_phase", "max_violation", "worst_constraint", "iterations",
           "evaluations", "seconds", "start", "starts", "starts_converged", "criterion_spread", "replay",
           "replay_failed", "gait_file", "branch", "config_hash")


#: The row files of a study folder (``row_path``): a temporary of the atomic writer never matches.
ROW_FILES = "rows/*/[0-9][0-9][0-9].json"


def row_path(out: pathlib.Path, chain: Chain, index: int) -> pathlib.Path:
    return out / "rows" / chain.name / f"{index:03d}.json"


def draft_path(out: pathlib.Path, chain: Chain, index: int) -> pathlib.Path:
    return out / "drafts" / chain.name / f"{index:03d}.json"


def write_row(path: pathlib.Path, row: dict) -> None:
    """A row as JSON, written atomically."""
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(row, f, default=float)


def collect(out_dir: str | os.PathLike, chains: list[str] | None = None) -> list[dict]:
    """The finished rows of a study folder (of ``chains`` only, if given), by chain and index."""
    paths = sorted(pathlib.Path(out_dir).glob(ROW_FILES))
    rows = [json.loads(p.read_text()) for p in paths if chains is None or p.parent.name in chains]
    return sorted(rows, key=lambda r: (r["chain"], r["index"]))


def write_table(out_dir: str | os.PathLike, chains: list[str] | None = None) -> pathlib.Path:
    """Rebuild DIR/results.csv from the row files (of ``chains``, if given), atomically."""
    rows = collect(out_dir, chains)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: ("" if isinstance(r.get(k), float) and math.isnan(r[k]) else r.get(k)) for k in COLUMNS})
    path = pathlib.Path(out_dir) / "results.csv"
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(buf.getvalue())
    return path


