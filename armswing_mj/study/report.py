"""The study's report: figures as PNG and DIR/report.md with the paper's findings and our figures."""

from __future__ import annotations

import json
import math
import os
import pathlib

import numpy as np

from armswing_mj.optim.passive_arms import resonance_order
from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.params import DEFAULT_LIMITS, NO_RATE_LIMIT
from armswing_mj.robot.physics import Physics
from armswing_mj.study.config import plan
from armswing_mj.study.rows import amplitude_peaks
from armswing_mj.walk.plots import _pyplot, joint_colour, plot_stiffness_scan, save_figure
from armswing_mj.walk.reference import Reference

PAPER_SPEED_LIMITS = {"bound": 1.65, "active": 2.1}
#: A resonance holds when 2T / To(k) is within this fraction of its order j (eq. 23).
RESONANCE_TOLERANCE = 0.10


def _by_chain(rows: list[dict]) -> dict[str, list[dict]]:
    chains: dict[str, list[dict]] = {}
    for r in rows:
        chains.setdefault(r["chain"], []).append(r)
    for rs in chains.values():
        rs.sort(key=lambda r: (r["speed"], r["stiffness"]))
    return chains


def _converged(rows):
    return [r for r in rows if r["status"] == "converged"]


def _speed_chains(chains):
    return {n: rs for n, rs in chains.items() if len({r["speed"] for r in rs}) > 1}


def _mark_failed_replays(ax, ok, y: str, colour) -> bool:
    """Hollow markers over the converged points whose MuJoCo replay failed; whether there were any."""
    failed = [r for r in ok if r.get("replay") == "fail"]
    if failed:
        ax.plot([r["speed"] for r in failed], [r[y] for r in failed], "o", ms=6, mfc="white", mec=colour, zorder=3)
    return bool(failed)


def _failed_legend(ax, any_failed: bool) -> None:
    from matplotlib.lines import Line2D

    handles, _ = ax.get_legend_handles_labels()
    if any_failed:
        handles.append(Line2D([], [], ls="", marker="o", ms=6, mfc="white", mec="0.3", label="replay failed"))
    ax.legend(handles=handles, fontsize=8)


def figure_criterion(path, chains) -> pathlib.Path:
    """C versus V per chain (paper Fig. 6 and 18); converged points whose replay failed drawn hollow."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    failed = False
    for name, rows in _speed_chains(chains).items():
        ok = _converged(rows)
        (line,) = ax.plot([r["speed"] for r in ok], [r["criterion"] for r in ok], "o-", ms=3, label=name)
        failed |= _mark_failed_replays(ax, ok, "criterion", line.get_color())
    ax.set_xlabel("V [m/s]")
    ax.set_ylabel("C [N$^2$ m s]")
    ax.set_title("Sthenic criterion of the optimal gaits (converged points)", fontsize=9)
    _failed_legend(ax, failed)
    return save_figure(fig, path)


def figure_free_stiffness(path, chains) -> pathlib.Path | None:
    """Optimal k versus V for the free-stiffness chains (paper Fig. 14)."""
    free = {n: _converged(rs) for n, rs in _speed_chains(chains).items() if rs[0].get("free_stiffness")}
    if not free:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    failed = False
    for name, ok in free.items():
        (line,) = ax.plot([r["speed"] for r in ok], [r["stiffness"] for r in ok], "o-", ms=3, label=name)
        failed |= _mark_failed_replays(ax, ok, "stiffness", line.get_color())
    ax.set_xlabel("V [m/s]")
    ax.set_ylabel("optimal k [N m/rad]")
    ax.set_title("Optimal shoulder stiffness k of the free-stiffness gaits versus speed (converged points)",
                 fontsize=9)
    _failed_legend(ax, failed)
    return save_figure(fig, path)


def figure_profiles(path, gait_file: str) -> pathlib.Path:
    """Torques and joint angles of leg 1 (and shoulder 1) over a stride (paper Fig. 16/17)."""
    gait = load_gait(gait_file)
    ref = Reference(gait)
    t = np.linspace(0, 2 * gait.step_time - 1e-9, 800)
    s = ref.sample(t)
    physics = ref.physics
    plt = _pyplot()
    fig, (ax_t, ax_q) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for j in ("ankle_1", "knee_1", "hip_1", "shoulder_1"):
        if j in physics.actuator_names:
            ax_t.plot(t, s.tau[:, physics.actuator_index(j)], color=joint_colour(j), label=j)
        if j in physics.joint_names:
            ax_q.plot(t, np.degrees(s.qpos[:, physics.qpos_index(j)]), color=joint_colour(j), label=j)
    for k in range(2):
        for ax in (ax_t, ax_q):
            ax.axvspan(k * gait.step_time, k * gait.step_time + gait.ds_time, color="0.85", lw=0)
    ax_t.set_ylabel("torque [N m]")
    ax_q.set_ylabel("joint angle [deg]")
    ax_q.set_xlabel("t [s] (two steps; double support shaded)")
    ax_t.legend(fontsize=8, ncol=4)
    ax_t.set_title(f"{gait.mode} arms at {gait.meta['speed']} m/s: optimal torques and angles", fontsize=9)
    return save_figure(fig, path)


def _arm_period(stiffness: float) -> float:
    """To(k) of the model's arm, s (eq. 22)."""
    return Physics.of("passive").arm.period(stiffness)


def peak_lines(rows: list[dict]) -> list[str]:
    """One line per arm-amplitude peak of a stiffness scan: k, amplitude, T, To, 2T/To, j, phase."""
    lines = []
    for r in amplitude_peaks(rows):
        period = _arm_period(r["stiffness"])
        lines.append(f"amplitude peak at k = {r['stiffness']:g} N m/rad: {r['arm_amplitude']:.1f} deg, T = "
                     f"{r['step_time']:.3f} s, To = {period:.3f} s, 2T/To = {2 * r['step_time'] / period:.2f} "
                     f"(j = {resonance_order(2 * r['step_time'], period)}), arms {r['arm_phase']}")
    return lines


def resonance_finding(name: str, ok: list[dict]) -> tuple[str, str, str]:
    """The Fig. 12 finding of one stiffness scan's converged rows: the first amplitude peak obeys
    2T = j To(k) within 10%, its amplitude is at least twice that at the smallest k, odd-j peaks
    swing in opposite phase and even-j in phase (at least one of each), and C at the first peak
    is below C at the smallest k (the paper: lower)."""
    title = (f"Arm amplitude peaks in k where 2T = j To(k); first peak near k = 4.8 with a lower C than k = 0; "
             f"odd j opposite, even j in phase (Fig. 12, {name})")
    peaks = amplitude_peaks(ok)
    if not peaks:
        return title, "no amplitude peak in the scan", "not reproduced"
    ok = sorted(ok, key=lambda r: r["stiffness"])
    text, parity_ok, orders = [], True, set()
    for r in peaks:
        period = _arm_period(r["stiffness"])
        j = resonance_order(2 * r["step_time"], period)
        orders.add(j % 2)
        parity_ok &= r["arm_phase"] == ("opposite" if j % 2 else "in phase")
        text.append(f"k = {r['stiffness']:g}: {r['arm_amplitude']:.1f} deg, T = {r['step_time']:.3f} s, "
                    f"2T/To = {2 * r['step_time'] / period:.2f} (j = {j}), {r['arm_phase']}, C = {r['criterion']:.1f}")
    first, base = peaks[0], ok[0]
    j = resonance_order(2 * first["step_time"], _arm_period(first["stiffness"]))
    ratio_ok = abs(2 * first["step_time"] / _arm_period(first["stiffness"]) / j - 1) <= RESONANCE_TOLERANCE
    amplitude_ok = first["arm_amplitude"] >= 2 * base["arm_amplitude"]
    lower = first["criterion"] < base["criterion"]
    text.append(f"first peak against k = {base['stiffness']:g} ({base['arm_amplitude']:.1f} deg, C = "
                f"{base['criterion']:.1f}): amplitude x{first['arm_amplitude'] / max(base['arm_amplitude'], 1e-9):.1f}, "
                f"C {'lower' if lower else 'higher'}")
    checks = [ratio_ok, amplitude_ok, parity_ok, orders == {0, 1}, lower]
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
    period = _arm_period(best["stiffness"])
    j = resonance_order(2 * best["step_time"], period)
    text = (f"lowest C {best['criterion']:.1f} at k = {best['stiffness']:g} ({best['chain']}: arms {best['arm_phase']}, "
            f"{best['arm_amplitude']:.1f} deg, T = {best['step_time']:.3f} s, 2T/To = {2 * best['step_time'] / period:.2f}, "
            f"j = {j}) against {base['criterion']:.1f} at k = {k0:g} ({base['arm_phase']}, {base['arm_amplitude']:.1f} deg): "
            f"{best['criterion'] / base['criterion'] - 1:+.1%}")
    ok = [j == 1, best["arm_phase"] == "opposite", best["criterion"] < base["criterion"],
          abs(2 * best["step_time"] / period - 1) <= RESONANCE_TOLERANCE]
    title = "The lowest C over stiffness and arm branches is the first resonance: j = 1, arms in opposite phase (Fig. 12)"
    return title, text, "reproduced" if all(ok) else "partly" if any(ok) else "not reproduced"


def step_time_finding(chains) -> tuple[str, str, str] | None:
    """Step time at 1 m/s of each speed chain against the paper's 0.43-0.5 s (Fig. 12, 16)."""
    at_1 = {n: r for n, rs in _speed_chains(chains).items() for r in _converged(rs) if abs(r["speed"] - 1.0) < 1e-9}
    if not at_1:
        return None
    inside = [n for n, r in at_1.items() if 0.43 <= r["step_time"] <= 0.5]
    text = ", ".join(f"{n}: {r['step_time']:.3f} s" for n, r in sorted(at_1.items()))
    return ("Step time at 1 m/s 0.43-0.5 s (Fig. 16: a stride of two steps within 1 s)", text,
            "reproduced" if len(inside) == len(at_1) else "partly" if inside else "not reproduced")


def findings(chains) -> list[tuple[str, str, str]]:
    """(paper's finding, our figures, verdict) rows."""
    out = []
    sc = _speed_chains(chains)
    c = {n: {r["speed"]: r["criterion"] for r in _converged(rs)} for n, rs in sc.items()}
    if "bound" in c and "active" in c:
        both = sorted(set(c["bound"]) & set(c["active"]))
        lower = [v for v in both if c["active"][v] < c["bound"][v]]
        ratios = ", ".join(f"{v:g}: {c['active'][v] / c['bound'][v]:.3f}" for v in both)
        verdict = "reproduced" if both and len(lower) == len(both) else "partly" if lower else "not reproduced"
        out.append(("Active arms below bound arms at every speed (Fig. 6)",
                    f"C(active)/C(bound) at V = {ratios}", verdict))
    limits = []
    for mode, paper in PAPER_SPEED_LIMITS.items():
        if mode in sc:
            ok = [r["speed"] for r in _converged(sc[mode])]
            failed_above = [r for r in sc[mode] if r["status"] != "converged" and ok and r["speed"] > max(ok)]
            why = failed_above[0]["worst_constraint"] if failed_above else "n/a"
            limits.append((mode, max(ok) if ok else math.nan, paper, why))
    if limits:
        text = "; ".join(f"{m}: highest converged {v:g} m/s (paper {p}), first failure limited by {w}"
                         for m, v, p, w in limits)
        close = all(abs(v - p) <= 0.15 for _, v, p, _ in limits)
        out.append(("Bound-arm optima stop near 1.65 m/s, active ones reach about 2.1 m/s", text,
                    "reproduced" if close else "partly"))
    if "passive" in c and "bound" in c:
        both = sorted(set(c["passive"]) & set(c["bound"]))
        diff = [abs(c["passive"][v] / c["bound"][v] - 1) for v in both]
        amp = [r["arm_amplitude"] for r in _converged(sc["passive"])]
        out.append(("Passive arms without spring: small amplitude, C close to bound arms",
                    f"C(passive) within {max(diff):.1%} of C(bound) at {len(both)} speeds; amplitudes "
                    f"{min(amp):.1f} to {max(amp):.1f} deg" if both else "no common speeds",
                    "reproduced" if both and max(diff) < 0.05 and max(amp) < 30 else "partly"))
    scans = {n: _converged(rs) for n, rs in chains.items() if len({r["stiffness"] for r in rs}) > 1
             and len({r["speed"] for r in rs}) == 1}
    for name, ok in scans.items():
        out.append(resonance_finding(name, ok))
    groups: dict[tuple, dict[str, list[dict]]] = {}
    for name, ok in scans.items():
        if ok:
            groups.setdefault((ok[0]["speed"], ok[0]["mode"], ok[0].get("problem")), {})[name] = ok
    for group in groups.values():
        if (finding := branch_finding(group)) is not None:
            out.append(finding)
    timing = step_time_finding(chains)
    if timing:
        out.append(timing)
    springs = [n for n in sc if sc[n][0].get("free_stiffness")]
    if springs:
        speeds = sorted(set.intersection(*[set(c[n]) for n in c]))
        winners = [min(c, key=lambda n: c[n][v]) for v in speeds]
        text = ", ".join(f"{v:g}: {w}" for v, w in zip(speeds, winners))
        verdict = ("reproduced" if winners and all(w == "active_free_k" for w in winners)
                   else "partly" if winners and all(w.startswith("active") for w in winners) else "not reproduced")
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
    ok = [r["speed"] for r in _converged(rows)]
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
        if c.name in chains and len(c.points) > 1 and not c.arms.free:
            settings.setdefault(c.limits, {})[c.mode] = chains[c.name]
    if len(settings) < 2:
        return []
    default = DEFAULT_LIMITS
    base = settings.get(default, {})
    base_c = {mode: [r["criterion"] for r in _converged(base.get(mode, [])) if abs(r["speed"] - 1.0) < 1e-9]
              for mode in ("bound", "active")}
    notes = []
    lines = ["## Sensitivity to the limits the paper leaves open", "",
             ("Each setting changes the open limits of the default (mu 0.7, joint rate 10 rad/s, leg torque "
             "150 N m, ankle +-0.9 rad) as shown; every chain solved on the same speed grid."), "",
             ("| setting | C bound at 1 m/s | C active at 1 m/s | bound: highest V (stopped by) | "
             "active: highest V (stopped by) | paper's limits 1.65 / 2.1 |"), "|---|---|---|---|---|---|"]
    for limits, modes in settings.items():
        changed = [f"{k} {'none' if k == 'joint_speed_max' and getattr(limits, k) >= NO_RATE_LIMIT else getattr(limits, k)}"
                   for k in ("mu", "joint_speed_max", "leg_torque_max") if getattr(limits, k) != getattr(default, k)]
        changed += [f"{k} [{getattr(limits, k).lower:g}, {getattr(limits, k).upper:g}]"
                    for k in ("ankle", "knee", "hip") if getattr(limits, k) != getattr(default, k)]
        cells, reached = [], []
        relaxed, tightened = _compare_limits(limits, default)
        for mode in ("bound", "active"):
            at_1 = [r["criterion"] for r in _converged(modes.get(mode, [])) if abs(r["speed"] - 1.0) < 1e-9]
            cells.append(f"{at_1[0]:.1f}" if at_1 else "-")
            if at_1 and base_c[mode] and changed:
                if relaxed and at_1[0] > base_c[mode][0] * (1 + LOCAL_OPTIMUM_GAP):
                    notes.append(f"{', '.join(changed)}, {mode} arms: C {at_1[0]:.1f} above the default's "
                                 f"{base_c[mode][0]:.1f} although the relaxed problem contains the default's: a local optimum")
                if tightened and at_1[0] < base_c[mode][0] * (1 - LOCAL_OPTIMUM_GAP):
                    notes.append(f"{', '.join(changed)}, {mode} arms: C {at_1[0]:.1f} below the default's "
                                 f"{base_c[mode][0]:.1f} although the tighter problem is contained in the default's: "
                                 "the default's is a local optimum")
        for mode in ("bound", "active"):
            top, why = _speed_limit(modes.get(mode, []))
            base_top = _speed_limit(base.get(mode, []))[0]
            if changed and relaxed and top < base_top:
                notes.append(f"{', '.join(changed)}, {mode} arms: highest speed {top:g} below the default's "
                             f"{base_top:g} m/s although the default's optima are feasible here: a start not found")
            grid_top = max((r["speed"] for r in modes.get(mode, [])), default=math.nan)
            cells.append(f"{top:g} ({why or f'the grid ends at {grid_top:g}'})")
            reached.append(abs(top - PAPER_SPEED_LIMITS[mode]) <= SPEED_LIMIT_TOLERANCE)
        verdict = "both within 0.1 m/s" if all(reached) else (
            "bound within 0.1 m/s" if reached[0] else "active within 0.1 m/s" if reached[1] else "neither")
        lines.append(f"| {', '.join(changed) or 'default'} | " + " | ".join(cells) + f" | {verdict} |")
    if notes:
        lines += ["", "Local optima (a relaxed limit can only lower the global optimum, a tighter one only raise it):", ""]
        lines += [f"- {n}." for n in notes]
    return lines + [""]


def _compare_limits(limits, default) -> tuple[bool, bool]:
    """(every change relaxes the default, every change tightens it): larger mu, rate and torque limits
    and wider ranges relax (leg_torque_max None is the MJCF's 150 N m)."""
    torque = {None: 150.0}
    signs = []
    for k in ("mu", "joint_speed_max"):
        signs.append(np.sign(getattr(limits, k) - getattr(default, k)))
    signs.append(np.sign(torque.get(limits.leg_torque_max, limits.leg_torque_max or 150.0)
                         - torque.get(default.leg_torque_max, default.leg_torque_max or 150.0)))
    for k in ("ankle", "knee", "hip"):
        a, b = getattr(limits, k), getattr(default, k)
        wider, narrower = a.lower <= b.lower and a.upper >= b.upper, a.lower >= b.lower and a.upper <= b.upper
        signs.append(0 if wider and narrower else 1 if wider else -1 if narrower else np.nan)
    signs = [x for x in signs if x != 0]
    return bool(signs) and all(x > 0 for x in signs), bool(signs) and all(x < 0 for x in signs)


def write_report(out_dir: str | os.PathLike, rows: list[dict], *, wall_seconds: float | None = None) -> pathlib.Path:
    """Figures and DIR/report.md from the study's rows."""
    out = pathlib.Path(out_dir)
    chains = _by_chain(rows)
    figures = []
    if _speed_chains(chains):
        figures.append(("C versus V (Fig. 6/18)", figure_criterion(out / "fig_criterion.png", chains)))
    k_fig = figure_free_stiffness(out / "fig_optimal_k.png", chains)
    if k_fig:
        figures.append(("Optimal stiffness versus V (Fig. 14)", k_fig))
    for name, rs in chains.items():
        if len({r["stiffness"] for r in rs}) > 1 and len({r["speed"] for r in rs}) == 1:
            figures.append((f"C and arm amplitude versus k, {name} (Fig. 12)",
                            plot_stiffness_scan(out / f"fig_{name}.png", rs, period=_arm_period)))
    active = [r for r in chains.get("active", []) if r["status"] == "converged" and abs(r["speed"] - 1.0) < 1e-9]
    if active:
        figures.append(("Torques and angles at 1 m/s, active arms (Fig. 16/17)",
                        figure_profiles(out / "fig_profiles_active_1.0.png", out / active[0]["gait_file"])))
    n = len(rows)
    converged = sum(r["status"] == "converged" for r in rows)
    passed = sum(r["replay"] == "pass" for r in rows)
    lines = ["# armswing-mj study report", "",
             f"{n} runs: {converged} converged ({converged / max(n, 1):.0%}), {passed} passed the MuJoCo replay "
             f"({passed / max(n, 1):.0%} of all runs, {passed / max(converged, 1):.0%} of the converged)"
             + (f"; wall time {wall_seconds:.0f} s" if wall_seconds else "") + ".", "",
             "## Findings of the paper, with ours", "", "| finding | ours | verdict |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {v} |" for a, b, v in findings(chains)]
    if (out / "config.json").is_file():
        lines += [""] + sensitivity(chains, plan(json.loads((out / "config.json").read_text())))
    lines += ["", "## Figures", ""]
    lines += [f"### {title}\n\n![{title}]({pathlib.Path(p).name})\n" for title, p in figures]
    lines += ["## Every run", "", ("| chain | V m/s | k N m/rad | status | C N^2 m s | d m | T s | arm deg | phase | "
              "violation | replay | failed checks |"), "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["chain"], r["speed"], r["stiffness"])):
        amp = "" if r["arm_amplitude"] is None or (isinstance(r["arm_amplitude"], float) and math.isnan(r["arm_amplitude"])) \
            else f"{r['arm_amplitude']:.1f}"
        lines.append(f"| {r['chain']} | {r['speed']:g} | {r['stiffness']:.3g} | {r['status']} | {r['criterion']:.1f} | "
                     f"{r['step_length']:.3f} | {r['step_time']:.3f} | {amp} | {r['arm_phase']} | "
                     f"{r['max_violation']:.1e} | {r['replay']} | {r['replay_failed']} |")
    path = out / "report.md"
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path
