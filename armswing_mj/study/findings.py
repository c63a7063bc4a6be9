"""The study's findings, computed from its rows: the paper's findings with our numbers and a verdict,
the passive-arm resonances (eq. 23), the problem variants side by side and the sensitivity to the
open limits (docs/spec.md section 5). Text only; :mod:`armswing_mj.study.report` draws and writes."""

from __future__ import annotations

import itertools
import math

import numpy as np

from armswing_mj.optim.passive_arms import resonance_order
from armswing_mj.robot.params import DEFAULT_LIMITS, NO_RATE_LIMIT
from armswing_mj.robot.physics import Physics, resonance_phase
from armswing_mj.study.rows import STEP_TIME_JUMP, amplitude_peaks

PAPER_SPEED_LIMITS = {"bound": 1.65, "active": 2.1}


#: A resonance holds when 2T / To(k) is within this fraction of its order j (eq. 23).
RESONANCE_TOLERANCE = 0.10


#: A free-stiffness optimum counts as at or below the fixed k = 0 one within this relative C (the
#: solver's tolerance; a free k nests the k = 0 problem, so above it is a local optimum).
NESTING_TOLERANCE = 1e-6


def by_chain(rows: list[dict]) -> dict[str, list[dict]]:
    chains: dict[str, list[dict]] = {}
    for r in rows:
        chains.setdefault(r["chain"], []).append(r)
    for rs in chains.values():
        rs.sort(key=lambda r: (r["speed"], r["stiffness"]))
    return chains


def converged_rows(rows):
    return [r for r in rows if r["status"] == "converged"]


def speed_chains(chains):
    return {n: rs for n, rs in chains.items() if len({r["speed"] for r in rs}) > 1}


def arm_period(stiffness: float) -> float:
    """To(k) of the model's arm, s (eq. 22)."""
    return Physics.of("passive").arm.period(stiffness)


def stride_ratio(row: dict) -> float:
    """2T / To(k) of a row (eq. 23: near an integer j at a resonance)."""
    return 2 * row["step_time"] / arm_period(row["stiffness"])


def peak_lines(rows: list[dict]) -> list[str]:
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


def by_problem(chains: dict[str, list[dict]]) -> dict[str, dict[str, list[dict]]]:
    """The chains grouped by their rows' problem variant, the paper's first."""
    groups: dict[str, dict[str, list[dict]]] = {}
    for name, rs in chains.items():
        groups.setdefault(rs[0].get("problem") or "paper", {})[name] = rs
    return dict(sorted(groups.items(), key=lambda item: item[0] != "paper"))


def _stiffness_scans(chains) -> dict[str, list[dict]]:
    return {
        n: rs
        for n, rs in chains.items()
        if len({r["stiffness"] for r in rs}) > 1 and len({r["speed"] for r in rs}) == 1
    }


def _scan_key(rows: list[dict]) -> tuple:
    return rows[0]["speed"], rows[0]["mode"], rows[0].get("problem")


def continued(rows: list[dict]) -> str:
    """A scan's continuation direction ("down", "up"; "" for a two-pass scan or a table without the column)."""
    return rows[0].get("continuation") or ""


def scan_groups(chains) -> list[dict[str, list[dict]]]:
    """The stiffness scans of ``chains`` grouped as the arm branches of one scan: the same speed, mode and
    problem, each along another branch (rows of a table without a branch column: each chain its own).
    Scans that share a branch (a sensitivity's settings) and continuations (one branch followed in k,
    :func:`continuations`) stand alone."""
    groups: dict[tuple, dict[str, list[dict]]] = {}
    alone = []
    for name, rs in _stiffness_scans(chains).items():
        if continued(rs):
            alone.append({name: rs})
        else:
            groups.setdefault(_scan_key(rs), {})[name] = rs
    out = []
    for group in groups.values():
        branches = [rs[0].get("branch", name) for name, rs in group.items()]  # a table without the column: by name
        out += [group] if len(set(branches)) == len(branches) else [{n: rs} for n, rs in group.items()]
    return out + alone


def continuations(chains, group: dict[str, list[dict]]) -> dict[str, list[dict]]:
    """The continuations of ``chains`` (stiffness scans that follow one branch from an optimum, each
    point only from its neighbour before it) at the speed, mode and problem of the scans ``group``."""
    key = _scan_key(next(iter(group.values())))
    return {
        n: rs for n, rs in _stiffness_scans(chains).items() if continued(rs) and n not in group and _scan_key(rs) == key
    }


def scan_label(name: str, rows: list[dict]) -> str:
    """A scan's name, with the direction and first k of a continuation."""
    direction = continued(rows)
    if not direction:
        return name
    first = (max if direction == "down" else min)(r["stiffness"] for r in rows)
    return f"{name} (one branch continued {direction} from k = {first:g})"


def best_over_branches(scans: dict[str, list[dict]]) -> list[dict]:
    """Fig. 12 as the paper draws it, one optimum per k, from stiffness scans of one mode and speed
    along different arm branches: each converged row whose C is at most every other scan's C at its
    k (linearly interpolated between that scan's converged neighbours, where its k lies inside that
    scan), the lowest at each k, in increasing k. A point refined on one branch only is kept only
    where that branch is the lower one."""
    curves = {n: sorted(converged_rows(rs), key=lambda r: r["stiffness"]) for n, rs in scans.items()}
    best: dict[float, dict] = {}
    for name, ok in curves.items():
        for r in ok:
            k = r["stiffness"]
            others = [
                float(np.interp(k, [o["stiffness"] for o in rs], [o["criterion"] for o in rs]))
                for other, rs in curves.items()
                if other != name and rs and rs[0]["stiffness"] <= k <= rs[-1]["stiffness"]
            ]
            if all(r["criterion"] <= c for c in others) and (k not in best or r["criterion"] < best[k]["criterion"]):
                best[k] = r
    return [best[k] for k in sorted(best)]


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


def jumped_resonances(ok: list[dict]) -> list[tuple[dict, dict, list[int], bool]]:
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


def resonance_finding(name: str, ok: list[dict], others: dict[str, list[dict]] | None = None) -> tuple[str, str, str]:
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
        return title, "no amplitude peak in the scan", "not reproduced"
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
        for other, rs in (others or {}).items():
            for r in amplitude_peaks(converged_rows(rs)):
                j = resonance_order(2 * r["step_time"], arm_period(r["stiffness"]))
                if resonance_phase(j) == phase:
                    orders.add(phase)
                    parity_ok &= r["arm_phase"] == phase
                    here = (
                        f" against {float(np.interp(r['stiffness'], [o['stiffness'] for o in ok], [o['criterion'] for o in ok])):.1f} "
                        f"on this curve"
                        if ok and ok[0]["stiffness"] <= r["stiffness"] <= ok[-1]["stiffness"]
                        else ""
                    )
                    text.append(
                        f"a peak {parity} on {scan_label(other, rs)}: k = {r['stiffness']:g}: "
                        f"{r['arm_amplitude']:.1f} deg, T = {r['step_time']:.3f} s, 2T/To = {stride_ratio(r):.2f} "
                        f"(j = {j}), {r['arm_phase']}, C = {r['criterion']:.1f}{here}"
                    )
    if not peaks:  # the first peak's checks need one on this curve
        return title, "; ".join(text), "partly" if orders else "not reproduced"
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
    verdict = "reproduced" if all(checks) else "partly" if any(checks) else "not reproduced"
    return title, "; ".join(text), verdict


def branch_finding(scans: dict[str, list[dict]]) -> tuple[str, str, str] | None:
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
    return title, text, "reproduced" if all(ok) else "partly" if any(ok) else "not reproduced"


def step_time_finding(chains) -> tuple[str, str, str] | None:
    """Step time at 1 m/s of each speed chain against the paper's 0.43-0.5 s (Fig. 12, 16)."""
    at_1 = {n: r for n, rs in speed_chains(chains).items() for r in converged_rows(rs) if abs(r["speed"] - 1.0) < 1e-9}
    if not at_1:
        return None
    inside = [n for n, r in at_1.items() if 0.43 <= r["step_time"] <= 0.5]
    text = ", ".join(f"{n}: {r['step_time']:.3f} s" for n, r in sorted(at_1.items()))
    return (
        "Step time at 1 m/s 0.43-0.5 s (Fig. 16: a stride of two steps within 1 s)",
        text,
        "reproduced" if len(inside) == len(at_1) else "partly" if inside else "not reproduced",
    )


def findings(chains) -> list[tuple[str, str, str]]:
    """(paper's finding, our figures, verdict) rows."""
    out = []
    sc = speed_chains(chains)
    c = {n: {r["speed"]: r["criterion"] for r in converged_rows(rs)} for n, rs in sc.items()}
    if "bound" in c and "active" in c:
        both = sorted(set(c["bound"]) & set(c["active"]))
        lower = [v for v in both if c["active"][v] < c["bound"][v]]
        ratios = ", ".join(f"{v:g}: {c['active'][v] / c['bound'][v]:.3f}" for v in both)
        verdict = "reproduced" if both and len(lower) == len(both) else "partly" if lower else "not reproduced"
        out.append(
            ("Active arms below bound arms at every speed (Fig. 6)", f"C(active)/C(bound) at V = {ratios}", verdict)
        )
    limits = []
    for mode, paper in PAPER_SPEED_LIMITS.items():
        if mode in sc:
            top, why = _speed_limit(sc[mode])
            limits.append(
                (
                    mode,
                    top,
                    paper,
                    f"first failure limited by {why}"
                    if why
                    else f"the grid ends at {max(r['speed'] for r in sc[mode]):g} m/s",
                )
            )
    if limits:
        text = "; ".join(f"{m}: highest converged {v:g} m/s (paper {p}), {w}" for m, v, p, w in limits)
        close = all(abs(v - p) <= 0.15 for _, v, p, _ in limits)
        out.append(
            (
                "Bound-arm optima stop near 1.65 m/s, active ones reach about 2.1 m/s",
                text,
                "reproduced" if close else "partly",
            )
        )
    if "passive" in c and "bound" in c:
        both = sorted(set(c["passive"]) & set(c["bound"]))
        diff = [abs(c["passive"][v] / c["bound"][v] - 1) for v in both]
        amp = [r["arm_amplitude"] for r in converged_rows(sc["passive"])]
        out.append(
            (
                "Passive arms without spring: small amplitude, C close to bound arms",
                f"C(passive) within {max(diff):.1%} of C(bound) at {len(both)} speeds; amplitudes "
                f"{min(amp):.1f} to {max(amp):.1f} deg"
                if both
                else "no common speeds",
                "reproduced" if both and max(diff) < 0.05 and max(amp) < 30 else "partly",
            )
        )
    groups = scan_groups(chains)
    attached = {
        n for group in groups if not continued(next(iter(group.values()))) for n in continuations(chains, group)
    }
    groups = [group for group in groups if not set(group) <= attached]  # judged with the scans they continue
    for group in groups:
        if len(group) == 1:
            ((name, rs),) = group.items()
            out.append(resonance_finding(scan_label(name, rs), converged_rows(rs), continuations(chains, group)))
        else:
            out.append(
                resonance_finding(
                    "the lower C of " + " and ".join(group), best_over_branches(group), continuations(chains, group)
                )
            )
            out.append(branch_finding({n: converged_rows(rs) for n, rs in group.items()}))
    timing = step_time_finding(chains)
    if timing:
        out.append(timing)
    for mode in ("active", "passive"):
        free = f"{mode}_free_k"
        if mode in c and free in c:
            both = sorted(set(c[mode]) & set(c[free]))
            above = [v for v in both if c[free][v] > c[mode][v] * (1 + NESTING_TOLERANCE)]
            text = ", ".join(f"{v:g}: {c[free][v] / c[mode][v]:.3f}" for v in both)
            out.append(
                (
                    (
                        f"{mode.capitalize()} arms with a free spring at or below {mode} arms without, at every speed "
                        "(the free-k problem contains k = 0; Fig. 13)"
                    ),
                    f"C({free})/C({mode}) at V = {text}"
                    + (f"; above at {', '.join(f'{v:g}' for v in above)}" if above else "")
                    if both
                    else "no common speeds",
                    "reproduced"
                    if both and not above
                    else "partly"
                    if both and len(above) < len(both)
                    else "not reproduced",
                )
            )
    scans = [scan for group in groups if (scan := [r for rs in group.values() for r in converged_rows(rs)])]
    for name, rows in sc.items():
        free_rows = [r for r in converged_rows(rows) if r.get("free_stiffness")]
        for scan in scans:
            at = [r for r in free_rows if r["mode"] == scan[0]["mode"] and abs(r["speed"] - scan[0]["speed"]) < 1e-9]
            if at:
                free, best = at[0], min(scan, key=lambda r: r["criterion"])
                below = free["criterion"] <= best["criterion"] * (1 + NESTING_TOLERANCE)
                out.append(
                    (
                        (
                            f"The optimal spring of {free['mode']} arms at {free['speed']:g} m/s is the first resonance "
                            "(Fig. 14 against Fig. 12): the free-k optimum at or below every k of the scan"
                        ),
                        f"{name}: k = {free['stiffness']:.2f}, arms {free['arm_phase']}, C = {free['criterion']:.1f}; "
                        f"the scan's lowest C {best['criterion']:.1f} at k = {best['stiffness']:g} (arms "
                        f"{best['arm_phase']})" + ("" if below else ": the free-k optimum is a local one"),
                        "reproduced" if below else "not reproduced",
                    )
                )
    springs = [n for n in sc if sc[n][0].get("free_stiffness")]
    if springs:
        speeds = sorted(set.intersection(*[set(c[n]) for n in c]))
        winners = [min(c, key=lambda n: c[n][v]) for v in speeds]
        text = ", ".join(f"{v:g}: {w}" for v, w in zip(speeds, winners))
        verdict = (
            "reproduced"
            if winners and all(w == "active_free_k" for w in winners)
            else "partly"
            if winners and all(w.startswith("active") for w in winners)
            else "not reproduced"
        )
        out.append(("Active arms with spring lowest of all (Fig. 13, 18)", f"lowest C per speed: {text}", verdict))
    return out


#: A relative difference of C beyond which a relaxed problem's higher optimum (or a tighter one's lower
#: optimum) is called a local optimum (the multi-start's agreement on one optimum is about 1e-6).
LOCAL_OPTIMUM_GAP = 1e-3


#: A setting reproduces the paper's speed limits when both are within this of the paper's, m/s.
SPEED_LIMIT_TOLERANCE = 0.1


def _speed_limit(rows: list[dict]) -> tuple[float, str]:
    """The highest converged speed of a speed chain (m/s), and the worst constraint group of the first
    failure above it ("" if none failed above; "n/a" if none converged)."""
    ok = [r["speed"] for r in converged_rows(rows)]
    if not ok:
        return math.nan, "n/a"
    above = [r for r in rows if r["status"] != "converged" and r["speed"] > max(ok)]
    return max(ok), (above[0]["worst_constraint"] or above[0]["status"]) if above else ""


def sensitivity(chains: dict[str, list[dict]], plan) -> list[str]:
    """Markdown lines of a sensitivity study: per setting of the open limits (the chains' ``limits``,
    :class:`~armswing_mj.study.config.Chain`), for bound and active arms, C at 1 m/s and the highest
    converged speed with the constraint that stops it, and whether the setting brings both speed
    limits within SPEED_LIMIT_TOLERANCE of the paper's (1.65 / 2.1 m/s). Empty unless the plan's
    speed chains hold more than one setting of the limits."""
    settings: dict = {}
    for c in plan:
        if c.name in chains and len(c.points) > 1 and len({k for _, k in c.points}) == 1 and not c.arms.free:
            settings.setdefault(c.limits, {})[c.mode] = chains[c.name]
    if len(settings) < 2:
        return []
    default = DEFAULT_LIMITS
    base = settings.get(default, {})
    base_c = {
        mode: [r["criterion"] for r in converged_rows(base.get(mode, [])) if abs(r["speed"] - 1.0) < 1e-9]
        for mode in ("bound", "active")
    }
    notes = []
    lines = [
        "## Sensitivity to the limits the paper leaves open",
        "",
        (
            "Each setting changes the open limits of the default (mu 0.7, joint rate 10 rad/s, leg torque "
            "150 N m, ankle +-0.9 rad) as shown; every chain solved on the same speed grid."
        ),
        "",
        (
            "| setting | C bound at 1 m/s | C active at 1 m/s | bound: highest V (stopped by) | "
            "active: highest V (stopped by) | paper's limits 1.65 / 2.1 |"
        ),
        "|---|---|---|---|---|---|",
    ]
    for limits, modes in settings.items():
        changed = _changes(limits, default)
        cells, reached = [], []
        relaxed, tightened = _compare_limits(limits, default)
        for mode in ("bound", "active"):
            at_1 = [r["criterion"] for r in converged_rows(modes.get(mode, [])) if abs(r["speed"] - 1.0) < 1e-9]
            cells.append(f"{at_1[0]:.1f}" if at_1 else "-")
            if at_1 and base_c[mode] and changed:
                if relaxed and at_1[0] > base_c[mode][0] * (1 + LOCAL_OPTIMUM_GAP):
                    notes.append(
                        f"{', '.join(changed)}, {mode} arms: C {at_1[0]:.1f} above the default's "
                        f"{base_c[mode][0]:.1f} although the relaxed problem contains the default's: a local optimum"
                    )
                if tightened and at_1[0] < base_c[mode][0] * (1 - LOCAL_OPTIMUM_GAP):
                    notes.append(
                        f"{', '.join(changed)}, {mode} arms: C {at_1[0]:.1f} below the default's "
                        f"{base_c[mode][0]:.1f} although the tighter problem is contained in the default's: "
                        "the default's is a local optimum"
                    )
        for mode in ("bound", "active"):
            top, why = _speed_limit(modes.get(mode, []))
            base_top = _speed_limit(base.get(mode, []))[0]
            if changed and relaxed and top < base_top:
                notes.append(
                    f"{', '.join(changed)}, {mode} arms: highest speed {top:g} below the default's "
                    f"{base_top:g} m/s although the default's optima are feasible here: a start not found"
                )
            grid_top = max((r["speed"] for r in modes.get(mode, [])), default=math.nan)
            cells.append(f"{top:g} ({why or f'the grid ends at {grid_top:g}'})")
            reached.append(abs(top - PAPER_SPEED_LIMITS[mode]) <= SPEED_LIMIT_TOLERANCE)
        verdict = (
            "both within 0.1 m/s"
            if all(reached)
            else ("bound within 0.1 m/s" if reached[0] else "active within 0.1 m/s" if reached[1] else "neither")
        )
        lines.append(f"| {', '.join(changed) or 'default'} | " + " | ".join(cells) + f" | {verdict} |")
    if notes:
        lines += [
            "",
            "Local optima (a relaxed limit can only lower the global optimum, a tighter one only raise it):",
            "",
        ]
        lines += [f"- {n}." for n in notes]
    return lines + [""]


def _changes(limits, default) -> list[str]:
    """The open limits a setting changes from ``default``, as words ("mu 1.0", "ankle [-1.2, 1.2]")."""
    changed = [
        f"{k} {'none' if k == 'joint_speed_max' and getattr(limits, k) >= NO_RATE_LIMIT else getattr(limits, k)}"
        for k in ("mu", "joint_speed_max", "leg_torque_max")
        if getattr(limits, k) != getattr(default, k)
    ]
    return changed + [
        f"{k} [{getattr(limits, k).lower:g}, {getattr(limits, k).upper:g}]"
        for k in ("ankle", "knee", "hip", "step_length")
        if getattr(limits, k) != getattr(default, k)
    ]


def resonance_sensitivity(chains: dict[str, list[dict]], plan) -> list[str]:
    """Markdown lines: per setting of the open limits, the first resonance of passive arms from a stiffness
    scan at one speed (one chain per setting): its first amplitude peak with k, T, 2T/To(k), the order j
    (eq. 23), the arm phase, amplitude and C; the scan's lowest C and its k; C at the scan's smallest k.
    Empty unless the plan holds such scans for more than one setting."""
    scans = {
        c.limits: chains[c.name]
        for c in plan
        if c.name in chains and c.mode == "passive" and len({k for _, k in c.points}) > 1
    }
    if len(scans) < 2:
        return []
    lines = [
        "## The first resonance of passive arms, per setting of the open limits",
        "",
        (
            "| setting | first peak k N m/rad | T s | 2T/To | j | arms | amplitude deg | C at the peak | "
            "lowest C (k) | C at k = 0 |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for limits, rows in scans.items():
        label = ", ".join(_changes(limits, DEFAULT_LIMITS)) or "default"
        ok = sorted(converged_rows(rows), key=lambda r: r["stiffness"])
        peaks = amplitude_peaks(ok)
        if not ok:
            lines.append(f"| {label} | none of {len(rows)} converged | | | | | | | | |")
            continue
        best = min(ok, key=lambda r: r["criterion"])
        if not peaks:
            lines.append(
                f"| {label} | no peak in k = {ok[0]['stiffness']:g}-{ok[-1]['stiffness']:g} ({len(ok)} of {len(rows)} "
                f"converged) | | | | | | | {best['criterion']:.1f} ({best['stiffness']:g}) | {ok[0]['criterion']:.1f} |"
            )
            continue
        r = peaks[0]
        period = arm_period(r["stiffness"])
        lines.append(
            f"| {label} | {r['stiffness']:g} | {r['step_time']:.3f} | {2 * r['step_time'] / period:.2f} | "
            f"{resonance_order(2 * r['step_time'], period)} | {r['arm_phase']} | {r['arm_amplitude']:.1f} | "
            f"{r['criterion']:.1f} | {best['criterion']:.1f} ({best['stiffness']:g}) | {ok[0]['criterion']:.1f} |"
        )
    return lines + [""]


def _compare_limits(limits, default) -> tuple[bool, bool]:
    """(every change relaxes the default, every change tightens it): larger mu, rate and torque limits
    and wider ranges relax (leg_torque_max None is the MJCF's 150 N m)."""
    torque = {None: 150.0}
    signs = []
    for k in ("mu", "joint_speed_max"):
        signs.append(np.sign(getattr(limits, k) - getattr(default, k)))
    signs.append(
        np.sign(
            torque.get(limits.leg_torque_max, limits.leg_torque_max or 150.0)
            - torque.get(default.leg_torque_max, default.leg_torque_max or 150.0)
        )
    )
    for k in ("ankle", "knee", "hip"):
        a, b = getattr(limits, k), getattr(default, k)
        wider, narrower = a.lower <= b.lower and a.upper >= b.upper, a.lower >= b.lower and a.upper <= b.upper
        signs.append(0 if wider and narrower else 1 if wider else -1 if narrower else np.nan)
    signs = [x for x in signs if x != 0]
    return bool(signs) and all(x > 0 for x in signs), bool(signs) and all(x < 0 for x in signs)


def variant_pairs(chains: dict[str, list[dict]], plan_chains) -> list[tuple[str, str]]:
    """(paper chain, other-variant chain) pairs of chains at one stiffness (speed chains, or a single
    point) of the same arms (mode and free k), branch and open limits (from the study's plan), in the
    plan's order."""
    speed = [c for c in plan_chains if c.name in chains and len({k for _, k in c.points}) == 1]
    paper = {(c.mode, c.arms.free, c.branch, c.limits): c.name for c in speed if c.problem == "paper"}
    return [
        (paper[key], c.name)
        for c in speed
        if c.problem != "paper" and (key := (c.mode, c.arms.free, c.branch, c.limits)) in paper
    ]


def _span(values: list[float], form: str) -> str:
    """``form`` of the smallest and largest value, "LOW to HIGH" (one value where they print alike)."""
    low, high = form.format(min(values)), form.format(max(values))
    return low if low == high else f"{low} to {high}"


def variant_lines(chains: dict[str, list[dict]], plan_chains) -> list[str]:
    """Markdown: what the margins cost, for each pair of :func:`variant_pairs` at every speed where both
    converge: C, step length d, step time T and Tds/T of each variant and C's ratio; then the range of
    that ratio per pair. Empty without pairs."""
    pairs = variant_pairs(chains, plan_chains)
    rows = []
    for paper, other in pairs:
        a = {r["speed"]: r for r in converged_rows(chains[paper])}
        b = {r["speed"]: r for r in converged_rows(chains[other])}
        rows += [(paper, other, v, a[v], b[v]) for v in sorted(set(a) & set(b))]
    if not rows:
        return []
    problem = rows[0][4].get("problem", "")
    lines = [
        f"## The `paper` problem against `{problem}`",
        "",
        (
            f"The same arms, solved on both problem variants; `{problem}` adds the project's robustness margins "
            "(docs/spec.md section 4). Converged on both at:"
        ),
        "",
        "| chains | V m/s | C paper | C "
        + problem
        + " | ratio | d paper m | d "
        + problem
        + " m | T paper s | T "
        + problem
        + " s | Tds/T paper | Tds/T "
        + problem
        + " |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for paper, other, v, x, y in rows:
        lines.append(
            f"| {paper} / {other} | {v:g} | {x['criterion']:.1f} | {y['criterion']:.1f} | "
            f"{y['criterion'] / x['criterion']:.2f} | {x['step_length']:.3f} | {y['step_length']:.3f} | "
            f"{x['step_time']:.3f} | {y['step_time']:.3f} | {x['ds_ratio']:.3f} | {y['ds_ratio']:.3f} |"
        )
    lines.append("")
    for paper, other in pairs:
        ratios = [y["criterion"] / x["criterion"] for p, o, _, x, y in rows if (p, o) == (paper, other)]
        times = [(x["step_time"], y["step_time"]) for p, o, _, x, y in rows if (p, o) == (paper, other)]
        if ratios:
            lines.append(
                f"- {other}: C {_span(ratios, 'x{:.2f}')} of {paper}'s at {len(ratios)} "
                f"speed{'s' * (len(ratios) > 1)}; T {_span([t for t, _ in times], '{:.3f}')} s becomes "
                f"{_span([t for _, t in times], '{:.3f}')} s."
            )
    return lines + [""]
