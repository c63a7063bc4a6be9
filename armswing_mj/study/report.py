"""The study's report: figures as PNG and DIR/report.md with the findings of
:mod:`armswing_mj.study.findings`."""

from __future__ import annotations

import json
import math
import os
import pathlib

import numpy as np

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.study.config import plan
from armswing_mj.study.findings import arm_period, findings, resonance_lines
from armswing_mj.study.glance import glance_lines
from armswing_mj.study.grouping import (
    best_over_branches,
    by_chain,
    by_problem,
    converged_rows,
    scan_groups,
    speed_chains,
)
from armswing_mj.study.machine import machine_text
from armswing_mj.study.sensitivity import (
    resonance_sensitivity,
    scan_variant_lines,
    sensitivity,
    variant_lines,
    variant_pairs,
)
from armswing_mj.study.storage import StudyRow, read_timing
from armswing_mj.viz.figure import _pyplot, arm_style, joint_colour, save_figure
from armswing_mj.viz.plots import plot_stiffness_scan
from armswing_mj.walk.reference import Reference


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


def figure_criterion(
    path,
    chains,
    *,
    title: str = "Sthenic criterion of the optimal gaits (converged points)",
    dashed: frozenset[str] = frozenset(),
) -> pathlib.Path:
    """C versus V per speed chain of ``chains`` (paper Figs. 6, 13, 18); converged points whose replay
    failed drawn hollow; the chains named in ``dashed`` drawn dashed (a second problem variant)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    failed = False
    for name, rows in speed_chains(chains).items():
        ok = converged_rows(rows)
        style = arm_style(rows[0]["mode"], bool(rows[0].get("free_stiffness")))
        ls = "--" if name in dashed else "-"
        ax.plot([r["speed"] for r in ok], [r["criterion"] for r in ok], ls=ls, ms=3, label=name, **style)
        failed |= _mark_failed_replays(ax, ok, "criterion", style["color"])
    ax.set_xlabel("V [m/s]")
    ax.set_ylabel("C [N$^2$ m s]")
    ax.set_title(title, fontsize=9)
    _failed_legend(ax, failed)
    return save_figure(fig, path)


def figure_ratio(path, chains, *, title: str) -> pathlib.Path | None:
    """C of each arm chain over C of bound arms at the same speed, against V: the few per cent the paper's
    headline is about, which the absolute C axis (to several thousand) hides. None without a bound chain."""
    speed = speed_chains(chains)
    bound = {r["speed"]: r["criterion"] for r in converged_rows(speed.get("bound", []))}
    if not bound:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.axhline(1.0, label="bound arms", **{k: v for k, v in arm_style("bound").items() if k == "color"}, lw=1)
    for name, rows in speed.items():
        ok = [r for r in converged_rows(rows) if r["speed"] in bound]
        if rows[0]["mode"] == "bound" or not ok:
            continue
        style = arm_style(rows[0]["mode"], bool(rows[0].get("free_stiffness")))
        ax.plot([r["speed"] for r in ok], [r["criterion"] / bound[r["speed"]] for r in ok], ms=3, label=name, **style)
    ax.set_xlabel("V [m/s]")
    ax.set_ylabel("C / C(bound arms) at the same V")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def figure_free_stiffness(path, chains) -> pathlib.Path | None:
    """Optimal k versus V for the free-stiffness chains (paper Fig. 14)."""
    free = {n: converged_rows(rs) for n, rs in speed_chains(chains).items() if rs[0].get("free_stiffness")}
    if not free:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    failed = False
    for name, ok in free.items():
        style = arm_style(ok[0]["mode"], True) if ok else {}
        (line,) = ax.plot([r["speed"] for r in ok], [r["stiffness"] for r in ok], "-", ms=3, label=name, **style)
        failed |= _mark_failed_replays(ax, ok, "stiffness", line.get_color())
    ax.set_xlabel("V [m/s]")
    ax.set_ylabel("optimal k [N m/rad]")
    ax.set_title("Optimal shoulder stiffness k of the free-stiffness gaits versus speed (converged points)", fontsize=9)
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
    ax_t.set_title(f"{gait.mode} arms at {gait.meta.speed} m/s: optimal torques and angles", fontsize=9)
    return save_figure(fig, path)


def timing_line(out: pathlib.Path, rows: list[StudyRow]) -> str:
    """The study's wall time over its recorded runs and its core efficiency: the workers' time on the
    points (``work_seconds``) over wall time x workers. "" without a record."""
    runs = read_timing(out)
    if not runs:
        return ""
    wall = sum(r["wall_seconds"] for r in runs)
    capacity = sum(r["wall_seconds"] * r["workers"] for r in runs)
    work = sum(r.get("work_seconds") or 0.0 for r in rows)
    workers = sorted({r["workers"] for r in runs})
    machines = list(dict.fromkeys(machine_text(r["machine"]) for r in runs if r.get("machine")))
    return (
        f"Wall time {wall:.0f} s ({wall / 60:.1f} min) in {len(runs)} run{'s' * (len(runs) > 1)} on "
        f"{'/'.join(map(str, workers))} worker{'s' * (workers != [1])}; the workers spent {work:.0f} s on the points, a core "
        f"efficiency of {work / capacity:.0%}."
        + (
            f" Computed on {'; and on '.join(machines)} (the optima depend on the machine: docs/reproducibility.md)."
            if machines
            else ""
        )
    )


def write_report(out_dir: str | os.PathLike, rows: list[StudyRow]) -> pathlib.Path:
    """Figures and DIR/report.md from the study's rows. The paper's findings are judged on the `paper`
    problem's chains (on the study's only variant if it has no `paper` chains); the other variant's
    chains are set beside them (:func:`variant_lines`)."""
    out = pathlib.Path(out_dir)
    everything = by_chain(rows)
    variants = by_problem(everything)
    primary_name, chains = next(iter(variants.items()), ("paper", {}))
    config = json.loads((out / "config.json").read_text()) if (out / "config.json").is_file() else None
    plan_chains = plan(config) if config is not None else []
    figures = _speed_figures(out, chains, primary_name) + _other_figures(out, chains, everything, plan_chains)
    steps = config.get("replay_steps", 10) if config is not None else 10  # the study's replay, steps
    lines = ["# armswing-mj study report", ""] + _variant_counts(variants, steps)
    timing = timing_line(out, rows)
    lines += [""] + ([timing, ""] if timing else [])
    lines += [
        f"## Findings of the paper, with ours (`{primary_name}` problem)",
        "",
        "| finding | ours | verdict |",
        "|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {v} |" for a, b, v in findings(chains, folder=out)]
    glance = glance_lines(everything)
    if glance:
        lines += ["", "## At a glance", ""] + glance
    resonances = resonance_lines(chains)
    if resonances:
        lines += [""] + resonances
    lines += [""] + variant_lines(everything, plan_chains) + scan_variant_lines(everything, plan_chains)
    if plan_chains:
        lines += sensitivity(chains, plan_chains) + resonance_sensitivity(chains, plan_chains)
    lines += ["", "## Figures", ""]
    lines += [f"### {title}\n\n![{title}]({pathlib.Path(p).name})\n" for title, p in figures]
    lines += _run_table(rows)
    path = out / "report.md"
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


Figures = list[tuple[str, "str | os.PathLike[str]"]]


def _speed_figures(out: pathlib.Path, chains: dict[str, list[StudyRow]], primary_name: str) -> Figures:
    """C against V: the fixed-k chains (Fig. 6), the arms with and without a free spring (Fig. 13) and every
    arm mode (Fig. 18), each drawn if the study has its chains."""
    speed = speed_chains(chains)
    figures: Figures = []
    fixed = {n: rs for n, rs in speed.items() if not rs[0].get("free_stiffness")}
    if fixed:
        title = f"Sthenic criterion, {primary_name} problem (converged points)"
        path = figure_criterion(out / "fig_criterion.png", fixed, title=title)
        figures.append(("C versus V, bound, active and passive arms (Fig. 6)", path))
    title = f"C relative to bound arms at the same speed, {primary_name} problem (converged points)"
    ratio = figure_ratio(out / "fig_ratio.png", chains, title=title)
    if ratio:
        figures.append(("C / C(bound) versus V: the gain of swinging the arms (Fig. 6, relative)", ratio))
    springs = {n: rs for n, rs in speed.items() if rs[0]["mode"] != "bound"}
    if any(rs[0].get("free_stiffness") for rs in springs.values()):
        title = f"Swinging arms with and without a spring, {primary_name} problem"
        path = figure_criterion(out / "fig_springs.png", springs, title=title)
        figures.append(("C versus V, arms with and without a free spring (Fig. 13)", path))
        title = f"Every arm mode, {primary_name} problem (converged points)"
        figures.append(
            ("C versus V, every arm mode (Fig. 18)", figure_criterion(out / "fig_all_modes.png", speed, title=title))
        )
    return figures


def _other_figures(
    out: pathlib.Path, chains: dict[str, list[StudyRow]], everything: dict[str, list[StudyRow]], plan_chains: list
) -> Figures:
    """The optimal k against V (Fig. 14), the k scans (Fig. 12, each branch and their lower C), both problem
    variants, and the torques and angles of active arms at 1 m/s (Fig. 16/17), where the study has them."""
    figures: Figures = []
    k_fig = figure_free_stiffness(out / "fig_optimal_k.png", chains)
    if k_fig:
        figures.append(("Optimal stiffness versus V (Fig. 14)", k_fig))
    for group in scan_groups(chains):
        if len(group) > 1:
            title = f"C and arm amplitude versus k, the lower C of {' and '.join(group)} (Fig. 12)"
            figures.append(
                (title, plot_stiffness_scan(out / "fig_passive_k.png", best_over_branches(group), period=arm_period))
            )
        for name, rs in group.items():
            title = f"C and arm amplitude versus k, {name} (Fig. 12, one branch)"
            figures.append((title, plot_stiffness_scan(out / f"fig_{name}.png", rs, period=arm_period)))
    pairs = variant_pairs(everything, plan_chains)
    if pairs:
        paired = {n: everything[n] for pair in pairs for n in pair}
        title = "The paper problem (solid) against the margins (dashed)"
        path = figure_criterion(out / "fig_variants.png", paired, dashed=frozenset(o for _, o in pairs), title=title)
        figures.append(("C versus V on both problem variants (margins dashed)", path))
    active = [r for r in chains.get("active", []) if r["status"] == "converged" and abs(r["speed"] - 1.0) < 1e-9]
    if active:
        path = figure_profiles(out / "fig_profiles_active_1.0.png", out / active[0]["gait_file"])
        figures.append(("Torques and angles at 1 m/s, active arms (Fig. 16/17)", path))
    return figures


def _variant_counts(variants: dict[str, dict[str, list[StudyRow]]], steps: int) -> list[str]:
    """A line per problem variant: its runs, how many converged, how many of those walk ``steps`` steps (the
    study's replay)."""
    lines = []
    for name, group in variants.items():
        vrows = [r for rs in group.values() for r in rs]
        n, ok = len(vrows), sum(r["status"] == "converged" for r in vrows)
        passed = sum(r["replay"] == "pass" for r in vrows)
        lines.append(
            f"- `{name}` problem: {n} runs, {ok} converged ({ok / max(n, 1):.0%}), {passed} of the converged "
            f"walk {steps} steps and pass every replay check ({passed / max(ok, 1):.0%})."
        )
    return lines


def _run_table(rows: list[StudyRow]) -> list[str]:
    """The report's table of every run, by chain, speed and stiffness."""
    lines = [
        "## Every run",
        "",
        (
            "| chain | problem | V m/s | k N m/rad | status | C N^2 m s | d m | T s | arm deg | "
            "phase | violation | replay | failed checks |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=lambda r: (r["chain"], r["speed"], r["stiffness"])):
        amp = (
            ""
            if r["arm_amplitude"] is None or (isinstance(r["arm_amplitude"], float) and math.isnan(r["arm_amplitude"]))
            else f"{r['arm_amplitude']:.1f}"
        )
        lines.append(
            f"| {r['chain']} | {r.get('problem', '')} | {r['speed']:g} | {r['stiffness']:.3g} | {r['status']} | "
            f"{r['criterion']:.1f} | "
            f"{r['step_length']:.3f} | {r['step_time']:.3f} | {amp} | {r['arm_phase']} | "
            f"{r['max_violation']:.1e} | {r['replay']} | {r['replay_failed']} |"
        )
    return lines
