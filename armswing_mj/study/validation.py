"""The validator on many gaits: every gait file replayed at several gain scales, its table and its
findings (issue 12: at least 90% of the converged gaits walkable for 10 steps, the verdict the same
at every gain scale for at least 95%), each finding computed from the table.

One task per gait file (consistency once, walkability once per gain scale), spread over a process
pool: the whole-body controller solves a QP per control period in Python, so its walks cannot run
inside ``mujoco.rollout``; its batches run one process per core instead. The table is of one
controller (the report names it): ``controller="joint-pd"`` measures the first validator the same way.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Callable, Sequence

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.study.pool import map_tasks
from armswing_mj.study.storage import read_csv, write_csv
from armswing_mj.study.tally import GAIT_COLUMNS, failed_checks, findings_section, per_folder
from armswing_mj.walk.checks import validate
from armswing_mj.walk.consistency import consistency
from armswing_mj.walk.replay import CONTROLLERS, walkability_run

COLUMNS = (
    *GAIT_COLUMNS,
    "gain_scale",
    "consistent",
    "walkable",
    "steps",
    "steps_completed",
    "failed_checks",
    "tracking_rms",
    "feedback_share",
)
#: The issue's bars: walkable share of the gaits, and share whose verdict is the same at every gain scale.
WALKABLE_BAR, AGREEMENT_BAR = 0.90, 0.95


def _task(path: str, steps: int, scales: Sequence[float], controller: str) -> list[dict]:
    gait = load_gait(path)
    consistent = consistency(gait)["passed"]
    rows = []
    for scale in scales:
        report = validate(gait, walkability_run(gait, steps, gain_scale=scale, controller=controller), steps)
        checks = report["checks"]
        rows.append(
            {
                "gait_file": path,
                "problem": gait.meta.problem or "",
                "mode": gait.mode,
                "speed": gait.speed,
                "stiffness": gait.stiffness,
                "gain_scale": scale,
                "consistent": consistent,
                "walkable": report["passed"],
                "steps": steps,
                "steps_completed": report["steps_completed"],
                "failed_checks": " ".join(k for k, c in checks.items() if not c["pass"]),
                "tracking_rms": checks["tracking_rms"]["value"],
                "feedback_share": checks["feedback_share"]["value"],
            }
        )
    return rows


def run_validation(
    paths: Sequence[str | os.PathLike],
    *,
    steps: int = 10,
    scales: Sequence[float] = (0.8, 1.0, 1.25),
    controller: str = "wholebody",
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict]:
    """Rows of :data:`COLUMNS`, one per gait file and gain scale, in the order of ``paths``, walked under
    ``controller`` (:data:`armswing_mj.walk.replay.CONTROLLERS`); ``progress(done, total)`` after each gait."""
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}; got {controller!r}")
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")  # before any file is read
    if not scales or any(not (isinstance(s, int | float) and s > 0) for s in scales):
        raise ValueError(f"gain scales must be numbers > 0, got {list(scales)!r}")
    paths = [str(p) for p in paths]
    for p in paths:
        load_gait(p)  # every file checked before any walk
    results = map_tasks(_task, [(p, steps, scales, controller) for p in paths], workers=workers, progress=progress)
    return [r for rows in results for r in rows]


def write_validation_table(path: str | os.PathLike, rows: list[dict]) -> pathlib.Path:
    """The rows as CSV (atomically)."""
    return write_csv(path, COLUMNS, rows)


def read_validation_table(path: str | os.PathLike) -> list[dict]:
    """The rows of a validation table, numbers and verdicts typed."""
    return read_csv(
        path,
        floats=["speed", "stiffness", "gain_scale", "tracking_rms", "feedback_share"],
        ints=["steps", "steps_completed"],
        flags=["consistent", "walkable"],
    )


def _by_gait(rows: list[dict]) -> dict[str, dict[float, dict]]:
    out: dict[str, dict[float, dict]] = {}
    for r in rows:
        out.setdefault(r["gait_file"], {})[r["gain_scale"]] = r
    return out


def _folder(path: str) -> str:
    """The collection a gait file belongs to: its folder, without a trailing ``gaits`` (docs/push/scan_0.8)."""
    parent = pathlib.PurePosixPath(path).parent
    return str(parent.parent if parent.name == "gaits" and str(parent) != "gaits" else parent)


def findings(rows: list[dict]) -> list[str]:
    """The validation's findings, computed from its rows: walkable share at gain scale 1 (overall and by
    problem), the failures by check, and the share whose verdict agrees across every gain scale."""
    gaits = _by_gait(rows)
    if not gaits:
        return ["no gaits"]
    out = []
    ones = [g[1.0] for g in gaits.values() if 1.0 in g]
    n = len(ones)
    walkable = sum(r["walkable"] for r in ones)
    share = walkable / n if n else float("nan")
    out.append(
        f"Walkable for {ones[0]['steps'] if ones else 0} steps at gain scale 1: {walkable} of {n} "
        f"gaits ({100 * share:.1f}%), {'at or above' if share >= WALKABLE_BAR else 'below'} the "
        f"{100 * WALKABLE_BAR:.0f}% bar."
    )
    for problem in sorted({r["problem"] for r in ones}):
        sub = [r for r in ones if r["problem"] == problem]
        out.append(f"  {problem or 'unrecorded'} problem: {sum(r['walkable'] for r in sub)} of {len(sub)}.")
    out += per_folder(ones, "walkable", _folder) + failed_checks(
        ones, "Failed checks at gain scale 1 (gaits failing each)"
    )
    scales = sorted({r["gain_scale"] for r in rows})
    full = [g for g in gaits.values() if all(s in g for s in scales)]
    agree = sum(len({g[s]["walkable"] for s in scales}) == 1 for g in full)
    a_share = agree / len(full) if full else float("nan")
    out.append(
        f"Verdict the same at gain scales {', '.join(f'{s:g}' for s in scales)}: {agree} of {len(full)} "
        f"gaits ({100 * a_share:.1f}%), {'at or above' if a_share >= AGREEMENT_BAR else 'below'} the "
        f"{100 * AGREEMENT_BAR:.0f}% bar."
    )
    for s in scales:
        sub = [g[s] for g in full]
        out.append(f"  gain scale {s:g}: {sum(r['walkable'] for r in sub)} of {len(sub)} walkable.")
    inconsistent = sum(not r["consistent"] for r in ones)
    out.append(f"Consistency (open loop, no gains) fails for {inconsistent} of {n} gaits.")
    return out


def write_validation_report(
    out: str | os.PathLike,
    rows: list[dict],
    *,
    wall_seconds: float,
    controller: str = "wholebody",
    command: str = "armswing validate",
) -> pathlib.Path:
    """``report.md``: how it was run, the controller, the findings, and every gait's verdicts."""
    out = pathlib.Path(out)
    gaits = _by_gait(rows)
    scales = sorted({r["gain_scale"] for r in rows})
    lines = [
        "# The validator on the committed gaits",
        "",
        f"Produced by `{command}` ({len(gaits)} gaits x {len(scales)} gain scales, {wall_seconds:.0f} s wall).",
        "",
        f"Walkability controller: {controller}, {CONTROLLERS[controller]}.",
        "",
        *findings_section(findings(rows)),
    ]
    lines += [
        "",
        "## Every gait",
        "",
        "| gait | problem | consistent | " + " | ".join(f"walkable x{s:g}" for s in scales) + " | failed checks (x1) |",
        "|---|---|---|" + "---|" * len(scales) + "---|",
    ]
    for path, g in gaits.items():
        one = g.get(1.0, next(iter(g.values())))
        lines.append(
            f"| {path} | {one['problem']} | {'yes' if one['consistent'] else 'no'} | "
            + " | ".join(("yes" if g[s]["walkable"] else "no") if s in g else "" for s in scales)
            + f" | {one['failed_checks']} |"
        )
    path = out / "report.md"
    with atomic_path(path) as tmp:
        pathlib.Path(tmp).write_text("\n".join(lines) + "\n")
    return path
