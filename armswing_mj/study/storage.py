"""The rows of a study folder: one JSON file per finished point, drafts of half-finished ones, and
the results table rebuilt from them (docs/spec.md section 5).

``DIR/rows/<chain>/<index>.json`` holds a point's final row, ``DIR/drafts/<chain>/<index>.json`` the
first pass of the two-sided continuation; both are written atomically. ``DIR/timing.json`` records each run's wall time and workers. ``DIR/results.csv``: CSV,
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
from collections.abc import Sequence
from typing import TypedDict, cast, get_type_hints

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.study.config import Chain


class StudyRow(TypedDict, total=False):
    """One point of a study: a row file's JSON object and a line of ``results.csv`` (each key's type and
    unit declared here once; a draft, or a test's row, may hold only some)."""

    chain: str  #: the chain's name
    index: int  #: the point's index in the chain's solve order
    mode: str  #: arm mode
    speed: float  #: V, m/s
    stiffness: float  #: k, N m/rad (the optimum's with a free stiffness)
    free_stiffness: bool  #: k was a variable
    problem: str  #: the problem variant
    status: str  #: the solver's Status (converged, infeasible, ...)
    criterion: float  #: C, N^2 m s
    step_length: float  #: m
    step_time: float  #: T, s
    ds_ratio: float  #: double support's share of T
    arm_amplitude: float  #: the largest |shoulder angle|, degrees (NaN for bound arms)
    arm_phase: str  #: opposite, in phase, mixed, still ("" for bound arms)
    max_violation: float  #: the worst constraint row, at the optimiser's scaling
    worst_constraint: str  #: its group ("" when converged)
    iterations: int  #: the solver's iterations, every start
    evaluations: int  #: its evaluations, every start
    seconds: float  #: the solves' time, s
    start: str  #: the start the result came from
    starts: int  #: starts run
    starts_converged: int  #: of them converged
    criterion_spread: float  #: max - min C of the converged starts, N^2 m s (NaN for none)
    replay: str  #: pass, fail or skipped
    replay_failed: str  #: the failed checks, space-separated
    gait_file: str  #: the gait's file, relative to the study folder ("" for none)
    branch: str  #: the arm branch the chain follows ("" for any)
    continuation: str  #: down, up or ""
    config_hash: str  #: the configuration's digest (config.config_hash)
    work_seconds: float  #: the point's whole work (solves, writes, replay), s
    warm_from: list[int]  #: the points whose optima started it (row files only)
    multistart: bool  #: the second pass ran the default multi-start (row files only)


#: The keys a row file holds that results.csv leaves out.
ROW_ONLY = ("warm_from", "multistart")
#: results.csv's columns, in order.
COLUMNS = tuple(k for k in StudyRow.__annotations__ if k not in ROW_ONLY)


#: The row files of a study folder (``row_path``: the index, at least 3 digits): a temporary of the atomic
#: writer (a hidden file) never matches.
ROW_FILES = "rows/*/[0-9]*.json"


def write_csv(path: str | os.PathLike, columns: tuple[str, ...], rows: list[dict]) -> pathlib.Path:
    """``rows`` as CSV with ``columns`` (a None as an empty cell), written atomically."""
    path = pathlib.Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows([{k: ("" if r[k] is None else r[k]) for k in columns} for r in rows])
    return path


def read_csv(
    path: str | os.PathLike,
    *,
    floats: Sequence[str] = (),
    ints: Sequence[str] = (),
    flags: Sequence[str] = (),
    optional: Sequence[str] = (),
) -> list[dict]:
    """The rows of a CSV table (:func:`write_csv`) typed by column: ``floats``, ``ints``, ``flags``
    ("True" or not); an empty cell of an ``optional`` column is None; every other column text."""
    convert = {
        **dict.fromkeys(floats, float),
        **dict.fromkeys(ints, int),
        **dict.fromkeys(flags, lambda t: t == "True"),
    }
    with open(path, newline="") as f:
        return [
            {k: (None if k in optional and v == "" else convert[k](v) if k in convert else v) for k, v in r.items()}
            for r in csv.DictReader(f)
        ]


def row_path(out: pathlib.Path, chain: Chain, index: int) -> pathlib.Path:
    return out / "rows" / chain.name / f"{index:03d}.json"


def draft_path(out: pathlib.Path, chain: Chain, index: int) -> pathlib.Path:
    return out / "drafts" / chain.name / f"{index:03d}.json"


def write_row(path: pathlib.Path, row: StudyRow) -> None:
    """A row as JSON, written atomically."""
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(row, f, default=float)


def collect(out_dir: str | os.PathLike, chains: list[str] | None = None) -> list[StudyRow]:
    """The finished rows of a study folder (of ``chains`` only, if given), by chain and index."""
    paths = sorted(p for p in pathlib.Path(out_dir).glob(ROW_FILES) if p.stem.isdigit())
    rows = [read_row(p) for p in paths if chains is None or p.parent.name in chains]
    return sorted(rows, key=lambda r: (r["chain"], r["index"]))


def row_gait_path(out: pathlib.Path, row: dict) -> pathlib.Path:
    """The gait file a row names (relative to its study folder), held inside the folder: a path out of
    it, or not a path, is a ValueError naming the row's file."""
    gait_file, where = row.get("gait_file"), out / "rows" / str(row.get("chain")) / f"{row.get('index', 0):03d}.json"
    if not isinstance(gait_file, str):
        raise ValueError(f"{where}: gait_file must be a path in the study folder, got {gait_file!r}")
    path = (out / gait_file).resolve()
    if not path.is_relative_to(out.resolve()):
        raise ValueError(f"{where}: gait_file {gait_file!r} lies outside the study folder {out}")
    return path


#: The largest row or timing file read, bytes (a row is about 2 kB, a run's timing record 0.4 kB).
MAX_RECORD_BYTES = 1 << 20


def _read_record(path: pathlib.Path, what: str) -> bytes:
    """A row or timing file's bytes, read to at most :data:`MAX_RECORD_BYTES` (a crafted folder's huge file,
    or a row file linked to /dev/zero, is refused, not read); ValueError naming the file."""
    with open(path, "rb") as f:
        raw = f.read(MAX_RECORD_BYTES + 1)
    if len(raw) > MAX_RECORD_BYTES:
        raise ValueError(f"{path}: larger than {MAX_RECORD_BYTES} bytes: expected a {what} (a small JSON file)")
    return raw


_NUMBER, _COUNT, _TEXT, _FLAG = "a number", "an integer", "a string", "a bool"
_KINDS = {float: _NUMBER, int: _COUNT, str: _TEXT, bool: _FLAG, list[int]: "a list of integers"}
#: The type each value of a row must have, from :class:`StudyRow`.
ROW_TYPES = {key: _KINDS[kind] for key, kind in get_type_hints(StudyRow).items()}


def _typed(value, kind: str) -> bool:
    """Whether ``value`` is of the ``kind`` of :data:`ROW_TYPES` (a bool is no number)."""
    integer = isinstance(value, int) and not isinstance(value, bool)
    if kind == _NUMBER:
        return integer or isinstance(value, float)
    if kind == _COUNT:
        return integer
    if kind == _TEXT:
        return isinstance(value, str)
    if kind == _FLAG:
        return isinstance(value, bool)
    return isinstance(value, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in value)


def read_row(path: pathlib.Path) -> StudyRow:
    """A row file, held to where it lies: a JSON object whose chain is its folder's name and whose index
    is its file's (a row naming another chain, e.g. a path, is refused), each value it holds of its
    :data:`ROW_TYPES` type; ValueError naming the file (and the key)."""
    try:
        row = json.loads(_read_record(path, "row file").decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(
            f"{path}: not a row file ({type(exc).__name__}: {exc}); remove it to solve its point again"
        ) from None
    if not isinstance(row, dict) or row.get("chain") != path.parent.name or row.get("index") != int(path.stem):
        got = (
            f"chain {row.get('chain')!r}, index {row.get('index')!r}"
            if isinstance(row, dict)
            else f"a JSON {type(row).__name__}"
        )
        raise ValueError(f"{path}: expected the row of chain {path.parent.name!r}, index {int(path.stem)}; got {got}")
    for key, kind in ROW_TYPES.items():
        if key in row and not _typed(row[key], kind):
            raise ValueError(f"{path}: {key} must be {kind}; got {json.dumps(row[key])[:80]}")
    return cast(StudyRow, row)


def table_gait_path(out_dir: str | os.PathLike, gait_file: str) -> str:
    """A row's gait file (relative to the study folder, as the row files hold it) as the results table
    names it: relative to the working directory when the folder lies below it (the repository root, for
    a study run from there as the README's commands are), else absolute; "" stays "" (no gait)."""
    if not gait_file:
        return ""
    path = (pathlib.Path(out_dir) / gait_file).absolute()
    here = pathlib.Path.cwd()
    return str(path.relative_to(here)) if path.is_relative_to(here) else str(path)


def write_table(out_dir: str | os.PathLike, chains: list[str] | None = None) -> pathlib.Path:
    """Rebuild DIR/results.csv from the row files (of ``chains``, if given), atomically; its gait_file
    column by :func:`table_gait_path`."""
    rows = collect(out_dir, chains)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        cells = {k: ("" if isinstance(r.get(k), float) and math.isnan(r[k]) else r.get(k)) for k in COLUMNS}
        writer.writerow(dict(cells, gait_file=table_gait_path(out_dir, r.get("gait_file", ""))))
    path = pathlib.Path(out_dir) / "results.csv"
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(buf.getvalue())
    return path


#: The text columns of results.csv; every other column is a number ("" for none: NaN), free_stiffness a bool.
TEXT_COLUMNS = tuple(k for k in COLUMNS if ROW_TYPES[k] == _TEXT)


def read_table(path: str | os.PathLike) -> list[StudyRow]:
    """The rows of a results table (:func:`write_table`) typed by :class:`StudyRow`: numbers as floats (a
    blank NaN), integers as ints, free_stiffness a bool, the rest text; ValueError naming the file for a
    table of other columns."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [
            c
            for c in ("chain", "index", "speed", "stiffness", "status", "criterion")
            if c not in (reader.fieldnames or [])
        ]
        if missing:
            raise ValueError(f"{path}: expected a study results table, it lacks the columns {', '.join(missing)}")
        return [cast(StudyRow, {key: _cell(key, text) for key, text in raw.items()}) for raw in reader]


def _cell(key: str, text: str) -> object:
    """A results.csv cell as its column's :data:`ROW_TYPES` type (a column not of the table: text)."""
    kind = ROW_TYPES.get(key, _TEXT) if key in COLUMNS else _TEXT
    if kind == _FLAG:
        return text == "True"
    if kind == _TEXT:
        return text
    if text == "":
        return math.nan
    return int(text) if kind == _COUNT else float(text)


#: The study folder's record of its runs (a resumed study has several): one entry per run with its
#: start (UTC, ISO 8601), wall time (s), executor, workers, the rows it finished and the machine it ran
#: on (:func:`armswing_mj.study.machine.machine`; runs before 2026-12-18 have none).
TIMING_FILE = "timing.json"


def read_timing(out_dir: str | os.PathLike) -> list[dict]:
    """The runs recorded in a study folder (:data:`TIMING_FILE`; [] if none)."""
    path = pathlib.Path(out_dir) / TIMING_FILE
    if not path.is_file():
        return []
    try:
        runs = json.loads(_read_record(path, "timing file").decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"{path}: not a timing file ({type(exc).__name__}: {exc})") from None
    if not (isinstance(runs, list) and all(isinstance(r, dict) for r in runs)):
        raise ValueError(f"{path}: expected a JSON list of run records (objects); got {json.dumps(runs)[:80]}")
    return runs


def record_run(out: pathlib.Path, entry: dict) -> None:
    """Add a run's entry to the folder's :data:`TIMING_FILE`, atomically."""
    runs = read_timing(out) + [entry]
    with atomic_path(out / TIMING_FILE) as tmp, open(tmp, "w") as f:
        json.dump(runs, f, indent=2)
