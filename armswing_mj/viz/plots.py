"""Figures a reader compares with the paper's: a replay against its reference (Fig. 16/17), torques over a
stride (Figs. 7, 16), ground reactions and ZMP of a step (docs/spec.md sections 3 and 4), the criterion
against the shoulder stiffness (Fig. 12); stick figures: :mod:`armswing_mj.viz.sticks`, what every figure
shares: :mod:`armswing_mj.viz.figure`.
"""

from __future__ import annotations

import math
import os
import pathlib
import types

import mujoco
import numpy as np

from armswing_mj.robot.gaitfile import Gait, grf_columns
from armswing_mj.robot.phases import Phase
from armswing_mj.robot.physics import Physics
from armswing_mj.viz.figure import (
    GAIT_STYLES,
    TORQUE_MARGIN,
    TORQUE_PERCENTILES,
    _as_gait,
    _pyplot,
    gait_label,
    joint_colour,
    robust_limits,
    save_figure,
)
from armswing_mj.viz.sticks import stick_points_qpos


def _torque_span(replayed: list[np.ndarray], reference: list[np.ndarray]) -> tuple[float, float, bool]:
    """A replay plot's torque axis: the reference's range and the 1st-99th percentile of the replay's, plus
    :data:`TORQUE_MARGIN`; and whether the replay's torques reach beyond it (clipped)."""
    lo, hi, clipped = robust_limits(*replayed, margin=0.0) if replayed else (-1.0, 1.0, False)
    if reference:
        lo, hi = min(lo, min(r.min() for r in reference)), max(hi, max(r.max() for r in reference))
        pad = TORQUE_MARGIN * (hi - lo)
        lo, hi = lo - pad, hi + pad
        clipped = any(r.min() < lo or r.max() > hi for r in replayed)
    return lo, hi, clipped


def plot_replay(path: str | os.PathLike, gait: Gait, run, *, first_step: int = 2, steps: int = 2) -> pathlib.Path:
    """Joint angles and torques of leg 1 (and shoulder 1) over ``steps`` steps from ``first_step``:
    MuJoCo's replay (solid) against the optimal gait (dashed), double support shaded (paper Figs. 16, 17).
    The torque axis spans the optimal gait's torques and the 1st-99th percentile of the replay's (plus a
    margin): the contact spikes of the replay's impacts, which would squash the profiles, are clipped and
    the axis says so."""
    plt = _pyplot()
    from matplotlib.lines import Line2D

    physics = Physics.of(gait.arms)
    joints = [j for j in ("hip_1", "knee_1", "ankle_1", "shoulder_1") if j in physics.joint_names]
    t0, t1 = first_step * gait.step_time, (first_step + steps) * gait.step_time
    sel = (run.time >= t0) & (run.time < t1)
    if sel.sum() < 2:  # a walk that fell before those steps: the steps it has
        first_step, steps = 0, max(1, math.ceil(float(run.time[-1]) / gait.step_time))
        sel = run.time < steps * gait.step_time
    t = run.time[sel]
    fig, (ax_q, ax_tau) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    replayed, reference = [], []
    for j in joints:
        colour = joint_colour(j)
        col = physics.qpos_index(j)
        ax_q.plot(t, np.degrees(run.qpos[sel, col]), color=colour)
        ax_q.plot(t, np.degrees(run.qpos_ref[sel, col]), color=colour, ls="--", lw=1)
        if j in physics.actuator_names:
            a = physics.actuator_index(j)
            total, ref = run.tau_ff[sel, a] + run.tau_fb[sel, a], run.tau_ff[sel, a]
            ax_tau.plot(t, total, color=colour)
            ax_tau.plot(t, ref, color=colour, ls="--", lw=1)
            replayed.append(total)
            reference.append(ref)
    lo, hi, clipped = _torque_span(replayed, reference)
    ax_tau.set_ylim(lo, hi)
    for k in range(first_step, first_step + steps):
        for ax in (ax_q, ax_tau):
            ax.axvspan(k * gait.step_time, k * gait.step_time + gait.ds_time, color="0.88", lw=0)
    ax_q.set_ylabel("joint angle [deg]")
    ax_tau.set_ylabel("torque [N m]" + ("\n(impact spikes clipped)" if clipped else ""))
    ax_tau.set_xlabel(f"t [s] (steps {first_step + 1} to {first_step + steps} of the replay; double support shaded)")
    handles = [Line2D([], [], color=joint_colour(j), lw=2, label=j) for j in joints]
    handles += [
        Line2D([], [], color="k", lw=1.5, label="MuJoCo replay"),
        Line2D([], [], color="k", lw=1, ls="--", label="optimal gait (reference)"),
    ]
    fig.legend(
        handles=handles, loc="upper center", fontsize=8, ncol=len(handles), frameon=False, bbox_to_anchor=(0.5, 0.96)
    )
    fig.suptitle(f"{gait_label(gait)}: MuJoCo replay (solid) vs optimal gait (dashed)", fontsize=10)
    ax_tau.set_title(
        "replay torque = feedforward + feedback"
        + (
            f"; axis: the reference's range and the replay's {TORQUE_PERCENTILES[0]:g}-"
            f"{TORQUE_PERCENTILES[1]:g}th percentile (spikes clipped)"
            if clipped
            else ""
        ),
        fontsize=8,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.945))
    return save_figure(fig, path)


def _mark_resonances(ax, stride: float, ks: list[float], period) -> None:
    """Dotted lines where the stride ``stride`` (s) equals j To(k), j = 1..11, over the k range of ``ks``."""
    grid = np.linspace(min(ks), max(ks), 2000)
    ratio = stride / np.array([period(k) for k in grid])
    for j in range(1, 12):
        for c in np.flatnonzero(np.diff(np.sign(ratio - j))):
            ax.axvline(grid[c], color="0.6", lw=0.8, ls=":")
            ax.text(
                grid[c],
                1.005,
                f"j={j}",
                transform=ax.get_xaxis_transform(),
                fontsize=7,
                ha="center",
                va="bottom",
                color="0.35",
            )


def plot_stiffness_scan(path: str | os.PathLike, rows, *, period=None) -> pathlib.Path:
    """Criterion and arm amplitude against shoulder stiffness (paper Fig. 12).

    ``rows``: study rows, dicts (``stiffness``, ``criterion``, ``arm_amplitude``, ``status``,
    ``step_time``, ``speed``, ``mode``, optionally ``replay``: "pass", "fail" or "skipped"); ``period(k)``: the
    arm's natural period, to mark the stiffnesses where the stride 2T of the first converged row equals
    j To(k) (eq. 23). Converged points whose MuJoCo replay failed are drawn hollow.
    """
    plt = _pyplot()
    from matplotlib.lines import Line2D

    rows = sorted((types.SimpleNamespace(**r) for r in rows), key=lambda r: r.stiffness)
    ok = [r for r in rows if r.status == "converged"]
    bad = [r for r in rows if r.status != "converged"]
    failed = [r for r in ok if getattr(r, "replay", None) == "fail"]
    fig, ax_c = plt.subplots(figsize=(8, 4.5))
    ax_a = ax_c.twinx()
    ax_c.plot([r.stiffness for r in ok], [r.criterion for r in ok], "o-", color="C0", ms=3, label="C")
    ax_a.plot([r.stiffness for r in ok], [r.arm_amplitude for r in ok], "s-", color="C3", ms=3, label="max |arm angle|")
    handles = [
        Line2D([], [], color="C0", marker="o", ms=3, label="C"),
        Line2D([], [], color="C3", marker="s", ms=3, label="max |arm angle|"),
    ]
    if failed:
        ax_c.plot(
            [r.stiffness for r in failed], [r.criterion for r in failed], "o", ms=6, mfc="white", mec="C0", zorder=3
        )
        ax_a.plot(
            [r.stiffness for r in failed], [r.arm_amplitude for r in failed], "s", ms=6, mfc="white", mec="C3", zorder=3
        )
        handles.append(Line2D([], [], ls="", marker="o", ms=6, mfc="white", mec="0.3", label="replay failed"))
    if bad:
        ax_c.plot([r.stiffness for r in bad], [min((r.criterion for r in ok), default=0)] * len(bad), "kx")
        handles.append(Line2D([], [], ls="", marker="x", color="k", label="no converged gait"))
    if period is not None and ok:
        _mark_resonances(ax_c, 2 * ok[0].step_time, [r.stiffness for r in rows], period)
    ax_c.set_xlabel("shoulder stiffness k [N m/rad]")
    ax_c.set_ylabel("C [N$^2$ m s]", color="C0")
    ax_a.set_ylabel("max |arm angle| [deg]", color="C3")
    ax_c.legend(handles=handles, loc="upper right", fontsize=8, framealpha=0.9)
    speed = rows[0].speed if rows else float("nan")
    ax_c.set_title(
        f"{rows[0].mode if rows else ''} arms at V = {speed} m/s: criterion and arm amplitude vs k "
        "(dotted: 2T = j To(k) at the first optimum's T)",
        fontsize=9,
        pad=14,
    )
    return save_figure(fig, path)


def plot_fig12(
    path: str | os.PathLike,
    panels,
    *,
    paper_criterion: tuple[float, float],
    paper_amplitude: float,
    k_max: float,
) -> pathlib.Path:
    """Paper Fig. 12 beside its axes: C and the arm amplitude over k, one column per panel.

    ``panels``: (title, step time T of the dotted k_j lines in s, {label: rows}, peaks), rows as for
    :func:`plot_stiffness_scan` (converged ones drawn, in increasing k), peaks a list of (row, j). The
    paper's C axis (``paper_criterion``, N^2 m s) is shaded and its amplitude axis (0 to ``paper_amplitude``
    deg) drawn dashed, so the gap reads off the figure; k from 0 to ``k_max`` N m/rad as in the paper."""
    plt = _pyplot()
    arm = Physics.of("passive").arm
    fig, axes = plt.subplots(2, len(panels), figsize=(6.2 * len(panels), 7.0), sharex=True, squeeze=False)
    for col, (title, step_time, scans, peaks) in enumerate(panels):
        ax_c, ax_a = axes[0, col], axes[1, col]
        ax_c.axhspan(*paper_criterion, color="0.88", zorder=0, label="the paper's C axis")
        top = ax_a.axhline(paper_amplitude, color="0.4", ls="--", lw=0.9, label="the paper's amplitude axis (top)")
        for i, (label, rows) in enumerate(scans.items()):
            ok = sorted((r for r in rows if r["status"] == "converged"), key=lambda r: r["stiffness"])
            ks = [r["stiffness"] for r in ok]
            ax_c.plot(ks, [r["criterion"] for r in ok], "o-", ms=2.5, lw=1.1, color=f"C{i}", label=label)
            ax_a.plot(ks, [r["arm_amplitude"] for r in ok], "s-", ms=2.5, lw=1.1, color=f"C{i}")
        for row, j in peaks:
            ax_a.annotate(
                f"j={j}\nk={row['stiffness']:.1f}",
                (row["stiffness"], row["arm_amplitude"]),
                xytext=(0, 6),
                textcoords="offset points",
                ha="center",
                fontsize=7,
            )
        for j, k in enumerate(arm.resonance_stiffness(step_time, k_max), 1):
            if k >= 0:  # a k_j below zero: gravity alone is stiffer
                for ax in (ax_c, ax_a):
                    ax.axvline(k, color="0.6", lw=0.8, ls=":")
                ax_c.text(k, 1.005, f"k{j}", transform=ax_c.get_xaxis_transform(), fontsize=7, ha="center")
        ax_c.set_title(f"{title}\n(dotted: k_j of eq. 23 at T = {step_time:.3f} s)", fontsize=9, pad=12)
        ax_c.set_ylabel("C [N$^2$ m s]")
        ax_a.set_ylabel("max |arm angle| [deg]")
        ax_a.set_xlabel("shoulder stiffness k [N m/rad]")
        ax_a.set_xlim(0, k_max)
        ax_c.legend(fontsize=7, loc="upper left", framealpha=0.9)
        ax_a.legend(handles=[top], fontsize=7, loc="upper right", framealpha=0.9)
    return save_figure(fig, path)


# stick figures (paper Figs. 4, 5, 15)


# torques over a stride (paper Figs. 7, 16)


def stride(gait: Gait) -> tuple[np.ndarray, np.ndarray]:
    """(t (2N,), tau (2N, nu)) of a stride: the gait's step, then the same step with the legs (and arms)
    relabelled by :attr:`Physics.actuator_swap`, as the multi-step reference walks it."""
    physics = Physics.of(gait.arms)
    physics.check_gait(gait)
    return (
        np.concatenate([gait.t, gait.t + gait.step_time]),
        np.concatenate([gait.tau, gait.tau[:, physics.actuator_swap]]),
    )


def _format_torque_axes(axes, kinds: list[str], t_end: float) -> None:
    """Each joint's panel of a torque comparison: its zero line, title, time span and torque label."""
    for r, kind in enumerate(kinds):
        for c, side in enumerate((1, 2)):
            ax = axes[r, c]
            ax.axhline(0, color="0.6", lw=0.6)
            ax.set_title(f"{kind} {side}", fontsize=9, color=joint_colour(kind), loc="left", y=0.99)
            ax.set_xlim(0, t_end)
            ax.tick_params(labelsize=8)
            if c == 0:
                ax.set_ylabel("Γ [N m]")


def _label_phases(axes, g0: Gait) -> None:
    """The top panels' phase labels (DS, SS of the stance foot) over the stride of ``g0``, the bottom ones'
    time axis."""
    for c in range(2):
        ax = axes[0, c]
        for k, (stance, _) in enumerate(((1, 2), (2, 1))):
            for x, text in (
                (k * g0.step_time + g0.ds_time / 2, "DS"),
                ((k + 0.55) * g0.step_time, f"SS of foot {stance}"),
            ):
                ax.text(
                    x, 0.97, text, transform=ax.get_xaxis_transform(), fontsize=7, ha="center", va="top", color="0.3"
                )
        axes[-1, c].set_xlabel("t [s] (a stride: step 1, then step 2 with the legs swapped)")


def plot_torque_comparison(path: str | os.PathLike, gaits) -> pathlib.Path:
    """The optimal torques of each gait over a stride (two steps, legs swapped in the second), one panel
    per joint: hip, knee, ankle (and shoulder, if a gait actuates it) of side 1 (left) and 2 (right), the
    paper's Figs. 7 and 16; joints in :data:`JOINT_COLOURS`, gaits in :data:`GAIT_STYLES`, double support
    shaded. ``gaits``: :class:`Gait` objects or gait files (e.g. bound and active at 1 m/s)."""
    plt = _pyplot()
    from matplotlib.lines import Line2D

    gaits = [_as_gait(g) for g in gaits]
    if not gaits:
        raise ValueError("plot_torque_comparison needs at least one gait, got none")
    if len(gaits) > len(GAIT_STYLES):
        raise ValueError(f"at most {len(GAIT_STYLES)} gaits in one comparison, got {len(gaits)}")
    kinds = ["hip", "knee", "ankle"]
    if any("shoulder_1" in Physics.of(g.arms).actuator_names for g in gaits):
        kinds.append("shoulder")
    fig, axes = plt.subplots(
        len(kinds), 2, figsize=(11, 2.3 * len(kinds) + 0.8), sharex=True, sharey="row", squeeze=False
    )
    t_end = max(2 * g.step_time for g in gaits)
    for n, g in enumerate(gaits):
        physics = Physics.of(g.arms)
        t, tau = stride(g)
        for r, kind in enumerate(kinds):
            for c, side in enumerate((1, 2)):
                ax = axes[r, c]
                name = f"{kind}_{side}"
                if name in physics.actuator_names:
                    ax.plot(
                        t, tau[:, physics.actuator_index(name)], color=joint_colour(name), ls=GAIT_STYLES[n], lw=1.6
                    )
                for k in range(2):
                    ax.axvspan(k * g.step_time, k * g.step_time + g.ds_time, color="0.5", alpha=0.12, lw=0)
    _format_torque_axes(axes, kinds, t_end)
    _label_phases(axes, gaits[0])
    handles = [Line2D([], [], color="0.2", ls=GAIT_STYLES[n], lw=1.6, label=gait_label(g)) for n, g in enumerate(gaits)]
    handles.append(Line2D([], [], color="0.5", alpha=0.3, lw=8, label=Phase.DOUBLE.label))
    fig.legend(handles=handles, loc="lower center", ncol=min(3, len(handles)), fontsize=8, frameon=False)
    fig.suptitle("Optimal joint torques over a stride (cf. the paper's Figs. 7 and 16)", fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return save_figure(fig, path)


# ground reactions and ZMP (docs/spec.md sections 3, 4 and 6)


def contact_forces(gait: Gait) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per contact, (t, fx, fz) over its phase, N on the foot (the gait file's ``grf``, docs/spec.md
    section 6): heel 1 and toe 2 in double support, foot 1 (flat) in single support."""
    ds, ss = gait.phase == Phase.DOUBLE, gait.phase == Phase.SINGLE
    fx1, fz1, fx2, fz2 = (gait.grf[:, c] for c in grf_columns("fx_1", "fz_1", "fx_2", "fz_2"))
    return {
        "heel 1 (DS)": (gait.t[ds], fx1[ds], fz1[ds]),
        "toe 2 (DS)": (gait.t[ds], fx2[ds], fz2[ds]),
        "foot 1 (SS)": (gait.t[ss], fx1[ss], fz1[ss]),
    }


def centre_of_pressure(gait: Gait) -> np.ndarray:
    """World x of the centre of pressure over the step (N,): the file's ZMP in single support; in double
    support the point where the resultant of the two point forces (heel 1, toe 2) meets the floor."""
    model = Physics.of(gait.arms).model
    data = mujoco.MjData(model)
    cop = np.array(gait.zmp, float)
    fz1, fz2 = (gait.grf[:, c] for c in grf_columns("fz_1", "fz_2"))
    for i in np.flatnonzero(gait.phase == Phase.DOUBLE):
        p = stick_points_qpos(model, data, gait.qpos[i])
        total = fz1[i] + fz2[i]
        cop[i] = (fz1[i] * p["heel_1"][0] + fz2[i] * p["toe_2"][0]) / total if total > 0 else np.nan
    return cop


def _zmp_panel(ax_z, gait: Gait, pts: list[dict]) -> None:
    """The ZMP (centre of pressure) against the support's extent: toe 2 to heel 1 in DS, heel 1 to toe 1
    in SS (``pts``: each sample's stick points)."""
    ds = gait.phase == Phase.DOUBLE
    heel1, toe1, toe2 = (np.array([p[n][0] for p in pts]) for n in ("heel_1", "toe_1", "toe_2"))
    low, high = np.where(ds, toe2, heel1), np.where(ds, heel1, toe1)
    ax_z.fill_between(
        gait.t, low, high, color="0.85", lw=0, step=None, label="support (DS: toe 2 to heel 1; SS: heel 1 to toe 1)"
    )
    ax_z.plot(gait.t, heel1, color="#17397a", lw=0.8, ls=":", label="heel 1 x, toe 1 x (SS)")
    ax_z.plot(gait.t[~ds], toe1[~ds], color="#17397a", lw=0.8, ls=":")
    ax_z.plot(gait.t[ds], toe2[ds], color="#e08a3c", lw=0.8, ls=":", label="toe 2 x (DS)")
    cop = centre_of_pressure(gait)
    ax_z.plot(
        gait.t[ds], cop[ds], color="#7b3294", lw=1.6, ls="--", marker=".", ms=4, label="CoP of the 2 contacts (DS)"
    )
    ax_z.plot(gait.t[~ds], cop[~ds], color="#7b3294", lw=1.8, marker=".", ms=4, label="ZMP (SS)")
    ax_z.set_ylabel("x [m] (world)")
    ax_z.set_xlabel("t [s] (one step)")
    ax_z.set_ylim(min(low.min(), np.nanmin(cop)) - 0.05, max(high.max(), np.nanmax(cop)) + 0.3)
    ax_z.legend(fontsize=7, ncol=2, loc="upper right", framealpha=0.9)


def plot_ground_reactions(path: str | os.PathLike, gait) -> pathlib.Path:
    """Ground reactions of one step: normal and tangential force per contact (heel 1 and toe 2 in double
    support, foot 1 in single support), |fx|/fz against the friction coefficient, and the ZMP (centre of
    pressure) against the support's extent (toe 2 to heel 1 in DS, heel 1 to toe 1 in SS); the impact at
    the end of double support marked with its impulse (docs/spec.md sections 2 to 4 and 6)."""
    plt = _pyplot()
    gait = _as_gait(gait)
    physics = Physics.of(gait.arms)
    model, data = physics.model, mujoco.MjData(physics.model)
    pts = [stick_points_qpos(model, data, q) for q in gait.qpos]
    fig, (ax_f, ax_mu, ax_z) = plt.subplots(
        3, 1, figsize=(8, 8.2), sharex=True, gridspec_kw={"height_ratios": [2.2, 1, 1.6]}
    )
    colours = {"heel 1 (DS)": "#3d6fc4", "toe 2 (DS)": "#e08a3c", "foot 1 (SS)": "#17397a"}
    for name, (t, fx, fz) in contact_forces(gait).items():
        ax_f.plot(t, fz, color=colours[name], lw=1.8, marker=".", ms=4, label=f"{name}: normal fz")
        ax_f.plot(t, fx, color=colours[name], lw=1.3, ls="--", label=f"{name}: tangential fx")
        with np.errstate(divide="ignore", invalid="ignore"):
            ax_mu.plot(t, np.where(fz > 0, np.abs(fx) / fz, np.nan), color=colours[name], lw=1.5, label=name)
    ax_f.axhline(physics.weight, color="0.5", lw=0.8, ls=":")
    ax_f.text(gait.step_time, physics.weight, " m g", va="center", ha="left", fontsize=7, color="0.4")
    ax_f.axhline(0, color="0.6", lw=0.6)
    ax_f.set_ylabel("force on the foot [N]")
    ax_f.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, 1.0), framealpha=0.9)
    ax_f.set_ylim(top=ax_f.get_ylim()[1] * 1.25)
    mu = float(gait.meta.mu)
    ax_mu.axhline(mu, color="#b2182b", lw=1, ls="--")
    ax_mu.text(gait.step_time, mu, f" μ = {mu:g}", va="center", ha="left", fontsize=7, color="#b2182b")
    ax_mu.set_ylim(0, max(1.0, 1.15 * mu))
    ax_mu.set_ylabel("|fx| / fz")
    ax_mu.legend(fontsize=7, ncol=3, loc="upper right")
    _zmp_panel(ax_z, gait, pts)
    ix, iz = gait.impulse[:2]
    for ax in (ax_f, ax_mu, ax_z):
        ax.axvspan(0, gait.ds_time, color="0.5", alpha=0.1, lw=0)
        ax.axvline(gait.ds_time, color="#b2182b", lw=1.2)
    ax_f.annotate(
        f"impact (toe 1 lands)\nI = ({ix:.2f}, {iz:.2f}) N s",
        xy=(gait.ds_time, 0.5),
        xycoords=ax_f.get_xaxis_transform(),
        xytext=(8, 0),
        textcoords="offset points",
        fontsize=7,
        color="#b2182b",
        va="center",
    )
    ax_f.set_title(f"{gait_label(gait)}: ground reactions of a step (DS shaded, impact: red line)", fontsize=9)
    ax_z.set_xlim(0, gait.step_time)
    return save_figure(fig, path)
