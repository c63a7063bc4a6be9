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


def row_path(out: pathlib.Path, chain: Chain, index: int) -> pathlib.Path:
    return out / "rows" / chain.name / f"{index:03d}.json"


def draft_path(out: pathlib.Path, chain: Chain, index: int) -> pathlib.Path:
    return out / "drafts" / chain.name / f"{index:03d}.json"


def write_row(path: pathlib.Path, row: dict) -> None:
    """A row as JSON, written atomically."""
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(row, f, default=float)


def collect(out_dir: str | os.PathLike) -> list[dict]:
    """All finished rows of a study folder, by chain and index."""
    rows = [json.loads(p.read_text()) for p in sorted(pathlib.Path(out_dir).glob("rows/*/*.json"))]
    return sorted(rows, key=lambda r: (r["chain"], r["index"]))


def write_table(out_dir: str | os.PathLike) -> pathlib.Path:
    """Rebuild DIR/results.csv from the row files, atomically."""
    rows = collect(out_dir)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: ("" if isinstance(r.get(k), float) and math.isnan(r[k]) else r.get(k)) for k in COLUMNS})
    path = pathlib.Path(out_dir) / "results.csv"
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(buf.getvalue())
    return path


