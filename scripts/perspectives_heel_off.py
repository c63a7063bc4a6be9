"""Heel-off against the flat-foot walk over speed (issue 35, deliverable 5 begun: walking's two structures).

For each arm mode and speed: the paper's walk by the default multi-start (``armswing optimize``), then the walk
with heel-off (``--structure heel_off``) nested on that optimum; both gait files, a row each in ``rows.csv``
(status, C, d, T, the toe support's share of single support and foot 1's turn at T), and ``report.md`` with its
findings computed from the rows (:func:`render`): where heel-off lowers C, by how much, and C(active)/C(bound)
for each structure.

Run: ``python scripts/perspectives_heel_off.py --out docs/perspectives/heel_off`` (28 minutes on 2 cores for the
default speeds); ``--speeds 2.2`` adds points to the folder's rows; ``--render`` writes the report again from the rows
alone. Past the walk's speed limit heel-off starts from the walk's guesses (no walk optimum to nest on).
"""

from __future__ import annotations

import argparse
import csv
import pathlib
import time

import numpy as np

from armswing_mj import api
from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.phases import Phase
from armswing_mj.robot.physics import Physics

FIELDS = (
    "mode",
    "speed",
    "structure",
    "status",
    "criterion",
    "step_length",
    "step_time",
    "toe_share",
    "foot_turn_deg",
    "gait_file",
    "seconds",
)
#: A structure lowers C where its C is below the other's by more than this fraction (IPOPT's tolerance).
LOWER = 1e-6


def _row(mode: str, speed: float, structure: str, gait: api.Gait | None, path: str, seconds: float) -> dict:
    if gait is None:
        return dict.fromkeys(FIELDS, "") | {
            "mode": mode,
            "speed": speed,
            "structure": structure,
            "status": "not converged",
            "seconds": f"{seconds:.1f}",
        }
    toe = gait.phase == Phase.TOE
    single = gait.step_time - gait.ds_time
    share = (gait.step_time - gait.t[toe][0]) / single if toe.any() else 0.0
    turn = float(np.degrees(Physics.of(gait.arms).foot_pitch(gait.qpos[-1], 1)))
    return {
        "mode": mode,
        "speed": speed,
        "structure": structure,
        "status": gait.meta.solver["status"],
        "criterion": f"{gait.meta.criterion:.6f}",
        "step_length": f"{gait.step_length:.6f}",
        "step_time": f"{gait.step_time:.6f}",
        "toe_share": f"{share:.6f}",
        "foot_turn_deg": f"{turn:.4f}",
        "gait_file": path,
        "seconds": f"{seconds:.1f}",
    }


def _write_rows(folder: pathlib.Path, rows: list[dict]) -> None:
    """rows.csv, by arm mode (bound first), speed and structure (the walk first)."""
    order = sorted(rows, key=lambda r: (r["mode"] != "bound", float(r["speed"]), r["structure"] != "walk"))
    with atomic_path(folder / "rows.csv") as tmp, open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(order)


def _solve(mode: str, speed: float, structure: str, warm: list, workers: int) -> tuple[api.Gait | None, float]:
    start = time.perf_counter()
    try:
        gait = api.optimize(mode=mode, speed=speed, structure=structure, warm=warm, workers=workers)
    except api.NotConverged:
        gait = None
    return gait, time.perf_counter() - start


def run(folder: pathlib.Path, modes: list[str], speeds: list[float], workers: int) -> list[dict]:
    """Solve every (mode, speed) with both structures; rows.csv after each solve, keeping the rows of the
    points not asked for (a run adds speeds to a folder)."""
    (folder / "gaits").mkdir(parents=True, exist_ok=True)
    asked = {(m, float(v)) for m in modes for v in speeds}
    kept = read_rows(folder) if (folder / "rows.csv").exists() else []
    rows: list[dict] = [r for r in kept if (r["mode"], float(r["speed"])) not in asked]
    for mode in modes:
        for speed in speeds:
            walk, seconds = _solve(mode, speed, "walk", [], workers)
            name = f"gaits/{api.gait_file_name(api.parse_arms(mode), speed)}"
            if walk is not None:
                api.write_gait(folder / name, walk)
            rows.append(_row(mode, speed, "walk", walk, name, seconds))
            _write_rows(folder, rows)
            # nested on the walk's optimum; without one, heel-off's multi-start solves the walk again and starts
            # from its guesses
            heel, seconds = _solve(mode, speed, "heel_off", [walk] if walk is not None else [], workers)
            name = f"gaits/{api.gait_file_name(api.parse_arms(mode), speed, structure='heel_off')}"
            if heel is not None:
                api.write_gait(folder / name, heel)
            rows.append(_row(mode, speed, "heel_off", heel, name, seconds))
            _write_rows(folder, rows)
            print(f"{mode} {speed:g} m/s: walk {rows[-2]['criterion']}, heel-off {rows[-1]['criterion']}", flush=True)
    return rows


def read_rows(folder: pathlib.Path) -> list[dict]:
    with open(folder / "rows.csv", newline="") as f:
        return list(csv.DictReader(f))


def findings(rows: list[dict]) -> list[str]:
    """The findings of the rows, one line each: where heel-off lowers C (by how much) for each arm mode, and
    C(active)/C(bound) of each structure over speed."""
    solved = {
        (r["mode"], float(r["speed"]), r["structure"]): r for r in rows if r["status"] == "converged" and r["criterion"]
    }
    lines = []
    for mode in dict.fromkeys(r["mode"] for r in rows):
        pairs = sorted(
            (v, float(solved[(mode, v, "walk")]["criterion"]), float(solved[(mode, v, "heel_off")]["criterion"]))
            for (m, v, s) in solved
            if m == mode and s == "walk" and (mode, v, "heel_off") in solved
        )
        beyond = sorted(v for (m, v, s) in solved if m == mode and s == "heel_off" and (mode, v, "walk") not in solved)
        tried = sorted(float(r["speed"]) for r in rows if r["mode"] == mode and r["structure"] == "walk")
        failed = [v for v in tried if (mode, v, "walk") not in solved]
        if failed:
            where = ", ".join(f"{v:g}" for v in failed)
            found = ", ".join(f"{v:g}" for v in beyond) or "none of them"
            lines.append(
                f"- {mode} arms: the walk has no converged optimum at {where} m/s; heel-off has one at {found}"
            )
        lower = [(v, h / w) for v, w, h in pairs if h < w * (1 - LOWER)]
        if lower:
            where = ", ".join(f"{v:g} m/s ({(1 - r) * 100:.1f}% lower)" for v, r in lower)
            lines.append(f"- {mode} arms: heel-off lowers C at {where}; not at the other speeds solved")
        else:
            lines.append(
                f"- {mode} arms: heel-off lowers C at none of the speeds solved ({', '.join(f'{v:g}' for v, _, _ in pairs)} m/s)"
            )
    for structure in ("walk", "heel_off"):
        ratios = [
            (
                v,
                float(solved[("active", v, structure)]["criterion"])
                / float(solved[("bound", v, structure)]["criterion"]),
            )
            for (m, v, s) in sorted(solved)
            if m == "bound" and s == structure and ("active", v, structure) in solved
        ]
        if ratios:
            text = ", ".join(f"{r:.3f} at {v:g} m/s" for v, r in ratios)
            steps = np.diff([r for _, r in ratios])
            if np.all(steps < 0):
                trend = "the arms' benefit grows with speed"
            elif np.all(steps > 0):
                trend = "the arms' benefit shrinks with speed"
            else:
                v, r = min(ratios, key=lambda p: p[1])
                trend = f"not monotone in speed (lowest {r:.3f} at {v:g} m/s)"
            lines.append(f"- {structure}: C(active)/C(bound) {text}: {trend}")
    return lines


def _table_row(r: dict) -> str:
    head = f"| {r['mode']} | {float(r['speed']):g} | {r['structure']} | {r['status']} |"
    if not r["criterion"]:
        return head + " | | | | |"
    values = (r["criterion"], r["step_length"], r["step_time"], r["toe_share"], r["foot_turn_deg"])
    return head + "".join(f" {round(float(v), d) + 0.0:.{d}f} |" for v, d in zip(values, (2, 4, 4, 3, 2)))


def render(folder: pathlib.Path) -> str:
    """report.md from rows.csv alone, and the figure of C over V."""
    rows = read_rows(folder)
    table = [
        "| arms | V m/s | structure | status | C N^2 m s | d m | T s | toe share | foot turn at T deg |",
        "|---" * 9 + "|",
        *(_table_row(r) for r in rows),
    ]
    _figure(folder, rows)
    text = "\n".join(
        [
            "# Heel-off against the flat-foot walk",
            "",
            "The paper's problem (`paper`), bound and active arms: the walk by `armswing optimize`'s default multi-start,",
            "then the walk with heel-off (`--structure heel_off`) nested on it (toe support of no duration, 5% and 20% of",
            "single support as starts). Written by `scripts/perspectives_heel_off.py` from `rows.csv`.",
            "",
            "## Findings",
            "",
            *findings(rows),
            "",
            "## Rows",
            "",
            *table,
            "",
            "![C over V](c_over_v.png)",
            "",
        ]
    )
    with atomic_path(folder / "report.md") as tmp:
        pathlib.Path(tmp).write_text(text)
    return text


def _figure(folder: pathlib.Path, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from armswing_mj.viz.figure import arm_style

    fig, ax = plt.subplots(figsize=(6, 4))
    for mode in dict.fromkeys(r["mode"] for r in rows):
        for structure, line in (("walk", "-"), ("heel_off", "--")):
            pts = sorted(
                (float(r["speed"]), float(r["criterion"]))
                for r in rows
                if r["mode"] == mode and r["structure"] == structure and r["criterion"]
            )
            if pts:
                style = arm_style(mode)
                ax.plot(
                    *zip(*pts), line, marker="o", color=style["color"], label=f"{mode}, {structure.replace('_', '-')}"
                )
    ax.set_xlabel("V (m/s)")
    ax.set_ylabel("C (N$^2$ m s)")
    ax.set_yscale("log")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(folder / "c_over_v.png") as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, required=True)
    parser.add_argument("--modes", default="bound,active")
    parser.add_argument("--speeds", default="1.0,1.5,2.0")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--render", action="store_true", help="write report.md again from rows.csv alone")
    args = parser.parse_args()
    if not args.render:
        speeds = [float(v) for v in args.speeds.split(",")]
        for v in speeds:
            api.check_speed(v)
        run(args.out, args.modes.split(","), speeds, args.workers)
    print(render(args.out))


if __name__ == "__main__":
    main()
