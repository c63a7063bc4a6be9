"""Why are our C and torques 2.5-3x below the paper's? A hypotheses table at 1 m/s (issue 32, deliverable 2).

Each row is one change to the ``paper`` problem, solved as ``armswing optimize --problem paper --speed 1``
solves (IPOPT, the default multi-start) for bound arms, active arms and passive arms with k = 0: its C, step
length d, step time T, Tds/T, the largest |tau| per joint kind and the limits that bind at the optimum. The
paper's Fig. 12 puts C at 1 m/s in 1500-2000 N^2 m s and its Figs. 7 and 16 the torques at 100-150 N m; the
report says which change brings C or the torques there, or that none does, and the closest.

The row ``criterion per stride`` is no solve: C over a stride (two steps, 2 T) divided by the step length is
2 C of the same optimum (the gait is symmetric), whatever the limits.

Writes ``--out`` (default docs/calibration): ``rows.csv`` and ``run.json`` after every row (a run stopped
midway resumes with ``--resume``: the rows it holds are kept), ``gaits/`` (every converged optimum that passes the
audit) and ``report.md`` (computed from rows.csv; ``--report-only`` rewrites it from the rows). ``--problem``
names the base problem (default ``paper``), recorded in ``run.json``.

Run: ``python scripts/calibrate_magnitudes.py [--modes bound,active,passive] [--rows NAME,...]`` (about 40
minutes on 2 cores for all rows and modes).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import pathlib
import re
import sys
import time

import numpy as np

import armswing_mj as am
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.model import load_model
from armswing_mj.robot.params import PROBLEMS
from armswing_mj.robot.physics import Physics
from armswing_mj.study.binding import binding
from armswing_mj.study.magnitudes import PAPER_C, PAPER_TORQUE
from armswing_mj.walk.audit import audit
from armswing_mj.walk.consistency import consistency

ROOT = pathlib.Path(__file__).resolve().parents[1]
SPEED = 1.0
#: The hypotheses: name -> (limits on top of paper's, samples). The first is the base.
HYPOTHESES: dict[str, tuple[dict, tuple[int, int]]] = {
    "paper as is": ({}, (11, 31)),
    "d held at 0.428 m (T = 0.428 s)": ({"step_length": [0.428, 0.428]}, (11, 31)),
    "d held at 0.5 m": ({"step_length": [0.5, 0.5]}, (11, 31)),
    "joint rate 5 rad/s": ({"joint_speed_max": 5.0}, (11, 31)),
    "joint rate 3 rad/s": ({"joint_speed_max": 3.0}, (11, 31)),
    "no joint rate limit": ({"joint_speed_max": "none"}, (11, 31)),
    "leg torque 100 N m": ({"leg_torque_max": 100.0}, (11, 31)),
    "leg torque 300 N m": ({"leg_torque_max": 300.0}, (11, 31)),
    "clearance 1 cm": ({"clearance": 0.01}, (11, 31)),
    "clearance 2 cm": ({"clearance": 0.02}, (11, 31)),
    "clearance 5 cm": ({"clearance": 0.05}, (11, 31)),
    "Tds/T held at 0.1": ({"ds_ratio": [0.1, 0.1]}, (11, 31)),
    "Tds/T held at 0.2": ({"ds_ratio": [0.2, 0.2]}, (11, 31)),
    "Tds/T held at 0.3": ({"ds_ratio": [0.3, 0.3]}, (11, 31)),
    "mu 0.5": ({"mu": 0.5}, (11, 31)),
    "mu 1.0": ({"mu": 1.0}, (11, 31)),
    "samples doubled (21, 61)": ({}, (21, 61)),
    "joint rate 4 rad/s": ({"joint_speed_max": 4.0}, (11, 31)),
    "clearance 3 cm": ({"clearance": 0.03}, (11, 31)),
    "pair: joint rate 5 rad/s + clearance 2 cm": ({"joint_speed_max": 5.0, "clearance": 0.02}, (11, 31)),
    "pair: d held at 0.428 m + clearance 2 cm": ({"step_length": [0.428, 0.428], "clearance": 0.02}, (11, 31)),
    "pair: d held at 0.428 m + joint rate 5 rad/s": ({"step_length": [0.428, 0.428], "joint_speed_max": 5.0}, (11, 31)),
}
#: The status of a row its run did not reach (the run stopped before it).
NOT_RUN = "not run"
STRIDE = "criterion per stride (2 C of the base)"
#: What the report says of a base problem other than the paper's.
LIMITED_ARMS = {
    "limited_arms": " The base is `limited_arms`, this project's `paper` before issue 32: every shoulder, passive "
    "ones too, within +-60 deg of the torso and 10 rad/s. The faithful `paper` frees the passive shoulders and "
    "bounds an active arm's angle from the vertical (docs/limits.md): these rows are to be solved again on it."
}
#: The arm modes of the rows: bound, active, passive arms without a spring, and passive arms at the first
#: resonance (``passive_resonance``: the spring of the default study's lowest C over its k scans at 1 m/s,
#: :func:`first_resonance`, each row solved from its optimum there alone).
MODES = ("bound", "active", "passive", "passive_resonance")
RESONANCE = "passive_resonance"
STUDY = ROOT / "docs" / "study"


def first_resonance() -> tuple[float, Gait]:
    """k (N m/rad) and gait of the default study's lowest C over its paper-problem k scans at 1 m/s (the
    first resonance, Fig. 12: docs/study/report.md)."""
    from armswing_mj.study.grouping import by_chain, by_problem, converged_rows, scan_groups
    from armswing_mj.study.storage import read_table

    chains = by_problem(by_chain(read_table(STUDY / "results.csv")))["paper"]
    rows = [r for g in scan_groups(chains) for rs in g.values() for r in converged_rows(rs) if r["speed"] == SPEED]
    best = min(rows, key=lambda r: r["criterion"])
    return best["stiffness"], am.load_gait(ROOT / best["gait_file"])


#: The suite's per-phase consistency law: relative defect and force rms below this (tests/test_gaits.py).
CONSISTENCY_LAW = 0.005
COLUMNS = [
    "hypothesis", "mode", "status", "criterion", "step_length", "step_time", "ds_ratio",
    "tau_hip", "tau_knee", "tau_ankle", "tau_shoulder", "binding", "iterations", "seconds", "gait_file",
]  # fmt: skip


def _peak(gait: Gait, kind: str) -> float:
    names = Physics(load_model(gait.arms.mode)).actuator_names
    cols = [i for i, n in enumerate(names) if n.startswith(kind)]
    return float(np.max(np.abs(gait.tau[:, cols]))) if cols else math.nan


def solve(name: str, mode: str, out: pathlib.Path, starts: int, problem: str) -> dict:
    limits, samples = HYPOTHESES[name]
    began = time.perf_counter()
    slug = "".join(c if c.isalnum() else "_" for c in name.lower()).strip("_")
    row = {"hypothesis": name, "mode": mode}
    try:
        arms: dict = {"mode": mode}
        if mode == RESONANCE:
            k, seed = first_resonance()
            arms = {"mode": "passive", "stiffness": k, "warm": (seed,)}
            starts = 0  # the resonance's optimum followed into the row's problem, not another branch's
        gait = am.optimize(
            **arms, speed=SPEED, problem=problem, limits=limits, samples=samples, workers=2, starts=starts
        )
    except am.NotConverged as failed:
        s = failed.result.summary()
        row.update(status=s.get("status", "not converged"), iterations=s.get("iterations", ""), gait_file="")
        row["seconds"] = round(time.perf_counter() - began, 1)
        return row
    row.update(_gait_row(gait), seconds=round(time.perf_counter() - began, 1))
    judged = audit(gait)  # the corpus audit (armswing check): an optimum that fails it is reported, not kept
    phases = consistency(gait)["phases"].values()  # and the suite's consistency law (tests/test_gaits.py)
    defect = max(max(p["relative_defect"], p["force_rms"]) for p in phases)
    if not judged.passed or defect >= CONSISTENCY_LAW:
        failed = judged.failed() + (
            [f"consistency law {defect:.4f} >= {CONSISTENCY_LAW:g}"] if defect >= CONSISTENCY_LAW else []
        )
        row.update(status=f"fails the audit: {', '.join(failed)}", gait_file="")
        return row
    path = out / "gaits" / f"{mode}_{slug}.npz"
    am.write_gait(path, gait)
    row["gait_file"] = str(path.relative_to(out))
    return row


def _gait_row(gait: Gait) -> dict:
    return {
        "status": gait.meta.solver["status"],
        "criterion": gait.meta.criterion,
        "step_length": gait.step_length,
        "step_time": gait.step_time,
        "ds_ratio": gait.ds_time / gait.step_time,
        **{f"tau_{k}": _peak(gait, k) for k in ("hip", "knee", "ankle", "shoulder")},
        "binding": "; ".join(binding(gait)),
        "iterations": gait.meta.solver.get("iterations", ""),
    }


def _float(value: str) -> float:
    try:
        return float(value)
    except ValueError:
        return math.nan


def _leg_peak(row: dict) -> float:
    return max(_float(row[f"tau_{k}"]) for k in ("hip", "knee", "ankle"))


def _mode_finding(mode: str, mine: list[dict]) -> str:
    """One arm mode's finding: the changes that bring C into the paper's range, the leg torques to its, both,
    and the step time against the paper's; else the closest."""
    base = next((r for r in mine if r["hypothesis"] == "paper as is"), None)
    c_in = [r for r in mine if PAPER_C[0] <= _float(r["criterion"]) <= PAPER_C[1]]
    tau_in = [r for r in mine if _leg_peak(r) >= PAPER_TORQUE[0]]
    both = [r for r in c_in if r in tau_in]
    parts = [f"{mode}: paper as is C {_float(base['criterion']):.1f}, legs {_leg_peak(base):.1f} N m" if base else mode]
    if c_in:
        parts.append(
            "C inside the paper's range with "
            + ", ".join(
                f"{r['hypothesis']} ({_float(r['criterion']):.0f}, T {_float(r['step_time']):.3f} s)" for r in c_in
            )
        )
    else:
        closest = min(mine, key=lambda r: abs(math.log(_float(r["criterion"]) / math.sqrt(PAPER_C[0] * PAPER_C[1]))))
        parts.append(
            f"no row brings C into {PAPER_C[0]:g}-{PAPER_C[1]:g}; the closest: {closest['hypothesis']} ({_float(closest['criterion']):.0f})"
        )
    if tau_in:
        parts.append(
            f"leg torques of {PAPER_TORQUE[0]:g} N m or more with "
            + ", ".join(f"{r['hypothesis']} ({_leg_peak(r):.0f})" for r in tau_in)
        )
    else:
        top = max(mine, key=_leg_peak)
        parts.append(
            f"no row brings the leg torques to {PAPER_TORQUE[0]:g} N m; the largest: {top['hypothesis']} ({_leg_peak(top):.0f} N m)"
        )
    parts.append(
        "both with " + ", ".join(r["hypothesis"] for r in both)
        if both
        else "no row brings both C and the torques to the paper's"
    )
    return "- " + "; ".join(parts) + "."


def report(rows: list[dict], run: dict) -> str:
    """report.md from the rows and the run's record (``run.json``: its seconds and problem variant): the
    table, then per arm mode which change brings C into the paper's range and the torques to its, or that
    none does, with the closest."""
    seconds, problem = run.get("seconds"), run.get("problem", "paper")
    lines = [
        "# The paper's magnitudes at 1 m/s: a hypotheses table",
        "",
        "Produced by `python scripts/calibrate_magnitudes.py`"
        + (f" ({len(rows)} rows, {seconds / 60:.0f} min wall)" if seconds else "")
        + f". Each row is one change to the `{problem}` problem at 1 m/s, solved as `armswing optimize` solves "
        "(IPOPT, the default multi-start); C in N^2 m s (eq. 14: per metre of one step), d in m, T in s, "
        "the largest |tau| per joint kind in N m, and the limits the optimum touches (clearance and ZMP not "
        "judged). The paper: C at 1 m/s in "
        f"{PAPER_C[0]:g}-{PAPER_C[1]:g} (Fig. 12), torques up to {PAPER_TORQUE[0]:g}-{PAPER_TORQUE[1]:g} N m "
        "(Figs. 7, 16), T 0.43-0.5 s. `passive_resonance`: passive arms with the spring of the default study's "
        f"first resonance at 1 m/s (k = {first_resonance()[0]:g} N m/rad, the lowest C of its k scans), each row "
        "solved from that optimum alone (as it is and with its arms re-seeded in phase): the resonance followed "
        "into the row's problem." + LIMITED_ARMS.get(problem, ""),
        "",
        "## Findings",
        "",
    ]
    for mode in MODES:
        mine = [r for r in rows if r["mode"] == mode and r["status"] == "converged"]
        if mine:
            lines.append(_mode_finding(mode, mine))
    failed = [
        f"{r['mode']}: {r['hypothesis']} ({r['status']})" for r in rows if r["status"] not in ("converged", NOT_RUN)
    ]
    waiting = [f"{r['mode']}: {r['hypothesis']}" for r in rows if r["status"] == NOT_RUN]
    if waiting:
        lines.append(f"- Not run yet ({len(waiting)} rows; `--resume` solves them): " + "; ".join(waiting) + ".")
    if failed:
        lines.append("- Not converged, or failing the corpus audit (no gait file kept): " + "; ".join(failed) + ".")
    lines += ["", "## Rows", "", "| hypothesis | arms | status | C | d | T | Tds/T | hip | knee | ankle | shoulder | binds |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        cells = [r["hypothesis"], r["mode"], r["status"]]
        for key, fmt in (("criterion", ".1f"), ("step_length", ".3f"), ("step_time", ".3f"), ("ds_ratio", ".3f")):
            v = _float(r.get(key, ""))
            cells.append("" if math.isnan(v) else format(v, fmt))
        for k in ("hip", "knee", "ankle", "shoulder"):
            v = _float(r.get(f"tau_{k}", ""))
            cells.append("" if math.isnan(v) else f"{v:.1f}")
        cells.append(r.get("binding", ""))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default=",".join(MODES), help="arm modes, comma separated (default all)")
    parser.add_argument("--rows", default="", help="hypotheses to solve, comma separated (default all)")
    parser.add_argument("--starts", type=int, default=8, help="cold starts of each solve (default 8)")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "calibration")
    parser.add_argument("--problem", default="paper", choices=tuple(PROBLEMS), help="the base problem (default paper)")
    parser.add_argument("--report-only", action="store_true", help="rewrite report.md from rows.csv")
    parser.add_argument("--resume", action="store_true", help="solve the rows of rows.csv that say 'not run'")
    args = parser.parse_args()
    modes = [m for m in args.modes.split(",") if m]
    names = [n.strip() for n in re.split(r",(?![^()]*\))", args.rows) if n.strip()] or list(HYPOTHESES)
    bad = [m for m in modes if m not in MODES] + [n for n in names if n not in HYPOTHESES]
    if bad:
        sys.exit(
            f"expected modes among {', '.join(MODES)} and rows among {', '.join(HYPOTHESES)}; got {', '.join(bad)}"
        )
    table = args.out / "rows.csv"
    pairs = [(mode, name) for mode in modes for name in names]
    if args.resume:
        if not table.is_file():
            sys.exit(f"expected a table to resume at {table}, found none")
        pairs = [(r["mode"], r["hypothesis"]) for r in csv.DictReader(table.open()) if r["status"] == NOT_RUN]
        if not pairs:
            sys.exit(f"every row of {table} has been run: nothing to resume")
    if args.report_only:
        rows = list(csv.DictReader(table.open()))
        (args.out / "report.md").write_text(report(rows, json.loads((args.out / "run.json").read_text())))
        return
    args.out.mkdir(parents=True, exist_ok=True)
    began, rows = time.perf_counter(), []
    kept, spent = [], 0
    if (args.rows or args.resume) and table.is_file():  # a partial run: the other rows kept, its seconds added
        redone = set(pairs)
        stride_redone = {mode for mode, name in pairs if name == "paper as is"}
        kept = [
            r
            for r in csv.DictReader(table.open())
            if (r["mode"], r["hypothesis"]) not in redone
            and not (r["hypothesis"] == STRIDE and r["mode"] in stride_redone)
        ]
        run = json.loads((args.out / "run.json").read_text())
        if run.get("problem", "paper") != args.problem:
            sys.exit(f"expected --problem {run.get('problem', 'paper')} (the rows of {table}), got {args.problem}")
        spent = run["seconds"]
    for i, (mode, name) in enumerate(pairs, 1):
        row = solve(name, mode, args.out, args.starts, args.problem)
        rows.append(row)
        print(f"[{i}/{len(pairs)}] {mode:8s} {name:34s} {row['status']:14s} "
              f"C {row.get('criterion', float('nan')):8.1f} ({row['seconds']:.0f} s)", flush=True)  # fmt: skip
        if name == "paper as is" and row["status"] == "converged":
            stride = {**row, "hypothesis": STRIDE, "criterion": 2 * row["criterion"], "seconds": 0.0}
            rows.append(stride)
        # the table so far, after every row: a run stopped midway keeps its rows (resume with --resume)
        run = {
            "seconds": spent + round(time.perf_counter() - began),
            "starts": args.starts,
            "problem": args.problem,
        }
        waiting = [{"hypothesis": n, "mode": m, "status": NOT_RUN} for m, n in pairs[i:]]  # kept as 'not run'
        _save(args.out, kept + rows + waiting, run)
    (args.out / "report.md").write_text(report(list(csv.DictReader(table.open())), run))
    print(f"wrote {table} and {args.out / 'report.md'}")


def _save(out: pathlib.Path, rows: list[dict], run: dict) -> None:
    """rows.csv (in the order of MODES and HYPOTHESES) and run.json, each replaced whole."""
    order = {name: i for i, name in enumerate([*HYPOTHESES, STRIDE])}
    rows = sorted(rows, key=lambda r: (MODES.index(r["mode"]), order[r["hypothesis"]]))
    tmp = out / "rows.csv.tmp"
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(out / "rows.csv")
    (out / "run.json").write_text(json.dumps(run) + "\n")


if __name__ == "__main__":
    main()
