"""The consistency check on many gaits (issue 12: it passes for every converged committed gait): one
row per gait file with its per-phase figures, the table's findings computed from it, and a report.

Consistency needs no controller and no gains (:mod:`armswing_mj.walk.consistency`), so this table is
cheap beside the validator's walks (about a second a gait) and can cover every committed gait. Each
row keeps the gait's criterion, so a table left behind by a re-optimised gait is told apart.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Callable, Sequence

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.phases import STRUCTURES
from armswing_mj.study.pool import map_tasks
from armswing_mj.study.storage import read_csv, write_csv
from armswing_mj.study.tally import GAIT_COLUMNS, failed_checks, findings_section, per_folder
from armswing_mj.walk.consistency import ConsistencyThresholds, consistency

#: The phases of every gait structure, in order (ds, ss, toe): a gait without one leaves its columns empty.
_PHASES = {p.short: p.key for p in dict.fromkeys(s.phase for st in STRUCTURES.values() for s in st.phases)}
#: Per phase (ds, ss, toe): the relative acceleration defect (of the phase's peak qdd), the constraint
#: forces' rms difference from the gait's ground reactions (m g), the open-loop end-state errors
#: (rad, rad/s) and the first touch of a foot held off the floor (s, empty if none).
PHASE_FIGURES = ("defect", "force_rms", "end_angle_error", "end_rate_error", "first_touch")
COLUMNS = (
    *GAIT_COLUMNS,
    "criterion",
    "consistent",
    "failed_checks",
    *(f"{f}_{short}" for short in _PHASES for f in PHASE_FIGURES),
)


def _task(path: str) -> dict:
    gait = load_gait(path)
    report = consistency(gait)
    row = {
        "gait_file": path,
        "problem": gait.meta.problem or "",
        "mode": gait.mode,
        "speed": gait.speed,
        "stiffness": gait.stiffness,
        "criterion": float(gait.meta.criterion),
        "consistent": report["passed"],
        "failed_checks": " ".join(k for k, c in report["checks"].items() if not c["pass"]),
    }
    for short, name in _PHASES.items():
        f = report["phases"].get(name)
        if f is None:  # not a phase of the gait's structure
            row.update({f"{figure}_{short}": "" for figure in PHASE_FIGURES})
            continue
        row.update(
            {
                f"defect_{short}": f["relative_defect"],
                f"force_rms_{short}": f["force_rms"],
                f"end_angle_error_{short}": f["end_angle_error"],
                f"end_rate_error_{short}": f["end_rate_error"],
                f"first_touch_{short}": "" if f["first_touch"] is None else f["first_touch"],
            }
        )
    return row


def run_consistency(
    paths: Sequence[str | os.PathLike], *, workers: int = 1, progress: Callable[[int, int], None] | None = None
) -> list[dict]:
    """Rows of :data:`COLUMNS`, one per gait file in the order of ``paths``; every file is read before
    any check runs; ``progress(done, total)`` after each gait."""
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    paths = [str(p) for p in paths]
    for p in paths:
        load_gait(p)
    return map_tasks(_task, [(p,) for p in paths], workers=workers, progress=progress)


def write_consistency_table(path: str | os.PathLike, rows: list[dict]) -> pathlib.Path:
    """The rows as CSV (atomically)."""
    return write_csv(path, COLUMNS, rows)


def read_consistency_table(path: str | os.PathLike) -> list[dict]:
    """The rows of a consistency table, numbers and verdicts typed (a first touch None if there was none)."""
    touches = [f"first_touch_{p}" for p in _PHASES]
    figures = [f"{f}_{p}" for p in _PHASES for f in PHASE_FIGURES if f != "first_touch"]
    rows = read_csv(path, flags=["consistent"], optional=[*touches, *figures])
    for r in rows:  # a phase the gait does not have: None
        for c in ("speed", "stiffness", "criterion", *figures, *touches):
            r[c] = None if r.get(c) in (None, "") else float(r[c])
    return rows


def consistency_findings(rows: list[dict]) -> list[str]:
    """The table's findings: how many gaits pass (overall and per folder), the failures by check, and
    the largest figures of each phase (relative defect, force rms, end-state errors) with their gait."""
    if not rows:
        return ["no gaits"]
    th = ConsistencyThresholds()
    n, ok = len(rows), sum(r["consistent"] for r in rows)
    out = [f"Consistency passes for {ok} of {n} gaits ({100 * ok / n:.1f}%)."]
    out += per_folder(rows, "consistent") + failed_checks(rows, "Failed checks (gaits failing each)")
    for short, name in _PHASES.items():
        having = [r for r in rows if r[f"defect_{short}"] not in (None, "")]  # the gaits with this phase
        if not having:
            continue
        worst = {f: max(having, key=lambda r, f=f: r[f"{f}_{short}"]) for f in PHASE_FIGURES[:4]}
        d = worst["defect"]
        out.append(
            f"{name.replace('_', ' ').capitalize()}: largest defect {d[f'defect_{short}']:.4f} of the peak "
            f"acceleration (threshold {th.acceleration_defect:g}; {d['gait_file']}), largest force rms "
            f"{worst['force_rms'][f'force_rms_{short}']:.2g} m g (threshold {th.force_rms:g}), largest "
            f"open-loop end error {worst['end_angle_error'][f'end_angle_error_{short}']:.3g} rad and "
            f"{worst['end_rate_error'][f'end_rate_error_{short}']:.3g} rad/s (reported, not judged)."
        )
    return out


def write_consistency_report(
    out: str | os.PathLike, rows: list[dict], *, wall_seconds: float, command: str = "armswing consistency"
) -> pathlib.Path:
    """``report.md``: how it was run, the findings, and every gait's figures."""
    how = (
        f"Produced by `{command}` ({len(rows)} gaits, {wall_seconds:.0f} s wall). Per phase, MuJoCo's "
        "forward dynamics with the phase's contacts as equality constraints, driven open loop by the "
        "file's torques (armswing_mj/walk/consistency.py); no controller, no gains."
    )
    lines = ["# Consistency of the committed gaits", "", how, "", *findings_section(consistency_findings(rows))]
    header = (
        "| gait | problem | consistent | defect ds | defect ss | force ds m g | force ss m g "
        "| end ds rad | end ss rad | end ds rad/s | end ss rad/s | failed |"
    )
    lines += ["", "## Every gait", "", header, "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['gait_file']} | {r['problem']} | {'yes' if r['consistent'] else 'no'} | "
            f"{r['defect_ds']:.2g} | {r['defect_ss']:.2g} | {r['force_rms_ds']:.2g} | "
            f"{r['force_rms_ss']:.2g} | {r['end_angle_error_ds']:.2g} | {r['end_angle_error_ss']:.2g} | "
            f"{r['end_rate_error_ds']:.2g} | {r['end_rate_error_ss']:.2g} | {r['failed_checks']} |"
        )
    path = pathlib.Path(out) / "report.md"
    with atomic_path(path) as tmp:
        pathlib.Path(tmp).write_text("\n".join(lines) + "\n")
    return path
