"""One row of a study table per solved (or failed) point, and the range syntax of configs."""

from __future__ import annotations

import math

import numpy as np

from optim.passive_arms import arm_swing
from optim.problem import GaitProblem
from optim.solver import SolveResult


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


def result_row(problem: GaitProblem, result: SolveResult, gait_file: str) -> dict:
    """The table entries of a solve. Units: m/s, N m/rad, N^2 m s, m, s, degrees.

    arm_amplitude: largest |shoulder angle| over the step (NaN for bound arms); arm_phase:
    "opposite", "in phase", "mixed", "still" ("" for bound arms); worst_constraint: the group of
    the largest violation ("" when converged); start: the start the result came from; starts,
    starts_converged, criterion_spread: how many starts ran, converged, and the range of their C.
    """
    m = result.evaluation.motion
    arms = problem.biped.arms
    amplitude, phase = arm_swing(m.qpos[:, arms]) if arms.size else (math.nan, "")
    worst = "" if result.converged else max(result.violations, key=result.violations.get)
    feasible = [s["criterion"] for s in result.starts if s["status"] == "converged"]
    return {"mode": problem.layout.mode, "speed": problem.speed, "stiffness": m.stiffness,
            "status": result.status.value, "criterion": result.criterion, "step_length": m.step_length,
            "step_time": m.step_time, "ds_ratio": m.ds_time / m.step_time, "arm_amplitude": amplitude,
            "arm_phase": phase, "max_violation": result.max_violation, "worst_constraint": worst,
            "iterations": result.iterations, "evaluations": result.evaluations, "seconds": round(result.seconds, 3),
            "start": result.label, "starts": len(result.starts), "starts_converged": len(feasible),
            "criterion_spread": (max(feasible) - min(feasible)) if feasible else math.nan, "gait_file": gait_file}
