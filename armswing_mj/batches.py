"""The Python face's work over many gaits and studies: ``armswing_mj.study``, ``scan_stiffness``,
``check``, ``consistency``, ``validate``, ``push``, ``figures``, each with the writer of its outputs.

Re-exported by :mod:`armswing_mj.api` (use it from there). Each job returns its rows (dicts, one per gait
file or study point, the columns of the table it writes); each ``write_*`` writes a job's files into its
folder and returns :class:`Outputs`: the paths written and the findings computed from the rows.
``progress`` is called with ``(done, total)`` gait files, or a study's
:class:`~armswing_mj.study.progress.StudyProgress`.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from armswing_mj.robot.gaitfile import Gait

if TYPE_CHECKING:
    from armswing_mj.study.config import StudyConfig

PathLike = str | os.PathLike[str]
GaitProgress = Callable[[int, int], None] | None


@dataclasses.dataclass(frozen=True)
class Outputs:
    """What a job's writer wrote (paths) and the findings it computed from the rows (lines of text)."""

    paths: list[pathlib.Path]
    findings: list[str]


def load_study_config(path: PathLike | None = None, *, quick: bool = False, limits: dict | None = None) -> StudyConfig:
    """A study configuration (JSON, checked whole: a misspelt key names the file and the key), or the
    default (the paper's study) or the quick one; ``limits`` (the keys of ``OPEN_LIMITS``) set on every
    chain, over its own."""
    from armswing_mj.study.config import load_config

    return load_config(path, quick=quick, limits=limits)


def study(
    config: dict | StudyConfig,
    out: PathLike,
    *,
    executor: str = "local",
    workers: int = 2,
    scheduler: str | None = None,
    restart: bool = False,
    progress: Callable | None = None,
) -> list[dict]:
    """Run (or resume) a study into ``out``: its chains of warm-started solves, every gait replayed; the rows
    of ``results.csv`` (docs/spec.md section 5). StudyFailed if a chain failed (the others finished),
    StudyInterrupted on Ctrl-C or SIGTERM (the finished rows kept)."""
    from armswing_mj.study.execute import run_study

    return run_study(
        config, out, executor=executor, workers=workers, scheduler=scheduler, restart=restart, progress=progress
    )


def write_study_report(out: PathLike, rows: list[dict]) -> Outputs:
    """``report.md`` and its figures from a study's rows (:func:`study`'s)."""
    from armswing_mj.study.report import write_report

    return Outputs([write_report(out, rows)], [])


def scan_config(
    *, mode: str, speed: float, stiffness: str, problem: str = "paper", replay_steps: int = 10
) -> StudyConfig:
    """The one-chain study of a stiffness scan (paper Fig. 12): ``stiffness`` START:STOP:STEP or a,b,c in
    N m/rad (>= 0), parsed once. ValueError for a bad range, before anything runs."""
    from armswing_mj.study.config import StudyConfig

    chain = {"name": f"{mode}_k_scan", "mode": mode, "speeds": str(speed), "stiffness": stiffness}
    return StudyConfig.from_json({"replay_steps": replay_steps, "problem": problem, "chains": [chain]})


def write_scan_outputs(out: PathLike, rows: list[dict], *, mode: str) -> Outputs:
    """``scan.png`` (amplitude and C over k, 2T/To marked) and the amplitude peaks with 2T/To(k) and j."""
    from armswing_mj.robot.physics import Physics
    from armswing_mj.study.findings import peak_lines
    from armswing_mj.viz.plots import plot_stiffness_scan

    path = plot_stiffness_scan(pathlib.Path(out) / "scan.png", rows, period=Physics.of(mode).arm.period)
    return Outputs([path], peak_lines(rows))


def gait_files(paths: Sequence[PathLike]) -> list[pathlib.Path]:
    """The gait files that ``paths`` name (a folder: every ``.npz`` under it, hidden ones skipped); ValueError
    for a missing path or a folder without gaits."""
    from armswing_mj.study.corpus import gait_files as _gait_files

    return _gait_files(paths)


def check(paths: Sequence[PathLike], *, workers: int = 1, progress: GaitProgress = None) -> list[dict]:
    """Audit gait files from their samples alone (:mod:`armswing_mj.walk.audit`: the solver's recorded
    verdict, every law of :mod:`armswing_mj.robot.laws` with MuJoCo's read-outs, the criterion, the
    derivatives, the consistency); a folder in ``paths`` stands for every ``.npz`` under it. One row per
    file (gait_file, sha256, passed, failed, criterion, figures), in order. ValueError for a missing path
    or a bad file, before any audit."""
    from armswing_mj.study.corpus import check_gaits

    return check_gaits(paths, workers=workers, progress=progress)


def write_check_outputs(rows: list[dict], *, manifest: PathLike | None = None, command: str = "") -> Outputs:
    """The audit's findings, and the manifest (every file's sha256 and verdict) if ``manifest`` is given."""
    from armswing_mj.study.corpus import findings, write_manifest

    paths = [write_manifest(manifest, rows, command=command)] if manifest is not None else []
    return Outputs(paths, findings(rows))


def consistency(paths: Sequence[PathLike], *, workers: int = 1, progress: GaitProgress = None) -> list[dict]:
    """The consistency check of each gait file (open loop, the phase's contacts as equality constraints, the
    file's torques; no controller): the rows of ``consistency.csv``."""
    from armswing_mj.study.consistency_table import run_consistency

    return run_consistency(paths, workers=workers, progress=progress)


def write_consistency_outputs(out: PathLike, rows: list[dict], *, wall_seconds: float, command: str) -> Outputs:
    """``consistency.csv`` and ``report.md``."""
    from armswing_mj.study.consistency_table import (
        consistency_findings,
        write_consistency_report,
        write_consistency_table,
    )

    out = pathlib.Path(out)
    table = write_consistency_table(out / "consistency.csv", rows)
    report = write_consistency_report(out, rows, wall_seconds=wall_seconds, command=command)
    return Outputs([table, report], consistency_findings(rows))


def validate(
    paths: Sequence[PathLike],
    *,
    steps: int = 10,
    scales: Sequence[float] = (0.8, 1.0, 1.25),
    controller: str = "wholebody",
    workers: int = 1,
    progress: GaitProgress = None,
) -> list[dict]:
    """Consistency once and walkability once per gain scale of each gait file: the rows of ``validation.csv``."""
    from armswing_mj.study.validation import run_validation

    return run_validation(paths, steps=steps, scales=scales, controller=controller, workers=workers, progress=progress)


def write_validation_outputs(
    out: PathLike, rows: list[dict], *, wall_seconds: float, controller: str, command: str
) -> Outputs:
    """``validation.csv`` and ``report.md``."""
    from armswing_mj.study.validation import findings, write_validation_report, write_validation_table

    out = pathlib.Path(out)
    table = write_validation_table(out / "validation.csv", rows)
    report = write_validation_report(out, rows, wall_seconds=wall_seconds, controller=controller, command=command)
    return Outputs([table, report], findings(rows))


def push(
    paths: Sequence[PathLike],
    *,
    phases: Sequence[str] | None = None,
    directions: Sequence[str] | None = None,
    arm_feedback: str = "on",
    workers: int = 1,
    progress: GaitProgress = None,
) -> list[dict]:
    """Push robustness of each gait file (beyond the paper): per phase and direction the largest impulse it
    survives and its recovery; the rows of ``push.csv``. Phases: keys of
    :data:`armswing_mj.walk.push.PHASES` (default all); directions: forward, backward (default both)."""
    from armswing_mj.study.push import run_push_study
    from armswing_mj.walk.push import DIRECTIONS, PHASES

    return run_push_study(
        paths,
        phases=list(phases or PHASES),
        directions=list(directions or DIRECTIONS),
        arm_feedback=arm_feedback,
        workers=workers,
        progress=progress,
    )


def write_push_outputs(out: PathLike, rows: list[dict], *, wall_seconds: float, command: str) -> Outputs:
    """``push.csv``, ``push.png`` and ``report.md``."""
    from armswing_mj.study.push import findings, plot_push, write_push_report, write_push_table

    out = pathlib.Path(out)
    paths = [
        write_push_table(out / "push.csv", rows),
        plot_push(out / "push.png", rows),
        write_push_report(out, rows, wall_seconds=wall_seconds, command=command),
    ]
    return Outputs(paths, findings(rows))


def figures(gaits: Sequence[Gait], out: PathLike, *, stems: Sequence[str], frames: int = 8) -> Outputs:
    """For at most 4 gaits (``stems`` their names): ``step_strip_STEMS.png`` (one step each as stick
    figures), ``torques_STEMS.png`` (torques over a stride) and ``ground_reactions_STEM.png`` per gait."""
    from armswing_mj.viz.plots import plot_ground_reactions, plot_torque_comparison
    from armswing_mj.viz.sticks import plot_step_strip

    if not 1 <= len(gaits) <= 4 or len(stems) != len(gaits):
        raise ValueError(
            f"figures: expected 1 to 4 gaits (one line style each) with a name each, got "
            f"{len(gaits)} gaits and {len(stems)} names"
        )
    out, name = pathlib.Path(out), "_".join(stems)
    paths = [
        plot_step_strip(out / f"step_strip_{name}.png", list(gaits), frames=frames),
        plot_torque_comparison(out / f"torques_{name}.png", list(gaits)),
    ]
    paths += [plot_ground_reactions(out / f"ground_reactions_{stem}.png", g) for stem, g in zip(stems, gaits)]
    return Outputs(paths, [])
