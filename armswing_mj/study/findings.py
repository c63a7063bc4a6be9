"""The study's findings, computed from its rows: the paper's findings with our numbers and a verdict
(:class:`Finding`), and the passive-arm resonances (eq. 23) (docs/spec.md section 5); the sensitivity to
the open limits and the problem variants: :mod:`armswing_mj.study.sensitivity`. Text only;
:mod:`armswing_mj.study.report` draws and writes."""

from __future__ import annotations

import itertools
import math
import os

import numpy as np

from armswing_mj.optim.passive_arms import resonance_order
from armswing_mj.robot.physics import Physics, resonance_phase
from armswing_mj.study.grouping import (
    best_over_branches,
    continuations,
    continued,
    converged_rows,
    scan_groups,
    scan_label,
    speed_chains,
)
from armswing_mj.study.magnitudes import magnitude_findings
from armswing_mj.study.rows import STEP_TIME_JUMP, amplitude_peaks
from armswing_mj.study.storage import StudyRow
from armswing_mj.study.verdicts import NOT_REPRODUCED, Finding, verdict

PAPER_SPEED_LIMITS = {"bound": 1.65, "active": 2.1}


#: A resonance holds when 2T / To(k) is within this fraction of its order j (eq. 23).
RESONANCE_TOLERANCE = 0.10


#: A free-stiffness optimum counts as at or below the fixed k = 0 one within this relative C (the
#: solver's tolerance; a free k nests the k = 0 problem, so above it is a local optimum).
NESTING_TOLERANCE = 1e-6


def arm_period(stiffness: float) -> float:
    """To(k) of the model's arm, s (eq. 22)."""
    return Physics.of("passive").arm.period(stiffness)


def stride_ratio(row: StudyRow) -> float:
    """2T / To(k) of a row (eq. 23: near an integer j at a resonance)."""
    return 2 * row["step_time"] / arm_period(row["stiffness"])


def peak_lines(rows: list[StudyRow]) -> list[str]:
    """One line per arm-amplitude peak of a stiffness scan: k, amplitude, T, To, 2T/To, j, phase, C."""
    lines = []
    for r in amplitude_peaks(rows):
        period = arm_period(r["stiffness"])
        lines.append(
            f"amplitude peak at k = {r['stiffness']:g} N m/rad: {r['arm_amplitude']:.1f} deg, T = "
            f"{r['step_time']:.3f} s, To = {period:.3f} s, 2T/To = {2 * r['step_time'] / period:.2f} "
            f"(j = {resonance_order(2 * r['step_time'], period)}), arms {r['arm_phase']}, C = {r['criterion']:.1f}"
        )
    return lines


def resonance_lines(chains) -> list[str]:
    """Markdown: the resonances predicted from each stiffness scan's step time at its smallest k
    (k_j = Is (pi j / T)^2 - m g l, eq. 23, within the scanned range), the range of 2T/To(k) its optima
    cover (a peak of order j needs 2T/To = j: the optimiser moves T with k) and every amplitude peak
    found, per scan and, for a scan along several arm branches, of their lower C (:func:`best_over_branches`)."""
    groups = scan_groups(chains)
    if not groups:
        return []
    arm = Physics.of("passive").arm
    lines = ["## Passive-arm resonances (Fig. 12)", ""]
    for group in groups:
        curves = dict(group)
        if len(group) > 1:
            curves["the lower C of " + " and ".join(group)] = best_over_branches(group)
        for name, rs in curves.items():
            ok = sorted(converged_rows(rs), key=lambda r: r["stiffness"])
            if not ok:
                lines.append(f"- {name}: no converged point")
                continue
            top = max(r["stiffness"] for r in rs)
            predicted = ", ".join(
                f"k_{j} = {k:.1f}" for j, k in enumerate(arm.resonance_stiffness(ok[0]["step_time"], top), 1)
            )
            peaks = peak_lines(ok)
            ratios = [stride_ratio(r) for r in ok]
            lines.append(
                f"- {scan_label(name, rs)} (k = {ok[0]['stiffness']:g} to {top:g} N m/rad, {len(ok)} converged; from T = "
                f"{ok[0]['step_time']:.3f} s at k = {ok[0]['stiffness']:g}: {predicted or 'no k_j in range'}; "
                f"along the scan 2T/To(k) = {min(ratios):.2f} to {max(ratios):.2f}"
                f"{''.join('; ' + _jump_clause(*jump) for jump in jumped_resonances(ok))}): "
                + ("; ".join(peaks) if peaks else "no amplitude peak")
            )
    return lines + [""]


def jumped_resonances(ok: list[StudyRow]) -> list[tuple[dict, dict, list[int], bool]]:
    """Where a stiffness scan's optimum jumps across resonances: neighbouring converged rows (in
    increasing k) whose step times differ by more than :data:`armswing_mj.study.rows.STEP_TIME_JUMP` (a
    change of branch, not the step following k) and whose 2T/To(k) straddle orders j of eq. 23, each with
    those orders and whether one side lies within :data:`RESONANCE_TOLERANCE` of one of them (False: the
    scan passes j without meeting it). Both sides within it: the step follows a resonance, no jump."""
    out = []
    for a, b in itertools.pairwise(ok):
        if abs(b["step_time"] - a["step_time"]) > STEP_TIME_JUMP * min(a["step_time"], b["step_time"]):
            lo, hi = sorted(map(stride_ratio, (a, b)))
            orders = [j for j in range(math.floor(lo) + 1, math.ceil(hi)) if lo < j < hi]
            near = [min(abs(lo / j - 1), abs(hi / j - 1)) <= RESONANCE_TOLERANCE for j in orders]
            if orders and not all(abs(x / j - 1) <= RESONANCE_TOLERANCE for j in orders for x in (lo, hi)):
                out.append((a, b, orders, any(near)))
    return out


def _jump_clause(a: dict, b: dict, orders: list[int], met: bool) -> str:
    """A jump of :func:`jumped_resonances` as a clause: "over" j (neither side within 10% of it) or
    "across" it, the step times, the k, 2T/To and C on either side."""
    ratio = [stride_ratio(a), stride_ratio(b)]
    return (
        f"the step jumps {'across' if met else 'over'} j = {', '.join(map(str, orders))} from T = "
        f"{a['step_time']:.3f} to {b['step_time']:.3f} s between k = {a['stiffness']:g} and {b['stiffness']:g} "
        f"(2T/To {ratio[0]:.2f} to {ratio[1]:.2f}, C {a['criterion']:.1f} to {b['criterion']:.1f})"
    )


def _peaks_elsewhere(
    phase: str, parity: str, others: dict[str, list[StudyRow]], ok: list[StudyRow]
) -> tuple[list[str], list[bool]]:
    """The amplitude peaks of ``phase``'s parity on the continuations ``others``: a line each (with C against
    the scan's ``ok`` rows at its k where they reach it), and whether each swings in that phase."""
    lines, matches = [], []
    for other, rs in others.items():
        for r in amplitude_peaks(converged_rows(rs)):
            j = resonance_order(2 * r["step_time"], arm_period(r["stiffness"]))
            if resonance_phase(j) != phase:
                continue
            matches.append(r["arm_phase"] == phase)
            here = (
                f" against {float(np.interp(r['stiffness'], [o['stiffness'] for o in ok], [o['criterion'] for o in ok])):.1f} "
                f"on this curve"
                if ok and ok[0]["stiffness"] <= r["stiffness"] <= ok[-1]["stiffness"]
                else ""
            )
            lines.append(
                f"a peak {parity} on {scan_label(other, rs)}: k = {r['stiffness']:g}: "
                f"{r['arm_amplitude']:.1f} deg, T = {r['step_time']:.3f} s, 2T/To = {stride_ratio(r):.2f} "
                f"(j = {j}), {r['arm_phase']}, C = {r['criterion']:.1f}{here}"
            )
    return lines, matches


def resonance_finding(name: str, ok: list[StudyRow], others: dict[str, list[StudyRow]] | None = None) -> Finding:
    """The Fig. 12 finding of one stiffness scan's converged rows: the first amplitude peak obeys
    2T = j To(k) within 10%, its amplitude is at least twice that at the smallest k, odd-j peaks
    swing in opposite phase and even-j in phase (at least one of each), and C at the first peak
    is below C at the smallest k (the paper: lower). A parity without a peak on the scan may be
    found on ``others`` (continuations of the same speed, mode and problem: the paper's scan is one,
    Sect. 4.3): their peaks of that parity, each with C against the scan's at its k (where the scan
    reaches it, a local optimum when higher)."""
    title = (
        f"Arm amplitude peaks in k where 2T = j To(k); first peak near k = 4.8 with a lower C than k = 0; "
        f"odd j opposite, even j in phase (Fig. 12, {name})"
    )
    peaks = amplitude_peaks(ok)
    if not peaks and not others:
        return Finding(title, "no amplitude peak in the scan", NOT_REPRODUCED)
    ok = sorted(ok, key=lambda r: r["stiffness"])
    text, parity_ok, orders = [] if peaks else ["no amplitude peak on this curve"], True, set()
    for r in peaks:
        period = arm_period(r["stiffness"])
        j = resonance_order(2 * r["step_time"], period)
        orders.add(resonance_phase(j))
        parity_ok &= r["arm_phase"] == resonance_phase(j)
        text.append(
            f"k = {r['stiffness']:g}: {r['arm_amplitude']:.1f} deg, T = {r['step_time']:.3f} s, "
            f"2T/To = {2 * r['step_time'] / period:.2f} (j = {j}), {r['arm_phase']}, C = {r['criterion']:.1f}"
        )
    for phase in sorted({"opposite", "in phase"} - orders):
        jumps = [(a, b, [j for j in js if resonance_phase(j) == phase], met) for a, b, js, met in jumped_resonances(ok)]
        parity = "in phase (even j)" if phase == "in phase" else "in opposite phase (odd j)"
        if peaks:
            text.append(
                f"no peak {parity}"
                + (" on this curve" if others else "")
                + "".join(f"; {_jump_clause(*jump)}" for jump in jumps if jump[2])
            )
        lines, matches = _peaks_elsewhere(phase, parity, others or {}, ok)
        text += lines
        if matches:
            orders.add(phase)
            parity_ok &= all(matches)
    if not peaks:  # the first peak's checks need one on this curve
        return Finding(title, "; ".join(text), verdict(False, bool(orders)))
    first, base = peaks[0], ok[0]
    j = resonance_order(2 * first["step_time"], arm_period(first["stiffness"]))
    ratio_ok = abs(stride_ratio(first) / j - 1) <= RESONANCE_TOLERANCE
    amplitude_ok = first["arm_amplitude"] >= 2 * base["arm_amplitude"]
    lower = first["criterion"] < base["criterion"]
    text.append(
        f"first peak against k = {base['stiffness']:g} ({base['arm_amplitude']:.1f} deg, C = "
        f"{base['criterion']:.1f}): amplitude x{first['arm_amplitude'] / max(base['arm_amplitude'], 1e-9):.1f}, "
        f"C {'lower' if lower else 'higher'}"
    )
    checks = [ratio_ok, amplitude_ok, parity_ok, orders == {"opposite", "in phase"}, lower]
    return Finding(title, "; ".join(text), verdict(all(checks), any(checks)))


def branch_finding(scans: dict[str, list[StudyRow]]) -> Finding | None:
    """Over two or more stiffness scans of one mode, speed and problem (e.g. one per arm branch):
    the lowest C over k and scans against the lowest C at the smallest k; the paper (Fig. 12):
    the first resonance, j = 1 with the arms in opposite phase, gives the lowest C."""
    rows = [r for rs in scans.values() for r in rs]
    if len(scans) < 2 or not rows:
        return None
    k0 = min(r["stiffness"] for r in rows)
    base = min((r for r in rows if r["stiffness"] == k0), key=lambda r: r["criterion"])
    best = min(rows, key=lambda r: r["criterion"])
    period = arm_period(best["stiffness"])
    j = resonance_order(2 * best["step_time"], period)
    text = (
        f"lowest C {best['criterion']:.1f} at k = {best['stiffness']:g} ({best['chain']}: arms {best['arm_phase']}, "
        f"{best['arm_amplitude']:.1f} deg, T = {best['step_time']:.3f} s, 2T/To = {2 * best['step_time'] / period:.2f}, "
        f"j = {j}) against {base['criterion']:.1f} at k = {k0:g} ({base['arm_phase']}, {base['arm_amplitude']:.1f} deg): "
        f"{best['criterion'] / base['criterion'] - 1:+.1%}"
    )
    ok = [
        j == 1,
        best["arm_phase"] == "opposite",
        best["criterion"] < base["criterion"],
        abs(2 * best["step_time"] / period - 1) <= RESONANCE_TOLERANCE,
    ]
    title = (
        "The lowest C over stiffness and arm branches is the first resonance: j = 1, arms in opposite phase (Fig. 12)"
    )
    return Finding(title, text, verdict(all(ok), any(ok)))


def step_time_finding(chains) -> Finding | None:
    """Step time at 1 m/s of each speed chain against the paper's 0.43-0.5 s (Fig. 12, 16)."""
    at_1 = {n: r for n, rs in speed_chains(chains).items() for r in converged_rows(rs) if abs(r["speed"] - 1.0) < 1e-9}
    if not at_1:
        return None
    inside = [n for n, r in at_1.items() if 0.43 <= r["step_time"] <= 0.5]
    text = ", ".join(f"{n}: {r['step_time']:.3f} s" for n, r in sorted(at_1.items()))
    return Finding(
        "Step time at 1 m/s 0.43-0.5 s (Fig. 16: a stride of two steps within 1 s)",
        text,
        verdict(len(inside) == len(at_1), bool(inside)),
    )


def findings(chains, *, folder: str | os.PathLike | None = None) -> list[Finding]:
    """The paper's findings beside ours (:class:`Finding`: claim, figures, verdict), in the report's order;
    ``folder``: where the rows' gait files lie (:func:`armswing_mj.study.magnitudes.peak_torques`)."""
    sc = speed_chains(chains)
    c = {n: {r["speed"]: r["criterion"] for r in converged_rows(rs)} for n, rs in sc.items()}
    groups = _judged_scan_groups(chains)
    out = [f for f in (_active_below_bound(c), _speed_limits(sc), _passive_like_bound(c, sc)) if f]
    out += _scan_findings(chains, groups)
    timing = step_time_finding(chains)
    if timing:
        out.append(timing)
    out += [f for mode in ("active", "passive") if (f := _free_spring_nesting(c, mode))]
    out += _optimal_springs(sc, groups)
    lowest = _lowest_of_all(sc, c)
    return out + ([lowest] if lowest else []) + magnitude_findings(chains, folder)


def _active_below_bound(c: dict[str, dict[float, float]]) -> Finding | None:
    if "bound" not in c or "active" not in c:
        return None
    both = sorted(set(c["bound"]) & set(c["active"]))
    lower = [v for v in both if c["active"][v] < c["bound"][v]]
    ratios = ", ".join(f"{v:g}: {c['active'][v] / c['bound'][v]:.3f}" for v in both)
    judged = verdict(bool(both) and len(lower) == len(both), bool(lower))
    return Finding(
        "Active arms below bound arms at every speed (Fig. 6)", f"C(active)/C(bound) at V = {ratios}", judged
    )


def _speed_limits(sc: dict[str, list[StudyRow]]) -> Finding | None:
    limits = []
    for mode, paper in PAPER_SPEED_LIMITS.items():
        if mode in sc:
            top, why = speed_limit(sc[mode])
            ends = f"the grid ends at {max(r['speed'] for r in sc[mode]):g} m/s"
            limits.append((mode, top, paper, f"first failure limited by {why}" if why else ends))
    if not limits:
        return None
    text = "; ".join(f"{m}: highest converged {v:g} m/s (paper {p}), {w}" for m, v, p, w in limits)
    close = all(abs(v - p) <= 0.15 for _, v, p, _ in limits)
    return Finding("Bound-arm optima stop near 1.65 m/s, active ones reach about 2.1 m/s", text, verdict(close, True))


def _passive_like_bound(c: dict[str, dict[float, float]], sc: dict[str, list[StudyRow]]) -> Finding | None:
    if "passive" not in c or "bound" not in c:
        return None
    both = sorted(set(c["passive"]) & set(c["bound"]))
    diff = [abs(c["passive"][v] / c["bound"][v] - 1) for v in both]
    amp = [r["arm_amplitude"] for r in converged_rows(sc["passive"])]
    return Finding(
        "Passive arms without spring: small amplitude, C close to bound arms",
        f"C(passive) within {max(diff):.1%} of C(bound) at {len(both)} speeds; amplitudes "
        f"{min(amp):.1f} to {max(amp):.1f} deg"
        if both
        else "no common speeds",
        verdict(bool(both) and max(diff) < 0.05 and max(amp) < 30, True),
    )


def _judged_scan_groups(chains) -> list[dict[str, list[StudyRow]]]:
    """The stiffness scans' groups, a continuation judged with the scan it continues (not on its own)."""
    groups = scan_groups(chains)
    attached = {
        n for group in groups if not continued(next(iter(group.values()))) for n in continuations(chains, group)
    }
    return [group for group in groups if not set(group) <= attached]


def _scan_findings(chains, groups: list[dict[str, list[StudyRow]]]) -> list[Finding]:
    """Each scan group's first resonance (Fig. 12), and for a group of two branches which one is lower."""
    out = []
    for group in groups:
        if len(group) == 1:
            ((name, rs),) = group.items()
            out.append(resonance_finding(scan_label(name, rs), converged_rows(rs), continuations(chains, group)))
        else:
            label = "the lower C of " + " and ".join(group)
            out.append(resonance_finding(label, best_over_branches(group), continuations(chains, group)))
            out.append(branch_finding({n: converged_rows(rs) for n, rs in group.items()}))
    return out


def _free_spring_nesting(c: dict[str, dict[float, float]], mode: str) -> Finding | None:
    """A free k contains k = 0: its optimum at or below the fixed-k one at every speed (Fig. 13)."""
    free = f"{mode}_free_k"
    if mode not in c or free not in c:
        return None
    both = sorted(set(c[mode]) & set(c[free]))
    above = [v for v in both if c[free][v] > c[mode][v] * (1 + NESTING_TOLERANCE)]
    text = ", ".join(f"{v:g}: {c[free][v] / c[mode][v]:.3f}" for v in both)
    return Finding(
        (
            f"{mode.capitalize()} arms with a free spring at or below {mode} arms without, at every speed "
            "(the free-k problem contains k = 0; Fig. 13)"
        ),
        f"C({free})/C({mode}) at V = {text}" + (f"; above at {', '.join(f'{v:g}' for v in above)}" if above else "")
        if both
        else "no common speeds",
        verdict(bool(both) and not above, bool(both) and len(above) < len(both)),
    )


def _optimal_springs(sc: dict[str, list[StudyRow]], groups: list[dict[str, list[StudyRow]]]) -> list[Finding]:
    """The free-k optimum at a scanned speed against the scan's every k (Fig. 14 against Fig. 12)."""
    out = []
    scans = [scan for group in groups if (scan := [r for rs in group.values() for r in converged_rows(rs)])]
    for name, rows in sc.items():
        free_rows = [r for r in converged_rows(rows) if r.get("free_stiffness")]
        for scan in scans:
            at = [r for r in free_rows if r["mode"] == scan[0]["mode"] and abs(r["speed"] - scan[0]["speed"]) < 1e-9]
            if not at:
                continue
            free, best = at[0], min(scan, key=lambda r: r["criterion"])
            below = free["criterion"] <= best["criterion"] * (1 + NESTING_TOLERANCE)
            out.append(
                Finding(
                    (
                        f"The optimal spring of {free['mode']} arms at {free['speed']:g} m/s is the first resonance "
                        "(Fig. 14 against Fig. 12): the free-k optimum at or below every k of the scan"
                    ),
                    f"{name}: k = {free['stiffness']:.2f}, arms {free['arm_phase']}, C = {free['criterion']:.1f}; "
                    f"the scan's lowest C {best['criterion']:.1f} at k = {best['stiffness']:g} (arms "
                    f"{best['arm_phase']})" + ("" if below else ": the free-k optimum is a local one"),
                    verdict(below, False),
                )
            )
    return out


def _lowest_of_all(sc: dict[str, list[StudyRow]], c: dict[str, dict[float, float]]) -> Finding | None:
    """Which arm mode has the lowest C at each speed every chain reaches (Fig. 13, 18)."""
    if not any(sc[n][0].get("free_stiffness") for n in sc):
        return None
    speeds = sorted(set.intersection(*[set(c[n]) for n in c]))
    winners = [min(c, key=lambda n: c[n][v]) for v in speeds]
    text = ", ".join(f"{v:g}: {w}" for v, w in zip(speeds, winners))
    judged = verdict(
        bool(winners) and all(w == "active_free_k" for w in winners),
        bool(winners) and all(w.startswith("active") for w in winners),
    )
    return Finding("Active arms with spring lowest of all (Fig. 13, 18)", f"lowest C per speed: {text}", judged)


#: A setting reproduces the paper's speed limits when both are within this of the paper's, m/s.
SPEED_LIMIT_TOLERANCE = 0.1


def speed_limit(rows: list[StudyRow]) -> tuple[float, str]:
    """The highest converged speed of a speed chain (m/s), and the worst constraint group of the first
    failure above it ("" if none failed above; "n/a" if none converged)."""
    ok = [r["speed"] for r in converged_rows(rows)]
    if not ok:
        return math.nan, "n/a"
    above = [r for r in rows if r["status"] != "converged" and r["speed"] > max(ok)]
    return max(ok), (above[0]["worst_constraint"] or above[0]["status"]) if above else ""
