"""Two study folders' tables side by side: per point (chain, speed, stiffness; a free stiffness is
the optimum's, so those rows by chain and speed alone) the C, status, arm branch,
iterations and start of each, the relative difference of C, and a verdict.

The verdicts: ``same`` (both converged, C within ``--rtol``, default 1e-6 relative), ``lower`` or
``HIGHER`` (the second folder's C against the first's), ``only first`` / ``only second`` (a point one
folder lacks), and ``UNCONVERGED`` when the second folder's point did not converge where the first's
did. The last lines count each verdict and sum each folder's solver seconds and iterations.

Run: ``python scripts/compare_studies.py docs/study out/study [--rtol 1e-6] [--all]`` (without
``--all`` only the points that are not ``same`` are listed). Exit 0 always: a comparison, not a test.
"""

from __future__ import annotations

import argparse
import collections
import csv
import pathlib
import sys


def read_table(folder: pathlib.Path) -> dict[tuple[str, float, float | None], dict]:
    """The rows of a study folder's results.csv by (chain, speed m/s, stiffness N m/rad); a free
    stiffness is a result, not the point, and stands as None in the key (nan would match only by identity)."""
    path = folder / "results.csv"
    if not path.is_file():
        raise SystemExit(f"compare_studies: expected a study folder with results.csv; got {str(folder)!r}")
    with open(path, newline="") as f:
        return {
            (r["chain"], float(r["speed"]), None if r["free_stiffness"] == "True" else float(r["stiffness"])): r
            for r in csv.DictReader(f)
        }


def verdict(first: dict | None, second: dict | None, rtol: float) -> str:
    """The comparison of one point's two rows (see the module docstring)."""
    if first is None:
        return "only second"
    if second is None:
        return "only first"
    ok1, ok2 = first["status"] == "converged", second["status"] == "converged"
    if ok1 and not ok2:
        return "UNCONVERGED"
    if not ok1:
        return "same" if not ok2 else "lower"
    c1, c2 = float(first["criterion"]), float(second["criterion"])
    if abs(c2 - c1) <= rtol * abs(c1):
        return "same"
    return "lower" if c2 < c1 else "HIGHER"


def _start(row: dict | None) -> str:
    return "-" if row is None else row["start"]


def _crit(row: dict | None) -> str:
    """A row's C as an 11-wide cell, ``-`` where it did not converge or is missing."""
    return f"{'-':>11s}" if row is None or row["status"] != "converged" else f"{float(row['criterion']):11.4f}"


def compare(a: dict, b: dict, rtol: float, every: bool) -> list[str]:
    """The comparison's lines: a header, a line a point (all of them with ``every``, else those not
    ``same``), the verdict counts and the two folders' solver totals."""
    header = (
        f"{'chain':22s} {'V':>4s} {'k':>7s} {'C first':>11s} {'C second':>11s} {'rel':>9s} "
        f"{'branch':>17s} {'it':>10s}  verdict  (start first | start second)"
    )
    lines = [header]
    counts: collections.Counter = collections.Counter()
    for key in sorted(set(a) | set(b)):
        r1, r2 = a.get(key), b.get(key)
        v = verdict(r1, r2, rtol)
        counts[v] += 1
        if v == "same" and not every:
            continue
        rel = ""
        if r1 is not None and r2 is not None and "converged" == r1["status"] == r2["status"]:
            rel = f"{float(r2['criterion']) / float(r1['criterion']) - 1:+.2e}"
        branch = f"{(r1 or {}).get('arm_phase', '-') or '-'}/{(r2 or {}).get('arm_phase', '-') or '-'}"
        its = f"{(r1 or {}).get('iterations', '-')}/{(r2 or {}).get('iterations', '-')}"
        k = "free" if key[2] is None else f"{key[2]:.3f}"
        lines.append(
            f"{key[0]:22s} {key[1]:4.1f} {k:>7s} {_crit(r1)} {_crit(r2)} {rel:>9s} {branch:>17s} "
            f"{its:>10s}  {v}  ({_start(r1)} | {_start(r2)})"
        )
    lines.append("; ".join(f"{n} {v}" for v, n in sorted(counts.items())) + f" of {sum(counts.values())} points")
    for name, table in (("first", a), ("second", b)):
        seconds = sum(float(r.get("work_seconds") or 0) for r in table.values())
        iterations = sum(int(r["iterations"] or 0) for r in table.values())
        lines.append(
            f"{name}: {len(table)} points, {iterations} iterations, {seconds:.0f} s of work (the points' work_seconds)"
        )
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("first", type=pathlib.Path)
    parser.add_argument("second", type=pathlib.Path)
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--all", action="store_true", help="list the points that are the same, too")
    args = parser.parse_args(argv)
    print("\n".join(compare(read_table(args.first), read_table(args.second), args.rtol, args.all)))


if __name__ == "__main__":
    sys.exit(main())
