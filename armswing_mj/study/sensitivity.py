"""The sensitivity of the study to the limits the paper leaves open, and its problem variants side by side
(docs/spec.md section 5): Markdown lines computed from the rows; :mod:`armswing_mj.study.report` writes them."""

from __future__ import annotations

import math

import numpy as np

from armswing_mj.optim.passive_arms import resonance_order
from armswing_mj.robot.params import DEFAULT_LIMITS, NO_RATE_LIMIT, GaitLimits
from armswing_mj.study.findings import PAPER_SPEED_LIMITS, SPEED_LIMIT_TOLERANCE, arm_period, speed_limit
from armswing_mj.study.grouping import converged_rows
from armswing_mj.study.rows import amplitude_peaks
from armswing_mj.study.storage import StudyRow

#: A relative difference of C beyond which a relaxed problem's higher optimum (or a tighter one's lower
#: optimum) is called a local optimum (the multi-start's agreement on one optimum is about 1e-6).
LOCAL_OPTIMUM_GAP = 1e-3


def _setting_row(
    limits: GaitLimits,
    modes: dict[str, list[StudyRow]],
    base: dict[str, list[StudyRow]],
    base_c: dict[str, list[float]],
    notes: list[str],
) -> str:
    """The table row of one setting of the open limits (its C at 1 m/s and highest speed per mode, and
    whether it meets the paper's limits); ``notes`` gains each result that contradicts the nesting of the
    setting's problem and the default's (a local optimum)."""
    default = DEFAULT_LIMITS
    changed = _changes(limits, default)
    cells, reached = [], []
    relaxed, tightened = _compare_limits(limits, default)
    what = ", ".join(changed)
    for mode in ("bound", "active"):
        at_1 = [r["criterion"] for r in converged_rows(modes.get(mode, [])) if abs(r["speed"] - 1.0) < 1e-9]
        cells.append(f"{at_1[0]:.1f}" if at_1 else "-")
        if at_1 and base_c[mode] and changed:
            if relaxed and at_1[0] > base_c[mode][0] * (1 + LOCAL_OPTIMUM_GAP):
                notes.append(
                    f"{what}, {mode} arms: C {at_1[0]:.1f} above the default's "
                    f"{base_c[mode][0]:.1f} although the relaxed problem contains the default's: a local optimum"
                )
            if tightened and at_1[0] < base_c[mode][0] * (1 - LOCAL_OPTIMUM_GAP):
                notes.append(
                    f"{what}, {mode} arms: C {at_1[0]:.1f} below the default's "
                    f"{base_c[mode][0]:.1f} although the tighter problem is contained in the default's: "
                    "the default's is a local optimum"
                )
    for mode in ("bound", "active"):
        top, why = speed_limit(modes.get(mode, []))
        base_top = speed_limit(base.get(mode, []))[0]
        if changed and relaxed and top < base_top:
            notes.append(
                f"{what}, {mode} arms: highest speed {top:g} below the default's "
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
    return f"| {what or 'default'} | " + " | ".join(cells) + f" | {verdict} |"


def sensitivity(chains: dict[str, list[StudyRow]], plan) -> list[str]:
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
        lines.append(_setting_row(limits, modes, base, base_c, notes))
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


def resonance_sensitivity(chains: dict[str, list[StudyRow]], plan) -> list[str]:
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


def variant_pairs(chains: dict[str, list[StudyRow]], plan_chains) -> list[tuple[str, str]]:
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


#: What a problem variant adds to the paper's, for the report's comparisons.
VARIANT_NOTES = {
    "margins": "adds the project's robustness margins",
    "limited_arms": "holds every shoulder, passive ones too, within +-60 deg of the torso and 10 rad/s",
}


def scan_variant_pairs(chains: dict[str, list[StudyRow]], plan_chains) -> list[tuple[str, str]]:
    """(paper scan, other-variant scan) pairs: stiffness scans over the same speeds of the same arms (mode),
    branch and open limits, in the plan's order."""
    scans = [c for c in plan_chains if c.name in chains and len({k for _, k in c.points}) > 1]

    def key(c) -> tuple:
        return (c.mode, c.branch, c.limits, tuple(sorted({v for v, _ in c.points})))

    paper = {key(c): c.name for c in scans if c.problem == "paper"}
    return [(paper[key(c)], c.name) for c in scans if c.problem != "paper" and key(c) in paper]


def scan_variant_lines(chains: dict[str, list[StudyRow]], plan_chains) -> list[str]:
    """Markdown: each pair of :func:`scan_variant_pairs` at every k where both converge (C, arm amplitude and
    phase of each variant), then each scan's lowest C. Empty without pairs."""
    lines: list[str] = []
    for paper, other in scan_variant_pairs(chains, plan_chains):
        a = {r["stiffness"]: r for r in converged_rows(chains[paper])}
        b = {r["stiffness"]: r for r in converged_rows(chains[other])}
        common = sorted(set(a) & set(b))
        if not common:
            continue
        problem = chains[other][0].get("problem", "")
        lines += [
            f"## The `paper` scan against `{problem}`: {paper} / {other}",
            "",
            (
                f"The same stiffness scan on both problem variants; `{problem}` {VARIANT_NOTES.get(problem, 'differs')} "
                "(docs/spec.md section 4). Converged on both at:"
            ),
            "",
            (
                f"| k N m/rad | C paper | arm deg paper | phase paper | T paper s | C {problem} | arm deg {problem} | "
                f"phase {problem} | T {problem} s |"
            ),
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for k in common:
            x, y = a[k], b[k]
            lines.append(
                f"| {k:g} | {x['criterion']:.1f} | {x['arm_amplitude']:.1f} | {x['arm_phase']} | {x['step_time']:.3f} | "
                f"{y['criterion']:.1f} | {y['arm_amplitude']:.1f} | {y['arm_phase']} | {y['step_time']:.3f} |"
            )
        lines.append("")
        for name, by_k in ((paper, a), (other, b)):
            best = min(by_k.values(), key=lambda r: r["criterion"])
            lines.append(
                f"- {name}: lowest C {best['criterion']:.1f} at k = {best['stiffness']:g} "
                f"({best['arm_amplitude']:.1f} deg, {best['arm_phase']}, T = {best['step_time']:.3f} s)."
            )
        lines.append("")
    return lines


def variant_lines(chains: dict[str, list[StudyRow]], plan_chains) -> list[str]:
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
            f"The same arms, solved on both problem variants; `{problem}` {VARIANT_NOTES.get(problem, 'differs')} "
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
