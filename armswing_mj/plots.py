"""Figures: a replay against its reference (paper Fig. 16/17), speed sweeps."""

from __future__ import annotations

import os
import pathlib

import numpy as np

from armswing_mj.atomic import atomic_path
from armswing_mj.gaitfile import Gait


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | os.PathLike) -> pathlib.Path:
    """Save a matplotlib figure as PNG atomically."""
    path = pathlib.Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120)
    return path


def plot_replay(path: str | os.PathLike, gait: Gait, run, *, first_step: int = 2, steps: int = 2) -> pathlib.Path:
    """Joint angles and torques of leg 1 (and shoulder 1) over ``steps`` steps from ``first_step``:
    MuJoCo's replay (solid) against the optimal gait (dashed), double support shaded."""
    plt = _pyplot()
    names = list(gait.meta["joint_names"])
    acts = list(gait.meta["actuator_names"])
    joints = [j for j in ("hip_1", "knee_1", "ankle_1", "shoulder_1") if j in names]
    t0, t1 = first_step * gait.step_time, (first_step + steps) * gait.step_time
    sel = (run.time >= t0) & (run.time < t1)
    t = run.time[sel]
    fig, (ax_q, ax_tau) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for j, color in zip(joints, ("C0", "C1", "C2", "C3")):
        col = names.index(j)
        ax_q.plot(t, np.degrees(run.qpos[sel, col]), color=color, label=f"{j} replay")
        ax_q.plot(t, np.degrees(run.qpos_ref[sel, col]), color=color, ls="--", lw=1)
        if j in acts:
            a = acts.index(j)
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
    fig.tight_layout()
    out = save_figure(fig, path)
    plt.close(fig)
    return out
