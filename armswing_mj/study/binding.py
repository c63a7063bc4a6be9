"""Which limits an optimum touches: the binding limits of a gait file, and the project's own bounds.

An optimum sits on some of its limits (its active inequality rows). :func:`binding` names them from the
gait's samples and the limits it records (``Gait.limits``, the rows of eq. 17-18 as
:meth:`~armswing_mj.robot.params.GaitLimits.joint_limits` writes them), to :data:`BIND_SHARE` of a rate,
torque or friction limit and :data:`BIND_RAD` of a range. Clearance and the ZMP are not judged here.

:data:`BOUNDS` lists the bounds of the problem, each with what the paper says of it and why the
project has it; :func:`census` counts the optima of a corpus where each binds, per problem variant
(docs/spec.md section 4 renders it over the committed gaits when the site is built).
"""

from __future__ import annotations

import collections
import functools
import os
from collections.abc import Sequence

import numpy as np

from armswing_mj.robot.gaitfile import Gait, load_gait
from armswing_mj.robot.model import load_model
from armswing_mj.robot.physics import Physics
from armswing_mj.study.corpus import gait_files

#: A limit binds where the optimum comes within this share of it (rates, torques, friction, Tds/T) ...
BIND_SHARE = 1e-3
#: ... or this many rad of a joint's range (m of a step-length bound: 1e-6; N m/rad of a stiffness bound).
BIND_RAD = 1e-3

#: The problem's bounds (the kind :func:`binding` names, what the paper says, why the project has it).
BOUNDS = (
    ("joint rate", "eq. 17, no number", "10 rad/s on each actuated joint's motor (a default of ours)"),
    ("leg torque", "eq. 17, no number", "150 N m hip, knee, ankle: the MJCF's ctrlrange"),
    ("shoulder torque", "eq. 17, no number", "60 N m: the MJCF's ctrlrange"),
    ("friction", "eq. 12-13, no number", "mu = 0.7 (MuJoCo's contacts 1.0: a margin for replay)"),
    ("hip range", "eq. 18, no number", "[-1.6, 1.2] rad, a range of ours"),
    ("knee range", "eq. 18, no number", "[0, 2.4] rad: the knee never hyperextends"),
    ("ankle range", "eq. 18, no number", "[-0.9, 0.9] rad, a range of ours"),
    (
        "shoulder range",
        "Fig. 4: 60 deg on abs(q6), active arms",
        "+-60 deg on the arm's angle from the vertical (`paper`)",
    ),
    ("pitch range", "none (eq. 18 runs over the joints)", "+-0.5 rad of upright: keeps the search off a folded torso"),
    ("Tds/T bound", "none", "[0.02, 0.6]: a double support long enough to sample (Appendix A's split)"),
    ("d bound", "none", "[0.15, 1.2] m: keeps the search between a shuffle and a leap"),
    ("stiffness bound", "Fig. 12's k axis", "[0, 250] N m/rad (a free spring)"),
)


@functools.lru_cache(maxsize=4)
def _physics(mode: str) -> Physics:
    return Physics(load_model(mode))


def binding(gait: Gait) -> list[str]:
    """The limits the optimum ``gait`` touches, in the order of :data:`BOUNDS`, each with its value
    (``joint rate 10``, ``hip torque 150``, ``friction mu 0.7``, ``shoulder range``, ``Tds/T bound``...)."""
    lim, physics = gait.limits, _physics(gait.arms.mode)
    rows = gait.joint_limits
    out = []
    if rows.rates and np.max(np.abs(gait.qvel[:, list(rows.rates)])) >= (1 - BIND_SHARE) * lim.joint_speed_max:
        out.append(f"joint rate {lim.joint_speed_max:g}")
    actuators = physics.actuator_names
    bound = physics.torque_limit.copy()
    if lim.leg_torque_max is not None:
        bound[[i for i, n in enumerate(actuators) if not n.startswith("shoulder")]] = lim.leg_torque_max
    at = np.max(np.abs(gait.tau), axis=0) >= (1 - BIND_SHARE) * bound
    torques = {f"{n.rsplit('_', 1)[0]} torque {b:g}" for n, b, hit in zip(actuators, bound, at, strict=True) if hit}
    out += sorted(torques)
    fx, fz = gait.grf[:, [0, 3]], gait.grf[:, [1, 4]]
    loaded = fz > 1.0
    if loaded.any() and np.max(np.abs(fx[loaded]) / fz[loaded]) >= (1 - BIND_SHARE) * lim.mu:
        out.append(f"friction mu {lim.mu:g}")
    angles = gait.qpos @ rows.angles.T
    for k, joint in enumerate(rows.names):
        if angles[:, k].min() <= rows.lower[k] + BIND_RAD or angles[:, k].max() >= rows.upper[k] - BIND_RAD:
            out.append("pitch range" if joint == "root_pitch" else f"{joint.rsplit('_', 1)[0]} range")
    ratio = gait.ds_time / gait.step_time
    if min(ratio - lim.ds_ratio.lower, lim.ds_ratio.upper - ratio) <= BIND_SHARE * ratio:
        out.append("Tds/T bound")
    if min(gait.step_length - lim.step_length.lower, lim.step_length.upper - gait.step_length) <= 1e-6:
        out.append("d bound")
    if (
        gait.meta.free_stiffness
        and min(gait.stiffness - lim.stiffness.lower, lim.stiffness.upper - gait.stiffness) <= BIND_RAD
    ):
        out.append("stiffness bound")
    order = [kind for kind, _, _ in BOUNDS]
    return sorted(set(out), key=lambda label: next(i for i, kind in enumerate(order) if _kind(label) == kind))


def _kind(label: str) -> str:
    """The :data:`BOUNDS` kind of a :func:`binding` label (``hip torque 150`` -> ``leg torque``)."""
    if label.startswith("joint rate"):
        return "joint rate"
    if label.startswith("friction"):
        return "friction"
    if " torque " in label:
        return "shoulder torque" if label.startswith("shoulder") else "leg torque"
    return label


def kinds(labels: list[str]) -> list[str]:
    """The :data:`BOUNDS` kinds of :func:`binding`'s labels, each once."""
    return list(dict.fromkeys(_kind(label) for label in labels))


def census(
    paths: Sequence[str | os.PathLike[str]],
) -> tuple[dict[str, collections.Counter[str]], collections.Counter[str]]:
    """Over the gait files ``paths`` name (:func:`~armswing_mj.study.corpus.gait_files`): per bound kind of
    :data:`BOUNDS`, the count of optima that bind it per problem variant; and the count of optima per variant."""
    binds: dict[str, collections.Counter[str]] = {kind: collections.Counter() for kind, _, _ in BOUNDS}
    total: collections.Counter[str] = collections.Counter()
    for path in gait_files(paths):
        gait = load_gait(path)
        problem = str(gait.meta.problem)
        total[problem] += 1
        for kind in kinds(binding(gait)):
            binds[kind][problem] += 1
    return binds, total
