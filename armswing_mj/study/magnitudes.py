"""The paper's magnitudes and its whole resonance series against a study's rows (issue 32, deliverable 5):
C and the peak torques at 1 m/s against Fig. 12's axis and Figs. 7 and 16, each peak j = 1-5 of Fig. 12
against eq. 23's k_j and its parity, and Fig. 14's optimal springs above 1.1 m/s. Each a
:class:`armswing_mj.study.verdicts.Finding`, its verdict computed from the rows (and, for the torques,
from the gait files the rows name)."""

from __future__ import annotations

import math
import os
import pathlib

import numpy as np

from armswing_mj.optim.passive_arms import resonance_order
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.physics import Physics, resonance_phase
from armswing_mj.study.grouping import branch_curves, converged_rows, speed_chains
from armswing_mj.study.rows import amplitude_peaks
from armswing_mj.study.storage import StudyRow
from armswing_mj.study.verdicts import NOT_SCANNED, Finding, verdict

#: Fig. 12's C axis at 1 m/s, N^2 m s.
PAPER_C = (1500.0, 2000.0)
#: Fig. 12's arm amplitude axis, deg (from 0).
PAPER_AMPLITUDE = 60.0
#: The paper's step at 1 m/s, s: its first peak k = 4.8 N m/rad is j = 1 of eq. 23 at this T (docs/spec.md).
PAPER_STEP_TIME = 0.428
#: The torque axes of Figs. 7 and 16 (the largest |tau| of a joint over the stride), N m.
PAPER_TORQUE = (100.0, 150.0)
#: The orders of Fig. 12's amplitude peaks the findings table judges (eq. 23: 2T = j To(k)).
ORDERS = (1, 2, 3, 4, 5)
#: A peak stands for the law's k_j when its k is within this fraction of it (and 2T/To(k) of j).
K_TOLERANCE = 0.10
#: Fig. 14: above this speed the paper's optimal springs swing the arms in phase, with k above
#: :data:`FIG14_STIFFNESS` (below it, opposite and below it), m/s and N m/rad.
FIG14_SPEED = 1.1
FIG14_STIFFNESS = 10.0
#: The leg joints' actuator name prefixes (the shoulders' are reported apart).
LEGS = ("hip", "knee", "ankle")


def _at_1(chains) -> dict[str, StudyRow]:
    """Each speed chain's converged row at 1 m/s."""
    return {
        name: r for name, rs in speed_chains(chains).items() for r in converged_rows(rs) if abs(r["speed"] - 1.0) < 1e-9
    }


def peak_torques(row: StudyRow, folder: str | os.PathLike | None = None) -> dict[str, float]:
    """The largest |tau| over the step of the row's gait file, N m: ``legs`` (hip, knee, ankle) and, where
    actuated, ``shoulders``. The file is ``folder / gait_file`` (a row file's path, relative to its study
    folder), or without a folder the path as a results table holds it (relative to the working directory,
    the repository root for a committed study, or absolute)."""
    gait = load_gait(pathlib.Path(folder or "") / row["gait_file"])
    names = Physics.of(gait.mode).actuator_names
    out = {}
    for kind, prefixes in (("legs", LEGS), ("shoulders", ("shoulder",))):
        cols = [i for i, n in enumerate(names) if n.startswith(prefixes)]
        if cols:
            out[kind] = float(np.max(np.abs(gait.tau[:, cols])))
    return out


def criterion_magnitude(chains) -> Finding | None:
    """C at 1 m/s of every speed chain against Fig. 12's 1500-2000 N^2 m s."""
    at_1 = _at_1(chains)
    if not at_1:
        return None
    lo, hi = PAPER_C
    inside = [n for n, r in at_1.items() if lo <= r["criterion"] <= hi]
    text = ", ".join(
        f"{n}: {r['criterion']:.1f} (x{r['criterion'] / lo:.2f} of {lo:g})" for n, r in sorted(at_1.items())
    )
    return Finding(
        f"C at 1 m/s in {lo:g}-{hi:g} N^2 m s (Fig. 12's axis)",
        text + "; why they differ: docs/calibration/report.md",
        verdict(len(inside) == len(at_1), bool(inside)),
    )


def torque_magnitude(chains, folder: str | os.PathLike | None = None) -> Finding | None:
    """The largest |tau| at 1 m/s of every speed chain (its gait file, :func:`peak_torques`) against the
    100-150 N m of Figs. 7, 16."""
    at_1 = {n: r for n, r in _at_1(chains).items() if r.get("gait_file")}
    if not at_1:
        return None
    lo, hi = PAPER_TORQUE
    peaks = {n: peak_torques(r, folder) for n, r in sorted(at_1.items())}
    inside = [n for n, p in peaks.items() if lo <= p["legs"] <= hi]
    text = ", ".join(
        f"{n}: legs {p['legs']:.1f}" + (f", shoulders {p['shoulders']:.1f}" if "shoulders" in p else "")
        for n, p in peaks.items()
    )
    return Finding(
        f"Peak torques at 1 m/s {lo:g}-{hi:g} N m (Figs. 7, 16)",
        text + " N m",
        verdict(len(inside) == len(peaks), bool(inside)),
    )


def scan_peaks(chains) -> list[tuple[str, StudyRow, int]]:
    """Every amplitude peak of every stiffness scan, each branch's curve on its own (a branch continued down
    and up from one optimum is one curve, :func:`armswing_mj.study.grouping.branch_curves`): (curve, row, j)."""
    arm = Physics.of("passive").arm
    out = []
    for name, rs in branch_curves(chains).items():
        for r in amplitude_peaks(converged_rows(rs)):
            out.append((name, r, resonance_order(2 * r["step_time"], arm.period(r["stiffness"]))))
    return out


def resonance_series(chains) -> list[Finding]:
    """One finding per order j of :data:`ORDERS` (Fig. 12: a peak at k_j of eq. 23, odd j opposite, even j in
    phase), over every stiffness scan: the law's k_j from the scans' step at their smallest k (what a scan
    predicts), against each amplitude peak of order j found, with the law's k_j at the peak's own step (the
    optimiser moves T with k; held, the two agree). Reproduced: a peak of order j within
    :data:`K_TOLERANCE` of the k_j of its own step, arms in the parity's phase; partly: a peak of order j
    off it or in the other phase; :data:`NOT_SCANNED`: the k_j of every scan's first step beyond its
    largest k."""
    scans = {n: converged_rows(rs) for n, rs in branch_curves(chains).items()}
    scans = {n: rs for n, rs in scans.items() if rs}
    if not scans:
        return []
    k_j = Physics.of("passive").arm.resonance_k  # eq. 23
    peaks = distinct_peaks(scan_peaks(chains))
    starts: dict[tuple[float, float], list[str]] = {}  # (T, k) of the scans' first points -> the scans
    for n, rs in scans.items():
        t, k = rs[0]["step_time"], rs[0]["stiffness"]
        key = next((s for s in starts if s[1] == k and math.isclose(s[0], t, rel_tol=1e-6)), (t, k))
        starts.setdefault(key, []).append(f"{n} to k = {rs[-1]['stiffness']:g}")
    out = []
    for j in ORDERS:
        phase = resonance_phase(j)
        predicted = "; ".join(
            f"the law's k_{j} = {k_j(t, j):.1f} at T = {t:.3f} s (k = {k:g}; scanned: {', '.join(names)})"
            for (t, k), names in starts.items()
        )
        reached = [
            n for n, rs in scans.items() if rs[-1]["stiffness"] >= k_j(rs[0]["step_time"], j) * (1 - K_TOLERANCE)
        ]
        mine = [(names, r) for names, r, order in peaks if order == j]
        off = {id(r): r["stiffness"] / k_j(r["step_time"], j) - 1 for _, r in mine}
        found = "; ".join(
            f"a peak on {' and '.join(names)} at k = {r['stiffness']:g}, T = {r['step_time']:.3f} s, whose k_{j} is "
            f"{k_j(r['step_time'], j):.1f} ({off[id(r)]:+.1%}): {r['arm_amplitude']:.1f} deg, {r['arm_phase']}, "
            f"C = {r['criterion']:.1f}"
            for names, r in mine
        )
        good = [r for _, r in mine if abs(off[id(r)]) <= K_TOLERANCE and r["arm_phase"] == phase]
        if mine:
            judged = verdict(bool(good), True)
        elif reached:
            judged = verdict(False, False)
            found = (
                f"no peak of order {j} on "
                + ", ".join(reached)
                + ": "
                + "; ".join(_amplitude_near(n, scans[n], j) for n in reached)
            )
        else:
            judged, found = NOT_SCANNED, f"no scan reaches its k_{j}"
        out.append(
            Finding(
                f"Fig. 12 peak j = {j}: an amplitude peak where 2T = {j} To(k) (eq. 23), arms {phase}",
                f"{predicted}; {found}",
                judged,
            )
        )
    return out


def _amplitude_near(name: str, rows: list[StudyRow], order: int) -> str:
    """What a scan's arms did about its k_j (eq. 23, at each point's own step): the largest amplitude of
    its points within :data:`K_TOLERANCE` of their k_j, or the nearest point where none is."""
    arm = Physics.of("passive").arm
    laws = [(r, arm.resonance_k(r["step_time"], order)) for r in rows]
    off = [(r["stiffness"] / k - 1, r, k) for r, k in laws if k > 0]
    near = [r for o, r, _ in off if abs(o) <= K_TOLERANCE]
    if near:
        top = max(near, key=lambda r: r["arm_amplitude"])
        return (
            f"on {name} {len(near)} points within {K_TOLERANCE:.0%} of their k_{order}, the largest amplitude "
            f"{top['arm_amplitude']:.1f} deg at k = {top['stiffness']:g} ({top['arm_phase']}, T = "
            f"{top['step_time']:.3f} s), no local maximum"
        )
    if not off:
        return f"on {name} the law's k_{order} is negative at every point's step (gravity alone is stiffer)"
    o, r, k = min(off, key=lambda x: abs(x[0]))
    return (
        f"on {name} no point within {K_TOLERANCE:.0%} of its k_{order} (the nearest k = {r['stiffness']:g}, "
        f"{o:+.1%} off its k_{order} = {k:.1f}: {r['arm_amplitude']:.1f} deg, "
        f"{r['arm_phase']})"
    )


def distinct_peaks(peaks: list[tuple[str, StudyRow, int]]) -> list[tuple[list[str], StudyRow, int]]:
    """The peaks with the chains that found each: two branches that reach the same optimum show one peak."""
    out: list[tuple[list[str], StudyRow, int]] = []
    for name, r, j in peaks:
        same = next((p for p in out if _same_optimum(p[1], r)), None)
        if same is None:
            out.append(([name], r, j))
        else:
            same[0].append(name)
    return out


def _same_optimum(a: StudyRow, b: StudyRow) -> bool:
    """The same k, and C and T to the solver's tolerance (1e-6 relative)."""
    return a["stiffness"] == b["stiffness"] and all(
        math.isclose(a[key], b[key], rel_tol=1e-6) for key in ("criterion", "step_time")
    )


def optimal_springs_at_speed(chains) -> Finding | None:
    """Fig. 14 above :data:`FIG14_SPEED`: the free-k optima of each chain there, in phase with k above
    :data:`FIG14_STIFFNESS` in the paper."""
    free = {
        n: [r for r in converged_rows(rs) if r["speed"] > FIG14_SPEED]
        for n, rs in speed_chains(chains).items()
        if rs and rs[0].get("free_stiffness")
    }
    free = {n: rs for n, rs in free.items() if rs}
    if not free:
        return None
    rows = [r for rs in free.values() for r in rs]
    like = [r for r in rows if r["arm_phase"] == "in phase" and r["stiffness"] > FIG14_STIFFNESS]
    some = [r for r in rows if r["arm_phase"] == "in phase" or r["stiffness"] > FIG14_STIFFNESS]
    text = "; ".join(
        f"{n}: " + ", ".join(f"{r['speed']:g} m/s k = {r['stiffness']:.2f} {r['arm_phase']}" for r in rs)
        for n, rs in sorted(free.items())
    )
    return Finding(
        f"Optimal springs above {FIG14_SPEED:g} m/s swing the arms in phase with k above {FIG14_STIFFNESS:g} N m/rad "
        "(Fig. 14)",
        text,
        verdict(len(like) == len(rows), bool(some)),
    )


def magnitude_findings(chains, folder: str | os.PathLike | None = None) -> list[Finding]:
    """The rows this module adds to the findings table, in its order (``folder``: :func:`peak_torques`)."""
    out = [f for f in (criterion_magnitude(chains), torque_magnitude(chains, folder)) if f]
    out += resonance_series(chains)
    spring = optimal_springs_at_speed(chains)
    return out + ([spring] if spring else [])
