"""One row of a study table per solved (or failed) point, and the amplitude peaks of a stiffness scan."""

from __future__ import annotations

import itertools
import math

from armswing_mj.optim.passive_arms import arm_swing
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.result import SolveResult
from armswing_mj.study.storage import StudyRow


def result_row(problem: GaitProblem, result: SolveResult, gait_file: str) -> StudyRow:
    """The table entries of a solve. Units: m/s, N m/rad, N^2 m s, m, s, degrees.

    arm_amplitude: largest |shoulder angle| over the step (NaN for bound arms); arm_phase:
    "opposite", "in phase", "mixed", "still" ("" for bound arms); worst_constraint: the group of
    the largest violation ("" when converged); start: the start the result came from; starts,
    starts_converged, criterion_spread: how many starts ran, converged, and the range of their C.
    """
    m = result.evaluation.motion
    arms = problem.biped.arm_dofs
    amplitude, phase = arm_swing(m.qpos[:, arms]) if arms.size else (math.nan, "")
    worst = "" if result.converged else max(result.violations, key=result.violations.get)
    feasible = [s["criterion"] for s in result.starts if s["status"] == "converged"]
    return {
        "mode": problem.layout.mode,
        "speed": problem.speed,
        "stiffness": m.stiffness,
        "status": result.status.value,
        "criterion": result.criterion,
        "step_length": m.step_length,
        "step_time": m.step_time,
        "ds_ratio": m.ds_time / m.step_time,
        "arm_amplitude": amplitude,
        "arm_phase": phase,
        "max_violation": result.max_violation,
        "worst_constraint": worst,
        "iterations": result.iterations,
        "evaluations": result.evaluations,
        "seconds": round(result.seconds, 3),
        "start": result.label,
        "starts": len(result.starts),
        "starts_converged": len(feasible),
        "criterion_spread": (max(feasible) - min(feasible)) if feasible else math.nan,
        "gait_file": gait_file,
    }


#: Degrees by which an amplitude peak rises above its neighbours on both sides: the amplitudes of
#: neighbouring local optima differ by tenths of a degree, a resonance by tens.
PEAK_PROMINENCE = 1.0


def amplitude_peaks(
    rows: list[StudyRow], tolerance: float = 0.05, prominence: float = PEAK_PROMINENCE
) -> list[StudyRow]:
    """Peaks of the arm amplitude of a stiffness scan's converged rows, in increasing k.

    A peak is a run of neighbouring points whose amplitudes agree to ``tolerance`` degrees (one
    point, or a plateau where the arms meet their range) from which the amplitude falls by at least
    ``prominence`` degrees on both sides before it rises above the run again (a shoulder of 59.3 deg
    beside a 60 deg plateau belongs to its descent); the row of least criterion in the run stands for it.
    """
    ok = sorted((r for r in rows if r["status"] == "converged"), key=lambda r: r["stiffness"])
    amp = [r["arm_amplitude"] for r in ok]

    def falls(side: list[float], top: float) -> bool:
        for a in side:
            if a > top + tolerance:
                return False
            if a < top - prominence:
                return True
        return False

    peaks, i = [], 0
    while i < len(ok):
        j = i
        while j + 1 < len(ok) and abs(amp[j + 1] - amp[i]) <= tolerance:
            j += 1
        if falls(amp[:i][::-1], amp[i]) and falls(amp[j + 1 :], amp[i]):
            peaks.append(min(ok[i : j + 1], key=lambda r: r["criterion"]))
        i = j + 1
    return peaks


#: Two neighbouring optima of a scan whose step times differ by more than this fraction lie on two
#: branches: a predicted resonance k_j(T) between them is jumped over, not met. Measured on the
#: default study's in-phase scan: T jumped from 0.332 to 0.506 s between k = 33.3 and 33.7 N m/rad,
#: k_2(T) lay on either side, and five refinement points (215 s of work) bisected the jump.
STEP_TIME_JUMP = 0.1


def refinement(rows: list[StudyRow], *, resolution: float, peaks: int, resonance_k) -> list[float]:
    """New stiffness values of a scan (N m/rad), rounded to 1e-6: the midpoints between each of the
    first ``peaks`` amplitude peaks and its neighbouring points while they lie more than
    ``resolution`` apart, and the stiffnesses where a predicted resonance k_j(T) (``resonance_k``:
    T -> the k of orders j = 1, 2, ..., eq. 23) meets the scan, interpolated between two points
    whose k lies on either side of k_j(T(k)) and whose step times differ by at most
    :data:`STEP_TIME_JUMP`, unless a point is already within ``resolution``."""
    ks = sorted({r["stiffness"] for r in rows})
    ok = sorted((r for r in rows if r["status"] == "converged"), key=lambda r: r["stiffness"])
    new: set[float] = set()
    for peak in amplitude_peaks(rows)[:peaks]:
        i = ks.index(peak["stiffness"])
        for j in (i - 1, i + 1):
            if 0 <= j < len(ks) and abs(ks[j] - ks[i]) > resolution:
                new.add(round((ks[i] + ks[j]) / 2, 6))
    for a, b in itertools.pairwise(ok):
        if abs(a["step_time"] - b["step_time"]) > STEP_TIME_JUMP * min(a["step_time"], b["step_time"]):
            continue
        for ka, kb in zip(resonance_k(a["step_time"]), resonance_k(b["step_time"])):
            da, db = a["stiffness"] - ka, b["stiffness"] - kb
            if da * db < 0:
                k = round(a["stiffness"] + (b["stiffness"] - a["stiffness"]) * da / (da - db), 6)
                if min(abs(k - x) for x in ks) > resolution:
                    new.add(k)
    return sorted(new)
