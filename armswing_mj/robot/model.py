"""Build the MuJoCo model of an arm configuration from the one MJCF file (docs/spec.md section 1)."""

from __future__ import annotations

import copy
import functools
import importlib.resources
import os
import pathlib

import mujoco

from armswing_mj.robot.arms import ARM_JOINTS, ArmConfig, as_arms


def model_path() -> pathlib.Path:
    """Path of ``biped2d.xml``: installed as package data ``armswing_mj.models``."""
    return pathlib.Path(str(importlib.resources.files("armswing_mj.models") / "biped2d.xml"))


def build_spec(
    arms: ArmConfig | str = "active",
    *,
    leg_torque_max: float | None = None,
    xml_path: str | os.PathLike[str] | None = None,
) -> mujoco.MjSpec:
    """The :class:`mujoco.MjSpec` of an arm configuration (a mode name: its arms without a spring).

    bound: shoulder joints and motors removed, the arms welded to the torso.
    active: everything of the XML. passive: shoulder motors removed.
    The shoulder spring enters the physics here and only here: the joints' stiffness, spring
    reference 0 (arm along the torso); a free stiffness is built at its start value.
    ``leg_torque_max`` (N m): the hip, knee and ankle motors' ``ctrlrange`` of a limits variant
    (a gait optimised with stronger or weaker legs); None: the MJCF's.
    """
    arms = as_arms(arms)
    path = pathlib.Path(xml_path) if xml_path is not None else model_path()
    if not path.is_file():
        raise ValueError(f"MJCF model file not found: expected an existing file, got {str(path)!r}")
    spec = mujoco.MjSpec.from_file(str(path))
    for name in ARM_JOINTS:
        if not arms.actuated_shoulders:
            spec.delete(spec.actuator(name))
        if not arms.has_shoulders:
            spec.delete(spec.joint(name))
        else:
            spec.joint(name).stiffness[0] = arms.stiffness
            spec.joint(name).springref = 0.0
    if leg_torque_max is not None:
        if not leg_torque_max > 0:
            raise ValueError(f"leg_torque_max must be a positive torque in N m or None; got {leg_torque_max!r}")
        for act in spec.actuators:
            if act.target not in ARM_JOINTS:
                act.ctrlrange = [-leg_torque_max, leg_torque_max]
    spec.modelname = f"armswing_biped2d_{arms.mode}"
    return spec


@functools.lru_cache(maxsize=32)
def _compiled(arms: ArmConfig) -> mujoco.MjModel:
    return build_spec(arms).compile()


def load_model(arms: ArmConfig | str = "active") -> mujoco.MjModel:
    """The MuJoCo model of an arm configuration (docs/spec.md section 6).

    ``bound`` has nq = nv = 9, nu = 6; ``active`` 11, 11, 8; ``passive`` 11, 11, 6.
    Returns a fresh copy, so callers may edit it.
    """
    return copy.deepcopy(_compiled(as_arms(arms).fixed()))
