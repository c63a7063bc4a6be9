"""Sweeps over speed with warm starts, results as a CSV table (written atomically)."""

from __future__ import annotations

import csv
import dataclasses
import io
import os
import pathlib
from collections.abc import Callable, Sequence

import numpy as np

from armswing_mj.atomic import atomic_path
from armswing_mj.gaitfile import speed_tag, write_gait
from optim.export import gait_from_result
from optim.guess import initial_guess
from optim.pipeline import warm_start
from optim.problem import GaitProblem
from optim.solver import SolveResult, solve


@dataclasses.dataclass(frozen=True)
class SweepRow:
    """One solved (or failed) point of a sweep. Units: m/s, N m/rad, N^2 m s, m, s."""

    mode: str
    speed: float
    stiffness: float
    status: str
    criterion: float
    step_length: float
    step_time: float
    ds_ratio: float
    max_violation: float
    worst_constraint: str  # the constraint group of the largest violation ("" when feasible)
    iterations: int
    evaluations: int
    seconds: float
    start: str  # "warm" or "guess"
    gait_file: str


def parse_range(text: str) -> np.ndarray:
    """``START:STOP:STEP`` (STOP included) or a comma list, as an array; ValueError otherwise."""
    try:
        if ":" in text:
            start, stop, step = (float(p) for p in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError
            return np.round(np.arange(start, stop + step / 2, step), 10)
        return np.array([float(p) for p in text.split(",")])
    except ValueError:
        raise ValueError(f"expected START:STOP:STEP with STEP > 0 and STOP >= START, or a comma list; got {text!r}") from None


def write_csv(path: pathlib.Path, rows: Sequence[SweepRow]) -> None:
    """All rows to ``path`` atomically."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow([f.name for f in dataclasses.fields(SweepRow)])
    for r in rows:
        writer.writerow(dataclasses.astuple(r))
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(buf.getvalue())


def _row(problem: GaitProblem, result: SolveResult, start: str, gait_file: str) -> SweepRow:
    m = result.evaluation.motion
    return SweepRow(problem.layout.mode, problem.speed, problem.biped.stiffness, result.status.value,
                    result.criterion, m.step_length, m.step_time, m.ds_time / m.step_time, result.max_violation,
                    max(result.violations, key=result.violations.get) if result.max_violation > 0 else "",
                    result.iterations, result.evaluations, round(result.seconds, 3), start, gait_file)


def speed_sweep(mode: str, speeds: Sequence[float], *, stiffness: float = 0.0, out_dir: str | os.PathLike | None = None,
                progress: Callable[[SweepRow], None] | None = None, **solver_options) -> list[SweepRow]:
    """Solve ``mode`` at each speed in order, warm-starting from the last converged gait.

    A failed warm start is retried from the default guess; a speed where both
    fail is a row with its status, and the sweep goes on. With ``out_dir``,
    each converged gait is saved as ``MODE_V.npz`` and the table as
    ``sweep_MODE.csv`` after every row.
    """
    rows: list[SweepRow] = []
    last = None
    out = pathlib.Path(out_dir) if out_dir is not None else None
    for speed in speeds:
        problem = GaitProblem(mode, float(speed), stiffness=stiffness)
        attempts = []
        if last is not None:
            attempts.append(("warm", warm_start(last, problem)))
        attempts.append(("guess", initial_guess(problem.biped, problem.layout, problem.speed)))
        for start, x0 in attempts:
            result = solve(problem, x0, **solver_options)
            if result.converged:
                break
        gait_file = ""
        if result.converged:
            last = gait_from_result(problem, result)
            if out is not None:
                gait_file = str(write_gait(out / f"{mode}_{speed_tag(problem.speed)}.npz", last))
        rows.append(_row(problem, result, start, gait_file))
        if progress is not None:
            progress(rows[-1])
        if out is not None:
            write_csv(out / f"sweep_{mode}.csv", rows)
    return rows
