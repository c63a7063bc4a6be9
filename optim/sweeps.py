"""Sweeps over speed or shoulder stiffness with warm starts; results as a CSV table (written atomically)."""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import os
import pathlib
from collections.abc import Callable, Sequence

import numpy as np

from armswing_mj.atomic import atomic_path
from armswing_mj.gaitfile import Gait, speed_tag, write_gait
from optim.export import gait_from_result
from optim.passive_arms import arm_swing
from optim.pipeline import optimize, warm_start
from optim.problem import GaitProblem
from optim.solver import SolveResult, solve


@dataclasses.dataclass(frozen=True)
class SweepRow:
    """One solved (or failed) point of a sweep. Units: m/s, N m/rad, N^2 m s, m, s, degrees."""

    mode: str
    speed: float
    stiffness: float
    status: str
    criterion: float
    step_length: float
    step_time: float
    ds_ratio: float
    arm_amplitude: float  # largest |shoulder angle| over the step, degrees (NaN for bound arms)
    arm_phase: str  # "opposite", "in phase", "mixed", "still" ("" for bound arms)
    max_violation: float
    worst_constraint: str  # the constraint group of the largest violation ("" when feasible)
    iterations: int
    evaluations: int
    seconds: float
    start: str  # where the solve started: "warm", "first" (the sweep's first optimum) or "guess"
    gait_file: str


def parse_range(text: str) -> np.ndarray:
    """``START:STOP:STEP`` (STOP included) or a comma list, as an array; ValueError otherwise."""
    try:
        if ":" in text:
            start, stop, step = (float(p) for p in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError
            values = np.round(np.arange(start, stop + step / 2, step), 10)
        else:
            values = np.array([float(p) for p in text.split(",")])
        if not np.all(np.isfinite(values)):
            raise ValueError
        return values
    except ValueError:
        raise ValueError(f"expected START:STOP:STEP with STEP > 0 and STOP >= START, or a comma list of numbers; "
                         f"got {text!r}") from None


def write_csv(path: str | os.PathLike, rows: Sequence[SweepRow]) -> None:
    """All rows to ``path`` atomically."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow([f.name for f in dataclasses.fields(SweepRow)])
    for r in rows:
        writer.writerow(dataclasses.astuple(r))
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(buf.getvalue())


def result_row(problem: GaitProblem, result: SolveResult, start: str, gait_file: str) -> SweepRow:
    m = result.evaluation.motion
    arms = problem.biped.arms
    amplitude, phase = arm_swing(m.qpos[:, arms]) if arms.size else (math.nan, "")
    worst = "" if result.converged else max(result.violations, key=result.violations.get)
    return SweepRow(problem.layout.mode, problem.speed, m.stiffness, result.status.value, result.criterion,
                    m.step_length, m.step_time, m.ds_time / m.step_time, amplitude, phase, result.max_violation,
                    worst, result.iterations, result.evaluations, round(result.seconds, 3), start, gait_file)


def sweep(mode: str, points: Sequence[tuple[float, float]], *, free_stiffness: bool = False,
          out_dir: str | os.PathLike | None = None, table: str = "sweep.csv", cold_fallback: bool = True,
          progress: Callable[[SweepRow], None] | None = None, **solver_options) -> list[SweepRow]:
    """Solve ``mode`` at each (speed, stiffness) in order, warm-starting from the last converged gait.

    A failed warm start is retried from the sweep's first optimum, then (with
    ``cold_fallback``) from the default guess; a point where all fail is a row with
    its status, and the sweep goes on. With ``out_dir`` every converged gait is saved
    (``MODE_V_kK.npz``) and the table rewritten after every row.
    """
    rows: list[SweepRow] = []
    last: Gait | None = None
    first: Gait | None = None
    out = pathlib.Path(out_dir) if out_dir is not None else None
    for speed, k in points:
        problem = GaitProblem(mode, float(speed), stiffness=float(k), free_stiffness=free_stiffness)
        starts: list[tuple[str, Gait | None]] = []
        if last is not None:
            starts.append(("warm", last))
        if first is not None and first is not last:
            starts.append(("first", first))
        if last is None or cold_fallback:
            starts.append(("guess", None))
        for start, gait in starts:
            if gait is None:
                result = optimize(mode, problem.speed, stiffness=float(k), free_stiffness=free_stiffness,
                                  **solver_options)[1]
            else:
                result = solve(problem, warm_start(gait, problem), **solver_options)
            if result.converged:
                break
        gait_file = ""
        if result.converged:
            last = gait_from_result(problem, result)
            first = first or last
            if out is not None:
                name = f"{mode}_{speed_tag(problem.speed)}_k{result.evaluation.motion.stiffness:g}.npz"
                gait_file = str(write_gait(out / name, last))
        rows.append(result_row(problem, result, start, gait_file))
        if progress is not None:
            progress(rows[-1])
        if out is not None:
            write_csv(out / table, rows)
    return rows


def stiffness_sweep(mode: str, speed: float, stiffnesses: Sequence[float], **kwargs) -> list[SweepRow]:
    """:func:`sweep` over shoulder stiffness at one speed (table ``scan_MODE_V.csv``)."""
    kwargs.setdefault("table", f"scan_{mode}_{speed_tag(speed)}.csv")
    kwargs.setdefault("cold_fallback", False)
    return sweep(mode, [(speed, k) for k in stiffnesses], **kwargs)
