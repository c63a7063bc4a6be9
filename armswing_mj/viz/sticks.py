"""Stick figures of the biped (the paper's Figs. 4, 5, 15): a configuration's points from MuJoCo, the
strip of one step per gait, and the README's picture. A side of the body has one colour
(:data:`STICK_COLOURS`: side 1 dark blue, side 2 light orange, the hues of the MJCF's legs).
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Sequence

import mujoco
import numpy as np

from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.phases import Phase
from armswing_mj.robot.physics import Physics
from armswing_mj.viz.figure import (
    _as_gait,
    _pyplot,
    gait_label,
    save_figure,
)

#: Stick-figure colours: the torso grey, leg and arm 1 dark, leg and arm 2 light.
STICK_COLOURS = {"torso": "0.25", "leg_1": "#17397a", "arm_1": "#3d6fc4", "leg_2": "#ee9a4d", "arm_2": "#f3b877"}


#: Line widths (points): arm 2, behind, wider than arm 1, so arms swinging in phase still show both.
STICK_WIDTHS = {"arm_1": 1.7, "arm_2": 3.2, "torso": 2.2, "leg_1": 2.4, "leg_2": 2.4}


#: The polylines of a stick figure, drawn in this order (side 2 behind, side 1 in front), by point name.
STICK_LINES = {
    "leg_2": ("hip", "knee_2", "ankle_2", "heel_2", "toe_2", "ankle_2"),
    "arm_2": ("shoulder", "hand_2"),
    "torso": ("hip", "shoulder", "head"),
    "leg_1": ("hip", "knee_1", "ankle_1", "heel_1", "toe_1", "ankle_1"),
    "arm_1": ("shoulder", "hand_1"),
}


def stick_points_qpos(model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray) -> dict[str, np.ndarray]:
    """The named (x, z) points of a stick figure of configuration ``qpos`` (nq,), by ``mj_kinematics``:
    hip and shoulder (sites), head (its geom's centre), knee_i, ankle_i (body origins of tibia_i, foot_i),
    heel_i, toe_i (sites), hand_i (the far end of arm_i's capsule, which starts at the shoulder)."""
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    xz = [0, 2]
    out = {
        "hip": data.site("hip").xpos[xz].copy(),
        "shoulder": data.site("shoulder").xpos[xz].copy(),
        "head": data.geom("head").xpos[xz].copy(),
    }
    for i in (1, 2):
        out[f"knee_{i}"] = data.body(f"tibia_{i}").xpos[xz].copy()
        out[f"ankle_{i}"] = data.body(f"foot_{i}").xpos[xz].copy()
        out[f"heel_{i}"] = data.site(f"heel_{i}").xpos[xz].copy()
        out[f"toe_{i}"] = data.site(f"toe_{i}").xpos[xz].copy()
        out[f"hand_{i}"] = 2 * data.geom(f"arm_{i}").xpos[xz] - data.body(f"arm_{i}").xpos[xz]
    return out


def stick_points(gait: Gait, sample: int) -> dict[str, np.ndarray]:
    """The stick figure's named (x, z) points (m, world) of a gait's sample ``sample`` (see
    :func:`stick_points_qpos`)."""
    if not (isinstance(sample, (int, np.integer)) and -len(gait.t) <= sample < len(gait.t)):
        raise ValueError(f"sample must be an index into the gait's {len(gait.t)} samples, got {sample!r}")
    model = Physics.of(gait.arms).model
    return stick_points_qpos(model, mujoco.MjData(model), gait.qpos[sample])


def stick_polylines(points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The polylines of :data:`STICK_LINES` as (n, 2) arrays of (x, z), from :func:`stick_points`."""
    return {name: np.array([points[p] for p in names]) for name, names in STICK_LINES.items()}


def strip_samples(gait: Gait, frames: int | Sequence[int]) -> list[int]:
    """The samples a strip draws: ``frames`` indices as given, or for a count n >= 3: the start of double
    support, the impact (the last DS sample) and n - 2 samples of single support evenly spaced in time up
    to the end of the step."""
    n = len(gait.t)
    if isinstance(frames, (int, np.integer)):
        if not 3 <= frames <= n:
            raise ValueError(
                f"frames must be a count in [3, {n}] (the gait's samples) or a list of sample indices, got {frames!r}"
            )
        ss = np.flatnonzero(gait.phase == Phase.SINGLE)[1:]  # the first SS sample is the impact again
        times = np.linspace(gait.t[ss[0]], gait.t[-1], frames - 2)
        picks = [int(ss[np.argmin(np.abs(gait.t[ss] - t))]) for t in times]
        return [0, gait.n_ds - 1] + sorted(set(picks), key=picks.index)
    picks = [int(i) for i in frames]
    if not picks or any(not -n <= i < n for i in picks):
        raise ValueError(f"frames must be sample indices in [0, {n}), got {list(frames)!r}")
    return [i % n for i in picks]


def _strip_rows(gaits, frames, spread):
    """Per gait (gait, samples, stick points of each sample), and the common extent (x0, x1, z1) in m."""
    if not (isinstance(spread, (int, float)) and not isinstance(spread, bool) and 0 <= spread <= 2):
        raise ValueError(f"spread must be a number of metres in [0, 2], got {spread!r}")
    drawn = []
    for g in gaits:
        model = Physics.of(g.arms).model
        data = mujoco.MjData(model)
        samples = strip_samples(g, frames)
        drawn.append((g, samples, [stick_points_qpos(model, data, g.qpos[s]) for s in samples]))
    x_all = np.array([p[0] + k * spread for _, _, pts in drawn for k, f in enumerate(pts) for p in f.values()])
    z1 = max(p[1] for _, _, pts in drawn for f in pts for p in f.values()) + 0.22
    return drawn, (float(x_all.min() - 0.12), float(x_all.max() + 0.12), float(z1))


def _draw_strip_row(ax, row: int, gait: Gait, samples, points, spread: float, extent, *, times: bool = True) -> None:
    """One row of stick figures into ``ax`` (gids ``ROW/SAMPLE/LINE``), the floor, the DS frames marked."""
    from matplotlib.patches import Circle

    x0, x1, z1 = extent
    head_r = float(Physics.of(gait.arms).model.geom("head").size[0])
    ax.axhline(0.0, color="0.35", lw=1.2, zorder=0)
    ax.fill_between([x0, x1], [-0.06, -0.06], [0, 0], color="0.9", lw=0, zorder=0)
    for k, (s, p) in enumerate(zip(samples, points)):
        dx = np.array([k * spread, 0.0])
        ds = gait.phase[s] == 0
        for name, line in stick_polylines(p).items():
            xy = line + dx
            ax.plot(
                xy[:, 0],
                xy[:, 1],
                color=STICK_COLOURS[name],
                lw=STICK_WIDTHS.get(name, 2.2),
                solid_capstyle="round",
                gid=f"{row}/{s}/{name}",
                zorder=2 if name.endswith("_2") else 3,
            )
        head = p["head"] + dx
        ax.add_patch(Circle(tuple(head), head_r, fc="white", ec=STICK_COLOURS["torso"], lw=1.6, zorder=3.5))
        label = "impact" if s == gait.n_ds - 1 else "DS" if ds else ""
        if times or label:
            ax.text(
                head[0],
                head[1] + head_r + 0.03,
                (f"{gait.t[s]:.2f} s" if times else "") + ("\n" if times and label else "") + label,
                ha="center",
                va="bottom",
                fontsize=7,
                color="#b2182b" if ds else "0.3",
            )
        if ds:  # the two contacts of double support: heel 1 and toe 2
            contacts = np.array([p["heel_1"], p["toe_2"]]) + dx
            ax.plot(contacts[:, 0], contacts[:, 1], ls="", marker="^", ms=6, color="#b2182b", zorder=4)
    ax.set_xlim(x0, x1)
    ax.set_ylim(-0.06, z1)
    ax.set_aspect("equal")
    ax.set_yticks([0, 0.5, 1.0, 1.5])
    ax.tick_params(labelsize=7)


def _strip_legend_handles():
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], color=STICK_COLOURS[n], lw=STICK_WIDTHS[n], label=n.replace("_", " "))
        for n in ("leg_1", "arm_1", "leg_2", "arm_2")
    ]
    handles.append(Line2D([], [], ls="", marker="^", color="#b2182b", label="DS contacts (heel 1, toe 2)"))
    return handles


def step_strip_figure(gaits, *, frames: int | Sequence[int] = 8, spread: float = 0.35):
    """The figure of :func:`plot_step_strip`; every drawn polyline has the gid ``ROW/SAMPLE/LINE``
    (LINE a key of :data:`STICK_LINES`), its data the stick points shifted by ``FRAME * spread`` in x."""
    plt = _pyplot()
    gaits = [_as_gait(g) for g in gaits]
    if not gaits:
        raise ValueError("plot_step_strip needs at least one gait, got none")
    drawn, extent = _strip_rows(gaits, frames, spread)
    x0, x1, z1 = extent
    width = min(13.0, max(7.0, 3.2 * (x1 - x0)))
    row_height = width * (z1 + 0.06) / (x1 - x0) + 0.4
    height = row_height * len(gaits) + 0.6
    fig, axes = plt.subplots(len(gaits), 1, figsize=(width, height), squeeze=False)
    for row, (ax, (g, samples, pts)) in enumerate(zip(axes[:, 0], drawn)):
        _draw_strip_row(ax, row, g, samples, pts, spread, extent)
        ax.set_ylabel("z [m]", fontsize=8)
        ax.set_title(
            f"{gait_label(g)}: one step, d = {g.step_length:.3f} m, T = {g.step_time:.3f} s, DS {g.ds_time:.3f} s",
            fontsize=9,
            loc="left",
        )
    axes[-1, 0].set_xlabel(
        "x [m] (world" + (f"; frame n drawn n x {spread:g} m further on" if spread else "") + ")", fontsize=8
    )
    fig.legend(handles=_strip_legend_handles(), loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.35 / height, 1, 1))
    return fig


def plot_step_strip(
    path: str | os.PathLike, gaits, *, frames: int | Sequence[int] = 8, spread: float = 0.35
) -> pathlib.Path:
    """Stick figures of one step per gait (a row per gait, labelled mode, speed and k), as the paper's
    Figs. 4, 5 and 15: the model's kinematics (``mj_kinematics`` of each drawn sample, :func:`stick_points`),
    leg and arm 1 dark, 2 light, the floor, the double-support frames and their contacts marked.

    ``gaits``: :class:`Gait` objects or gait files; ``frames``: a count (see :func:`strip_samples`) or sample
    indices; ``spread``: metres added in x per frame (0: world x, the figures overlap as in the paper)."""
    return save_figure(step_strip_figure(gaits, frames=frames, spread=spread), path)


def plot_readme(
    path: str | os.PathLike,
    gait,
    image: np.ndarray,
    *,
    frames: int | Sequence[int] = 7,
    spread: float = 0.3,
    caption: str = "MuJoCo replay (green halo: the optimal gait)",
) -> pathlib.Path:
    """A compact picture for the README: ``image`` (a rendered frame, (h, w, 3) uint8, e.g. of
    :func:`armswing_mj.viz.render.write_readme_figure`) beside the stick strip of one step of ``gait``
    (:func:`plot_step_strip`, the paper's Figs. 4 and 15)."""
    plt = _pyplot()
    gait = _as_gait(gait)
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] not in (3, 4) or min(image.shape[:2]) < 16:
        raise ValueError(f"image must be an (h, w, 3) picture of at least 16 px, got shape {image.shape}")
    drawn, extent = _strip_rows([gait], frames, spread)
    x0, x1, z1 = extent
    strip_aspect = (x1 - x0) / (z1 + 0.06)
    image_aspect = image.shape[1] / image.shape[0]
    height, margins = 3.4, 0.95  # inches: the figure, and its title, captions and legend
    fig = plt.figure(figsize=((height - margins) * (image_aspect + strip_aspect) + 0.35, height))
    grid = fig.add_gridspec(1, 2, width_ratios=[image_aspect, strip_aspect], wspace=0.03)
    ax_i, ax_s = fig.add_subplot(grid[0]), fig.add_subplot(grid[1])
    ax_i.imshow(image)
    ax_i.set_axis_off()
    ax_i.set_title(caption, fontsize=8)
    g, samples, pts = drawn[0]
    _draw_strip_row(ax_s, 0, g, samples, pts, spread, extent, times=False)
    ax_s.set_axis_off()
    ax_s.set_title("one optimal step (stick figures from the model's kinematics; DS frames marked)", fontsize=8)
    fig.legend(
        handles=_strip_legend_handles(),
        loc="lower right",
        ncol=5,
        fontsize=7,
        frameon=False,
        bbox_to_anchor=(0.99, 0.0),
    )
    fig.suptitle(
        f"Planar 9-link biped of Kaddar, Aoustin and Chevallereau (2015) in MuJoCo\n{gait_label(gait)}", fontsize=10
    )
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.1, top=0.8)
    return save_figure(fig, path, dpi=150, tight=False)
