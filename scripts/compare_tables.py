"""Whether two CSV tables of the same job hold the same results: a refactor's before and after.

Rows are matched by the ``--key`` columns; every other column is compared, numbers to ``--rtol``
(default 0: identical) and text exactly, but for the ``--ignore`` columns (wall times, absolute paths).
Prints each difference and a count; exit 0 when the tables agree, 1 when they do not.

Run, e.g. for the consistency of every committed gait under two commits::

    python scripts/compare_tables.py before/consistency.csv after/consistency.csv --key gait_file
    python scripts/compare_tables.py before/results.csv after/results.csv --key chain index \\
        --ignore seconds work_seconds gait_file config_hash
"""

from __future__ import annotations

import argparse
import csv
import math
import pathlib
import sys


def _rows(path: pathlib.Path, key: list[str]) -> dict[tuple[str, ...], dict[str, str]]:
    if not path.is_file():
        raise SystemExit(f"compare_tables: expected a CSV table, got {str(path)!r}")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    missing = [k for k in key if rows and k not in rows[0]]
    if missing:
        raise SystemExit(f"compare_tables: {path} has no column {', '.join(missing)}")
    return {tuple(r[k] for k in key): r for r in rows}


def _same(a: str, b: str, rtol: float) -> bool:
    try:
        x, y = float(a), float(b)
    except ValueError:
        return a == b
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    return x == y or abs(x - y) <= rtol * max(abs(x), abs(y))


def compare(first: pathlib.Path, second: pathlib.Path, key: list[str], ignore: set[str], rtol: float) -> list[str]:
    """The differences of two tables, one line each (none: they agree)."""
    a, b = _rows(first, key), _rows(second, key)
    out = [f"only in {first}: {k}" for k in a.keys() - b.keys()] + [
        f"only in {second}: {k}" for k in b.keys() - a.keys()
    ]
    for k in sorted(a.keys() & b.keys()):
        for column in a[k]:
            if column in ignore or column in key:
                continue
            if column not in b[k]:
                out.append(f"{k}: column {column} only in {first}")
            elif not _same(a[k][column], b[k][column], rtol):
                out.append(f"{k}: {column} {a[k][column]!r} against {b[k][column]!r}")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("first", type=pathlib.Path)
    parser.add_argument("second", type=pathlib.Path)
    parser.add_argument("--key", nargs="+", required=True, help="the columns that name a row")
    parser.add_argument("--ignore", nargs="*", default=[], help="columns not compared (wall times, paths)")
    parser.add_argument("--rtol", type=float, default=0.0, help="relative tolerance of numbers (default 0)")
    args = parser.parse_args(argv)
    differences = compare(args.first, args.second, args.key, set(args.ignore), args.rtol)
    for line in differences:
        print(line)
    n = len(_rows(args.first, args.key))
    print(f"{n} rows of {args.first} against {args.second}: {len(differences)} differences (rtol {args.rtol:g})")
    return 1 if differences else 0


if __name__ == "__main__":
    sys.exit(main())
