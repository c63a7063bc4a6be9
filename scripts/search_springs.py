"""Fig. 14 searched whole (issue 32, deliverable 4): the optimal shoulder spring of passive and active arms at each
speed of the default study's free-k chains, over both arm branches and over k up to 250 N m/rad.

The study's free-k chains find one local optimum per speed (docs/study/: every one in opposite phase, k 4-11).
Here, at each speed V and arm mode, the resonances of eq. 23 at the study's step T(V) give the seeds:
k_j = Is (pi j / T)^2 - m g l for j = 1, 2, ... up to 250 N m/rad. At each k_j, on each branch (opposite,
in phase), the fixed-k problem is solved from the study's free-k optimum at V (its arms re-seeded on the
branch: ``Multistart(branch=...)``), and the free-k problem from that fixed-k optimum (nested: the free k
contains it, so a converged free optimum is at or below it). The optimal spring at V is the least C over
the study's own optimum and every seeded one; its k, phase and C against the study's, and whether the
arms swing in phase above 1.1 m/s with k above 10 (the paper's Fig. 14).

Writes ``--out`` (default docs/springs): ``rows.csv`` (one row per solve, written as it goes; a re-run skips
the rows it holds), ``gaits/`` (every converged free-k optimum that passes the corpus audit and the suite's
consistency law), ``fig_springs.png`` and ``report.md`` (computed from rows.csv; ``--report-only``).

Run: ``python scripts/search_springs.py [--modes passive,active] [--speeds 0.7,1.0]`` (about an hour on 2
cores for both modes and the five speeds).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import os
import pathlib
import sys
import time

import armswing_mj as am
from armswing_mj.optim.export import gait_from_result
from armswing_mj.optim.passive_arms import arm_swing
from armswing_mj.optim.pipeline import Multistart, optimize
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait, load_gait
from armswing_mj.robot.physics import Physics
from armswing_mj.study.magnitudes import FIG14_SPEED, FIG14_STIFFNESS
from armswing_mj.walk.audit import audit
from armswing_mj.walk.consistency import consistency

ROOT = pathlib.Path(__file__).resolve().parents[1]
STUDY = ROOT / "docs" / "study"
MODES = ("passive", "active")
SPEEDS = (0.7, 1.0, 1.3, 1.6, 1.9)
BRANCHES = ("opposite", "in phase")
#: The largest spring searched, N m/rad (the free stiffness's bound, docs/limits.md).
K_MAX = 250.0
#: Two optima within this relative C are the same (the solver's tolerance).
TIE = 1e-6
#: The suite's per-phase consistency law (tests/test_gaits.py).
CONSISTENCY_LAW = 0.005
COLUMNS = [
    "mode", "speed", "seed", "j", "k_seed", "branch", "status", "criterion", "stiffness", "arm_phase",
    "arm_amplitude", "step_time", "fixed_criterion", "fixed_phase", "seconds", "gait_file",
]  # fmt: skip


def study_optimum(mode: str, speed: float) -> Gait:
    """The default study's free-k optimum of ``mode`` at ``speed``."""
    return load_gait(STUDY / "gaits" / f"{mode}_free_k_{speed:.1f}_kfree.npz")


def seeds(step_time: float) -> list[tuple[int, float]]:
    """(j, k_j) of eq. 23 at step time T for k_j in (0, K_MAX]."""
    ks = Physics.of("passive").arm.resonance_stiffness(step_time, K_MAX)
    return [(j, k) for j, k in enumerate(ks, 1) if k > 0]


def _swing(gait: Gait) -> tuple[float, str]:
    return arm_swing(Physics.of(gait.arms).arm_coordinates(gait.qpos))


def _kept(gait: Gait) -> bool:
    """The corpus audit passes and the suite's consistency law holds (what a committed gait must meet)."""
    defect = max(max(p["relative_defect"], p["force_rms"]) for p in consistency(gait)["phases"].values())
    return audit(gait).passed and defect < CONSISTENCY_LAW


def solve_seed(mode: str, speed: float, j: int, k: float, branch: str, out: pathlib.Path) -> dict:
    """The fixed-k optimum at k on ``branch`` from the study's optimum at V, then the free-k one from it."""
    began = time.perf_counter()
    base = study_optimum(mode, speed)
    row: dict = {"mode": mode, "speed": speed, "seed": f"k_{j}", "j": j, "k_seed": round(k, 4), "branch": branch}
    fixed_problem, fixed = optimize(
        Multistart(arms=ArmConfig(mode, k), speed=speed, problem="paper", starts=0, warm=(base,), branch=branch)
    )
    if not fixed.converged:
        row.update(status=f"fixed k {fixed.status.value}", seconds=round(time.perf_counter() - began, 1))
        return row
    fixed_gait = gait_from_result(fixed_problem, fixed)
    row.update(fixed_criterion=fixed.criterion, fixed_phase=_swing(fixed_gait)[1])
    free_problem, free = optimize(
        Multistart(arms=ArmConfig(mode, k, True), speed=speed, problem="paper", starts=0, warm=(fixed_gait,))
    )
    row["seconds"] = round(time.perf_counter() - began, 1)
    if not free.converged:
        row.update(status=f"free k {free.status.value}")
        return row
    gait = gait_from_result(free_problem, free)
    amplitude, phase = _swing(gait)
    row.update(
        status="converged",
        criterion=free.criterion,
        stiffness=gait.stiffness,
        arm_phase=phase,
        arm_amplitude=amplitude,
        step_time=gait.step_time,
    )
    if not _kept(gait):
        row.update(status="fails the audit")
        return row
    path = out / "gaits" / f"{mode}_{speed:.1f}_k{j}_{branch.replace(' ', '_')}_kfree.npz"
    am.write_gait(path, gait)
    row["gait_file"] = str(path.relative_to(out))
    return row


def study_row(mode: str, speed: float, out: pathlib.Path) -> dict:
    gait = study_optimum(mode, speed)
    amplitude, phase = _swing(gait)
    return {
        "mode": mode, "speed": speed, "seed": "study", "j": "", "k_seed": "", "branch": "", "status": "converged",
        "criterion": gait.meta.criterion, "stiffness": gait.stiffness, "arm_phase": phase, "arm_amplitude": amplitude,
        "step_time": gait.step_time, "seconds": 0.0,
        "gait_file": os.path.relpath(STUDY / "gaits" / f"{mode}_free_k_{speed:.1f}_kfree.npz", out),
    }  # fmt: skip


def _float(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def optima(rows: list[dict]) -> dict[tuple[str, float], dict]:
    """(mode, V) -> the converged row of least C (the study's own optimum among them; of rows within
    :data:`TIE` of each other the first, the study's before the seeds')."""
    best: dict[tuple[str, float], dict] = {}
    for r in rows:
        if r["status"] != "converged":
            continue
        key = (r["mode"], _float(r["speed"]))
        if key not in best or _float(r["criterion"]) < _float(best[key]["criterion"]) * (1 - TIE):
            best[key] = r
    return best


def report(rows: list[dict], figure: str | None) -> str:
    """report.md from the rows: per mode and speed the optimal spring found against the study's, and the
    Fig. 14 check above 1.1 m/s."""
    best = optima(rows)
    study = {(r["mode"], _float(r["speed"])): r for r in rows if r["seed"] == "study"}
    solved = [r for r in rows if r["seed"] != "study"]
    ok = [r for r in solved if r["status"] == "converged"]
    lines = [
        "# Fig. 14 searched over both branches and k up to 250 N m/rad",
        "",
        (
            f"Produced by `python scripts/search_springs.py`: {len(solved)} seeded solves ({len(ok)} converged and "
            f"kept), {sum(_float(r['seconds']) for r in solved) / 60:.0f} min of solves. At each speed the study's "
            "free-k optimum and, at each resonance k_j of eq. 23 at its step (k_j <= 250), the fixed-k optimum on each "
            "arm branch and the free-k optimum from it; the optimal spring is the least C of them. C in N^2 m s, k in "
            "N m/rad, the amplitude in degrees."
        ),
        "",
        "## Findings",
        "",
    ]
    for mode in MODES:
        keys = sorted(k for k in best if k[0] == mode)
        if not keys:
            continue
        moved = [k for k in keys if best[k]["seed"] != "study"]
        parts = [
            f"V = {v:g}: k = {_float(best[(m, v)]['stiffness']):.2f}, {best[(m, v)]['arm_phase']}, C = "
            f"{_float(best[(m, v)]['criterion']):.1f}"
            + (
                f" (the study's k = {_float(study[(m, v)]['stiffness']):.2f}, {study[(m, v)]['arm_phase']}, C = "
                f"{_float(study[(m, v)]['criterion']):.1f}; from the seed {best[(m, v)]['seed']} {best[(m, v)]['branch']})"
                if (m, v) in moved and (m, v) in study
                else " (the study's)"
            )
            for m, v in keys
        ]
        above = [best[k] for k in keys if k[1] > FIG14_SPEED]
        like = [r for r in above if r["arm_phase"] == "in phase" and _float(r["stiffness"]) > FIG14_STIFFNESS]
        lines.append(f"- {mode}: " + "; ".join(parts) + ".")
        lines.append(
            f"- {mode} above {FIG14_SPEED:g} m/s, the paper's in phase with k > {FIG14_STIFFNESS:g}: "
            f"{len(like)} of {len(above)} optima"
            + (" (" + ", ".join(f"{_float(r['speed']):g} m/s" for r in like) + ")" if like else "")
            + "."
        )
    failed = [r for r in solved if r["status"] != "converged"]
    if failed:
        lines.append(
            "- Not converged or not kept: "
            + "; ".join(
                f"{r['mode']} {_float(r['speed']):g} m/s {r['seed']} {r['branch']} ({r['status']})" for r in failed
            )
            + "."
        )
    if figure:
        lines += ["", f"![optimal spring over speed]({figure})"]
    lines += [
        "",
        "## Rows",
        "",
        "| arms | V | seed | branch | k seed | status | C | k | phase | amplitude | T | fixed-k C |",
    ]
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        cells = [r["mode"], f"{_float(r['speed']):g}", r["seed"], r["branch"], _num(r["k_seed"], ".2f"), r["status"]]
        cells += [_num(r.get("criterion"), ".1f"), _num(r.get("stiffness"), ".2f"), r.get("arm_phase", "")]
        cells += [
            _num(r.get("arm_amplitude"), ".1f"),
            _num(r.get("step_time"), ".3f"),
            _num(r.get("fixed_criterion"), ".1f"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _num(value, fmt: str) -> str:
    v = _float(value)
    return "" if math.isnan(v) else format(v, fmt)


def figure(rows: list[dict], path: pathlib.Path) -> pathlib.Path:
    """k of every converged free-k optimum over V (marker: phase; filled: the speed's optimum), per mode."""
    from armswing_mj.viz.figure import _pyplot, save_figure

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    best = optima(rows)
    for ax, mode in zip(axes, MODES):
        for r in rows:
            if r["mode"] != mode or r["status"] != "converged":
                continue
            v, k = _float(r["speed"]), _float(r["stiffness"])
            colour = "tab:blue" if r["arm_phase"] == "opposite" else "tab:red"
            filled = best.get((mode, v)) is r
            ax.scatter(v, k, marker="o" if r["seed"] != "study" else "s", s=50 if filled else 25,
                       facecolors=colour if filled else "none", edgecolors=colour)  # fmt: skip
        ax.axhline(FIG14_STIFFNESS, color="0.6", lw=0.8, ls="--")
        ax.axvline(FIG14_SPEED, color="0.6", lw=0.8, ls="--")
        ax.set_title(f"{mode} arms: optimal k (filled), every free-k optimum (open)", fontsize=9)
        ax.set_xlabel("V [m/s]")
        ax.set_yscale("symlog", linthresh=10)
    axes[0].set_ylabel("k [N m/rad]")
    handles = [
        plt.Line2D([], [], ls="", marker="o", mfc="none", mec="tab:blue", label="arms opposite"),
        plt.Line2D([], [], ls="", marker="o", mfc="none", mec="tab:red", label="arms in phase"),
        plt.Line2D([], [], ls="", marker="s", mfc="none", mec="0.3", label="the study's free-k optimum"),
        plt.Line2D([], [], ls="", marker="o", mfc="0.3", mec="0.3", label="the least C at the speed"),
    ]
    axes[1].legend(handles=handles, fontsize=8, loc="lower right")
    for ax in axes:
        ax.set_xlim(min(SPEEDS) - 0.1, max(SPEEDS) + 0.1)
    return save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default=",".join(MODES), help="arm modes, comma separated (default both)")
    parser.add_argument("--speeds", default=",".join(map(str, SPEEDS)), help="speeds, m/s, comma separated")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "springs")
    parser.add_argument("--report-only", action="store_true", help="rewrite report.md and the figure from rows.csv")
    args = parser.parse_args()
    modes = [m for m in args.modes.split(",") if m]
    try:
        speeds = [float(v) for v in args.speeds.split(",") if v]
    except ValueError:
        sys.exit(f"expected --speeds as numbers among {', '.join(map(str, SPEEDS))}; got {args.speeds!r}")
    bad = [m for m in modes if m not in MODES] + [f"{v:g}" for v in speeds if v not in SPEEDS]
    if bad:
        sys.exit(f"expected modes among {', '.join(MODES)} and speeds among {SPEEDS}; got {', '.join(bad)}")
    table = args.out / "rows.csv"
    rows = list(csv.DictReader(table.open())) if table.is_file() else []
    if not args.report_only:
        args.out.mkdir(parents=True, exist_ok=True)
        done = {(r["mode"], _float(r["speed"]), r["seed"], r["branch"]) for r in rows}
        for mode in modes:
            for speed in speeds:
                todo = [study_row(mode, speed, args.out)] if (mode, speed, "study", "") not in done else []
                step = study_optimum(mode, speed).step_time
                for j, k in seeds(step):
                    for branch in BRANCHES:
                        if (mode, speed, f"k_{j}", branch) not in done:
                            todo.append(_Todo(mode, speed, j, k, branch))
                for item in todo:
                    row = item if isinstance(item, dict) else solve_seed(*dataclasses.astuple(item), args.out)
                    rows.append(row)
                    _write(table, rows)
                    print(
                        f"{mode:8s} {speed:4.1f} {row['seed']:6s} {row['branch']:9s} {row['status']:18s} "
                        f"C {_float(row.get('criterion')):9.1f} k {_float(row.get('stiffness')):7.2f} "
                        f"{row.get('arm_phase', '')} ({_float(row.get('seconds')):.0f} s)",
                        flush=True,
                    )
    rows = list(csv.DictReader(table.open()))
    fig = figure(rows, args.out / "fig_springs.png")
    (args.out / "report.md").write_text(report(rows, fig.name))
    print(f"wrote {table}, {fig} and {args.out / 'report.md'}")


@dataclasses.dataclass(frozen=True)
class _Todo:
    mode: str
    speed: float
    j: int
    k: float
    branch: str


def _write(table: pathlib.Path, rows: list[dict]) -> None:
    order = {m: i for i, m in enumerate(MODES)}
    rows.sort(key=lambda r: (order[r["mode"]], _float(r["speed"]), r["seed"] != "study", r["seed"], r["branch"]))
    tmp = table.with_suffix(".tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(table)


if __name__ == "__main__":
    main()
