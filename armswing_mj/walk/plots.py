"""Figures: a replay against its reference (paper Fig. 16/17), speed sweeps."""

from __future__ import annotations

import os
import pathlib
import types

import numpy as np

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.physics import Physics


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | os.PathLike) -> pathlib.Path:
    """Lay a matplotlib figure out, save it atomically (PNG unless the suffix says otherwise), close it."""
    path = pathlib.Path(path)
    fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, format=path.suffix.lstrip(".") or "png")
    finally:
        _pyplot().close(fig)
    return path


def plot_replay(path: str | os.PathLike, gait: Gait, run, *, first_step: int = 2, steps: int = 2) -> pathlib.Path:
    """Joint angles and torques of leg 1 (and shoulder 1) over ``steps`` steps from ``first_step``:
    MuJoCo's replay (solid) against the optimal gait (dashed), double support shaded."""
    plt = _pyplot()
    physics = Physics.of(gait.arms)
    joints = [j for j in ("hip_1", "knee_1", "ankle_1", "shoulder_1") if j in physics.joint_names]
    t0, t1 = first_step * gait.step_time, (first_step + steps) * gait.step_time
    sel = (run.time >= t0) & (run.time < t1)
    t = run.time[sel]
    fig, (ax_q, ax_tau) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for j, color in zip(joints, ("C0", "C1", "C2", "C3")):
        col = physics.qpos_index(j)
        ax_q.plot(t, np.degrees(run.qpos[sel, col]), color=color, label=f"{j} replay")
        ax_q.plot(t, np.degrees(run.qpos_ref[sel, col]), color=color, ls="--", lw=1)
        if j in physics.actuator_names:
            a = physics.actuator_index(j)
            ax_tau.plot(t, run.tau_ff[sel, a] + run.tau_fb[sel, a], color=color, label=f"{j} replay")
            ax_tau.plot(t, run.tau_ff[sel, a], color=color, ls="--", lw=1)
    for k in range(first_step, first_step + steps):
        for ax in (ax_q, ax_tau):
            ax.axvspan(k * gait.step_time, k * gait.step_time + gait.ds_time, color="0.85", lw=0)
    ax_q.set_ylabel("joint angle [deg]")
    ax_tau.set_ylabel("torque [N m]")
    ax_tau.set_xlabel("t [s]")
    ax_q.legend(loc="upper right", fontsize=8, ncol=2)
    ax_q.set_title(f"{gait.mode} arms, V = {gait.meta['speed']} m/s: replay (solid) vs optimal gait (dashed); "
                   "DS shaded", fontsize=9)
    return save_figure(fig, path)


def plot_stiffness_scan(path: str | os.PathLike, rows, *, period=None) -> pathlib.Path:
    """Criterion and arm amplitude against shoulder stiffness (paper Fig. 12).

    ``rows``: study rows, dicts (``stiffness``, ``criterion``, ``arm_amplitude``, ``status``,
    ``step_time``, ``speed``, ``mode``); ``period(k)``: the arm's natural period, to mark the stiffnesses where
    the stride 2T of the first converged row equals j To(k) (eq. 23).
    """
    plt = _pyplot()
    rows = [types.SimpleNamespace(**r) for r in rows]
    ok = [r for r in rows if r.status == "converged"]
    bad = [r for r in rows if r.status != "converged"]
    fig, ax_c = plt.subplots(figsize=(8, 4.5))
    ax_a = ax_c.twinx()
    ax_c.plot([r.stiffness for r in ok], [r.criterion for r in ok], "o-", color="C0", ms=3, label="C")
    ax_a.plot([r.stiffness for r in ok], [r.arm_amplitude for r in ok], "s-", color="C3", ms=3, label="max |arm angle|")
    if bad:
        ax_c.plot([r.stiffness for r in bad], [min((r.criterion for r in ok), default=0)] * len(bad), "kx",
                  label="no converged gait")
    if period is not None and ok:
        stride = 2 * ok[0].step_time
        ks = np.linspace(min(r.stiffness for r in rows), max(r.stiffness for r in rows), 2000)
        ratio = stride / np.array([period(k) for k in ks])
        for j in range(1, 12):
            cross = np.flatnonzero(np.diff(np.sign(ratio - j)))
            for c in cross:
                ax_c.axvline(ks[c], color="0.7", lw=0.8, ls=":")
                ax_c.text(ks[c], ax_c.get_ylim()[1], f"j={j}", fontsize=7, ha="center", va="bottom", color="0.4")
    ax_c.set_xlabel("shoulder stiffness k [N m/rad]")
    ax_c.set_ylabel("C [N$^2$ m s]", color="C0")
    ax_a.set_ylabel("max |arm angle| [deg]", color="C3")
    lines = ax_c.get_legend_handles_labels()[0] + ax_a.get_legend_handles_labels()[0]
    ax_c.legend(lines, [ln.get_label() for ln in lines], loc="upper right", fontsize=8)
    speed = rows[0].speed if rows else float("nan")
    ax_c.set_title(f"{rows[0].mode if rows else ''} arms at V = {speed} m/s: criterion and arm amplitude vs k "
                   "(dotted: 2T = j To(k) at the first optimum's T)", fontsize=9)
    return save_figure(fig, path)
