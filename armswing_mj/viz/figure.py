"""What every figure of the project shares: matplotlib without a display, one colour per joint
(:data:`JOINT_COLOURS`) and per arm mode (:data:`ARM_COLOURS`), one line style per gait
(:data:`GAIT_STYLES`), robust torque axes, and atomic writing."""

from __future__ import annotations

import os
import pathlib

import numpy as np

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import Gait, load_gait

#: One colour per joint (both legs, both arms) in every figure of the project.
JOINT_COLOURS = {"hip": "#1f77b4", "knee": "#ff7f0e", "ankle": "#2ca02c", "shoulder": "#d62728"}


#: One colour per arm mode in every figure that compares them (a free spring: the same colour, square marks).
ARM_COLOURS = {"bound": "#4d4d4d", "active": "#d62728", "passive": "#1f77b4"}


def arm_style(mode: str, free_stiffness: bool = False) -> dict[str, str]:
    """The matplotlib style of a chain of an arm mode: its :data:`ARM_COLOURS` colour, squares for a free
    spring, circles otherwise."""
    if mode not in ARM_COLOURS:
        raise ValueError(f"no colour for arm mode {mode!r}; expected one of {', '.join(ARM_COLOURS)}")
    return {"color": ARM_COLOURS[mode], "marker": "s" if free_stiffness else "o"}


#: Line styles of the gaits compared in one figure, in the order given.
GAIT_STYLES = ("-", "--", ":", "-.")


#: Robust torque axes: the y-range spans these percentiles of the plotted torques, widened by the margin.
TORQUE_PERCENTILES, TORQUE_MARGIN = (1.0, 99.0), 0.15


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | os.PathLike, *, dpi: int = 120, tight: bool = True) -> pathlib.Path:
    """Lay a matplotlib figure out (``tight``, unless it was laid out already), save it atomically (PNG
    unless the suffix says otherwise), close it."""
    path = pathlib.Path(path)
    if tight and fig.get_layout_engine() is None:
        fig.tight_layout()
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".") or "png")
    finally:
        _pyplot().close(fig)
    return path


def joint_colour(name: str) -> str:
    """The colour of a joint or actuator (``hip_1``, ``knee_2``, ``shoulder_1``...) in every figure."""
    base = name[:-2] if name.endswith(("_1", "_2")) else name
    try:
        return JOINT_COLOURS[base]
    except KeyError:
        raise ValueError(
            f"no colour for joint {name!r}; expected one of {', '.join(JOINT_COLOURS)} with _1 or _2"
        ) from None


def gait_label(gait: Gait) -> str:
    """ "active arms, V = 1 m/s, k = 0 N m/rad": how figures name a gait; a gait of another problem than the
    paper's says which (", margins problem"), so that no figure passes it off as the paper's."""
    problem = gait.meta.problem
    other = f", {problem} problem" if problem and problem != "paper" else ""
    return f"{gait.mode} arms, V = {gait.speed:g} m/s, k = {gait.stiffness:g} N m/rad{other}"


def _as_gait(gait) -> Gait:
    return gait if isinstance(gait, Gait) else load_gait(gait)


def robust_limits(*arrays, percentiles=TORQUE_PERCENTILES, margin: float = TORQUE_MARGIN) -> tuple[float, float, bool]:
    """(low, high, clipped): a y-range over the given percentiles of the arrays' finite values, widened by
    ``margin`` of its span on both sides; ``clipped`` says whether some value lies outside it (a spike)."""
    values = np.concatenate([np.ravel(a) for a in arrays])
    values = values[np.isfinite(values)]
    if values.size == 0:
        return -1.0, 1.0, False
    lo, hi = np.percentile(values, percentiles)
    pad = margin * max(hi - lo, 1e-6)
    lo, hi = float(lo - pad), float(hi + pad)
    return lo, hi, bool(values.min() < lo or values.max() > hi)
