"""The push study (beyond the paper): push robustness of gait files across arm modes, its table,
figure and findings, each finding computed from the table.

Each gait file is walked under the phase-synchronised controller and pushed at every phase and
direction of :mod:`armswing_mj.walk.push`; active-arm gaits are also walked with the shoulders'
feedback off (their feedforward torques only), which asks whether the arms' own reaction to a push
adds to the robustness. The gaits are spread over a process pool, one gait per task.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Callable, Sequence

import numpy as np

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.study.pool import map_tasks
from armswing_mj.study.storage import read_csv, write_csv
from armswing_mj.study.tally import findings_section
from armswing_mj.walk.control import GainSchedule
from armswing_mj.walk.push import DIRECTIONS, MAX_IMPULSE, PHASES, PUSH_DURATION, RESOLUTION, STEPS_AFTER, robustness

COLUMNS = (
    "gait_file",
    "mode",
    "speed",
    "stiffness",
    "arm_feedback",
    "phase",
    "direction",
    "max_impulse",
    "min_failing",
    "recovery",
    "status",
    "walks",
)
#: Relative differences of the mean largest impulse below this are called "no difference".
SAME = 0.05


#: The arm configurations compared, in the figure's order: a passive gait with a spring is the study's
#: passive gait at the best k of its speed's scan (docs/robustness.md).
ROLES = ("bound", "active", "active, arm feedback off", "passive, k = 0", "passive, best k of the scan")


def _role(row: dict) -> str:
    if row["mode"] == "passive":
        return ROLES[4] if row["stiffness"] else ROLES[3]
    return ROLES[2] if row["arm_feedback"] == "off" else row["mode"]


def _task(path: str, cases: list, arm_feedback: str) -> list[dict]:
    gait = load_gait(path)
    schedule = GainSchedule(shoulder=(0.0, 0.0)) if arm_feedback == "off" else GainSchedule()
    feedback = arm_feedback if gait.arms.actuated_shoulders else "-"
    rows = []
    for r in robustness(gait, cases, schedule=schedule):
        rows.append(
            {
                "gait_file": path,
                "mode": gait.mode,
                "speed": gait.speed,
                "stiffness": gait.stiffness,
                "arm_feedback": feedback,
                "phase": r.phase,
                "direction": r.direction,
                "max_impulse": r.max_impulse,
                "min_failing": r.min_failing,
                "recovery": r.recovery,
                "status": r.status,
                "walks": r.walks,
            }
        )
    return rows


def run_push_study(
    paths: Sequence[str | os.PathLike],
    *,
    phases: Sequence[str] = tuple(PHASES),
    directions: Sequence[str] = tuple(DIRECTIONS),
    arm_feedback: str = "on",
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """Rows of :data:`COLUMNS`, one per gait file, phase and direction (and, for active arms with
    ``arm_feedback`` "both", per shoulder feedback on and off); ``progress(done, total)`` per task."""
    if arm_feedback not in ("on", "off", "both"):
        raise ValueError(f"arm_feedback must be on, off or both; got {arm_feedback!r}")
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")  # before any file is read
    cases = [(ph, d) for ph in phases for d in directions]
    gaits = {str(p): load_gait(p) for p in paths}  # every file checked before any walk
    tasks = [
        (p, fb)
        for p, g in gaits.items()
        for fb in (
            ("on", "off")
            if arm_feedback == "both" and g.arms.actuated_shoulders
            else (arm_feedback if g.arms.actuated_shoulders else "on",)
        )
    ]
    return [
        r
        for rows in map_tasks(_task, [(p, cases, fb) for p, fb in tasks], workers=workers, progress=progress)
        for r in rows
    ]


def write_push_table(path: str | os.PathLike, rows: list[dict]) -> pathlib.Path:
    """The rows as CSV (atomically)."""
    return write_csv(path, COLUMNS, rows)


def read_push_table(path: str | os.PathLike) -> list[dict]:
    """The rows of a push table, numbers as numbers (None where empty)."""
    numbers, counts = ["speed", "stiffness", "max_impulse", "min_failing"], ["recovery", "walks"]
    return read_csv(path, floats=numbers, ints=counts, optional=numbers + counts)


def _groups(rows: list[dict]) -> dict[tuple, list[dict]]:
    """Rows by (speed, role), the roles in :data:`ROLES` order."""
    out: dict[tuple, list[dict]] = {}
    for r in sorted(rows, key=lambda r: ROLES.index(_role(r))):
        out.setdefault((r["speed"], _role(r)), []).append(r)
    return out


def _walks(rows: list[dict]) -> bool:
    """The gait walks unpushed (its cases are not 'falls unpushed')."""
    return all(r["status"] != "falls unpushed" for r in rows)


def _mean(rows: list[dict]) -> float:
    """Mean largest impulse over the cases, N s (a case beyond range counts at MAX_IMPULSE)."""
    return float(np.mean([r["max_impulse"] for r in rows]))


def _name(role: str, rows: list[dict]) -> str:
    return f"{role} (k = {rows[0]['stiffness']:g} N m/rad)" if role == ROLES[4] else role


def findings(rows: list[dict]) -> list[str]:
    """What arm swing does to push robustness here, computed from the table: per speed the mean and the
    worst largest impulse of each arm configuration, arm modes against bound arms, the shoulders' own
    feedback (active arms, on against off), and the harder push direction."""
    groups = _groups(rows)
    lines = []
    for speed in sorted({s for s, _ in groups}):
        lines += _speed_lines(speed, {role: g for (s, role), g in groups.items() if s == speed})
    return lines + _overall_lines([r for r in rows if r["status"] != "falls unpushed"])


def _speed_lines(speed: float, at: dict[str, list[dict]]) -> list[str]:
    """One speed's lines: each configuration's mean and worst largest impulse, arm modes against bound
    arms, and the shoulders' own feedback."""
    parts = [
        f"{_name(role, g)}: mean {_mean(g):.1f} N s, worst {min(r['max_impulse'] for r in g):g} N s"
        if _walks(g)
        else f"{_name(role, g)}: falls without a push"
        for role, g in at.items()
    ]
    lines = [f"V = {speed:g} m/s: " + "; ".join(parts) + "."]
    bound = at.get("bound")
    for role, g in at.items():
        if bound is None or role in ("bound", ROLES[2]) or not (_walks(g) and _walks(bound)):
            continue
        ratio = _mean(g) / _mean(bound)
        verdict = "no difference" if abs(ratio - 1) < SAME else "more robust" if ratio > 1 else "less robust"
        lines.append(
            f"  {_name(role, g)} against bound arms: mean largest impulse x {ratio:.2f}: {verdict} "
            f"(a difference under {SAME:.0%} is called none)."
        )
    on, off = at.get("active"), at.get(ROLES[2])
    if on and off and _walks(on) and not _walks(off):
        lines.append(
            "  the shoulders' own feedback (active arms, on against off): without it the gait falls "
            "unpushed: the arms' feedback is what lets it walk at all."
        )
    elif on and off and _walks(on):
        diff = _mean(on) - _mean(off)
        verdict = (
            "it adds" if diff > SAME * _mean(off) else "it takes away" if diff < -SAME * _mean(off) else "no difference"
        )
        lines.append(
            f"  the shoulders' own feedback (active arms, on against off): {diff:+.1f} N s on the mean "
            f"largest impulse: {verdict}."
        )
    return lines


def _overall_lines(walking: list[dict]) -> list[str]:
    """Over every walking gait: the harder push direction and the most vulnerable instant."""
    lines = []
    forward = [r["max_impulse"] for r in walking if r["direction"] == "forward"]
    backward = [r["max_impulse"] for r in walking if r["direction"] == "backward"]
    if forward and backward:
        lines.append(
            f"Over every walking gait and phase: forward pushes {np.mean(forward):.1f} N s, backward "
            f"{np.mean(backward):.1f} N s on the mean largest impulse: "
            f"{'forward' if np.mean(forward) < np.mean(backward) else 'backward'} pushes are the harder."
        )
    phase_means = {
        ph: np.mean([r["max_impulse"] for r in walking if r["phase"] == ph])
        for ph in PHASES
        if any(r["phase"] == ph for r in walking)
    }
    if phase_means:
        weakest = min(phase_means, key=phase_means.get)
        lines.append(
            f"The most vulnerable instant: {weakest} ({phase_means[weakest]:.1f} N s on the mean; "
            + ", ".join(f"{ph} {v:.1f}" for ph, v in phase_means.items())
            + ")."
        )
    return lines


def plot_push(path: str | os.PathLike, rows: list[dict]) -> pathlib.Path:
    """Largest surviving impulse per phase and direction, one bar per arm configuration, a panel per speed."""
    from armswing_mj.viz.figure import _pyplot, save_figure

    plt = _pyplot()
    groups = _groups(rows)
    speeds = sorted({s for s, _ in groups})
    labels = [role for role in ROLES if any(role == r for _, r in groups)]
    cases = list(dict.fromkeys((r["phase"], r["direction"]) for r in rows))
    fig, axes = plt.subplots(len(speeds), 1, figsize=(11, 2.8 * len(speeds) + 0.8), sharex=True, squeeze=False)
    width = 0.8 / max(len(labels), 1)
    colours = plt.get_cmap("tab10")
    for ax, speed in zip(axes[:, 0], speeds):
        for j, label in enumerate(labels):
            g = {(r["phase"], r["direction"]): r for r in groups.get((speed, label), [])}
            if not g:
                continue
            x = np.arange(len(cases)) + (j - (len(labels) - 1) / 2) * width
            values = [g[c]["max_impulse"] if c in g else np.nan for c in cases]
            ax.bar(x, values, width, label=_name(label, list(g.values())), color=colours(j))
            beyond = [i for i, c in enumerate(cases) if c in g and g[c]["status"] == "beyond range"]
            ax.plot(x[beyond], [MAX_IMPULSE] * len(beyond), "k^", ms=4)
        ax.set_ylabel("largest impulse [N s]")
        ax.set_title(f"V = {speed:g} m/s", fontsize=10)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", ncols=3)
    axes[-1, 0].set_xticks(np.arange(len(cases)), [f"{ph}\n{d}" for ph, d in cases], fontsize=7)
    fig.suptitle(
        f"Push robustness: the largest torso impulse ({PUSH_DURATION * 1000:.0f} ms, at the CoM height) "
        f"after which the biped walks {STEPS_AFTER} more steps (bisection to {RESOLUTION:g} N s;\n"
        f"a triangle: still walking at {MAX_IMPULSE:g} N s; no bar: falls without a push, or 0)",
        fontsize=10,
    )
    return save_figure(fig, path)


def write_push_report(
    out: str | os.PathLike, rows: list[dict], *, wall_seconds: float, command: str = "armswing push"
) -> pathlib.Path:
    """``report.md`` of a push study: how it was run (``command``), the findings, and the table."""
    out = pathlib.Path(out)
    lines = [
        "# Push robustness of the optimal gaits (beyond the paper)",
        "",
        f"Produced by `{command}` ({len(rows)} cases, {wall_seconds:.0f} s wall).",
        "",
        (
            "Each gait walks under "
            "the phase-synchronised controller of `armswing_mj/walk/control.py` (feedforward plus joint PD, "
            "the reference clock reset at the toe impact and the heel landing, 1 ms control period, the same "
            "gains for every gait); a horizontal force on the torso at the height of the whole body's centre of "
            f"mass, for {PUSH_DURATION * 1000:.0f} ms, in step 5 (after four steps of settling), at the middle of "
            "double support or 20/50/80% into single support, forward or backward. The largest impulse after "
            f"which the biped still walks {STEPS_AFTER} more steps without falling is found by bisection to "
            f"{RESOLUTION:g} N s in [0, {MAX_IMPULSE:g}] (`armswing_mj/walk/push.py`); recovery is the steps "
            "until the tracking error is back, for good, within 5% of the step before the push. Active arms are "
            "also walked with their shoulders' feedback off (feedforward only)."
        ),
        "",
        *findings_section(findings(rows)),
    ]
    lines += [
        "",
        "![push robustness](push.png)",
        "",
        "## Table",
        "",
        "| gait | arm feedback | phase | direction | largest N s | smallest failing N s | recovery steps | status |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        failing = "" if r["min_failing"] is None else f"{r['min_failing']:g}"
        recovery = "" if r["recovery"] is None else r["recovery"]
        lines.append(
            f"| {r['gait_file']} | {r['arm_feedback']} | {r['phase']} | {r['direction']} | "
            f"{r['max_impulse']:g} | {failing} | {recovery} | {r['status']} |"
        )
    path = out / "report.md"
    with atomic_path(path) as tmp:
        pathlib.Path(tmp).write_text("\n".join(lines) + "\n")
    return path
