"""Build the MuJoCo model of an arm mode from the one MJCF file."""

from __future__ import annotations

import copy
import functools
import importlib.resources
import math
import os
import pathlib

import mujoco

from armswing_mj.params import ARM_JOINTS, ARM_MODES


def model_path() -> pathlib.Path:
    """Path of ``biped2d.xml``: installed as package data ``armswing_mj.models``."""
    return pathlib.Path(str(importlib.resources.files("armswing_mj.models") / "biped2d.xml"))


def check_mode(mode: object) -> str:
    """Return ``mode`` if it is an arm mode, else raise ValueError."""
    if mode not in ARM_MODES:
        raise ValueError(f"arm mode must be one of {', '.join(ARM_MODES)}; got {mode!r}")
    return mode  # type: ignore[return-value]


def check_stiffness(stiffness: object) -> float:
    """Return the shoulder stiffness (N m/rad) as a float if finite and >= 0."""
    try:
        k = float(stiffness)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"shoulder stiffness must be a number >= 0 in N m/rad; got {stiffness!r}") from None
    if not math.isfinite(k) or k < 0:
        raise ValueError(f"shoulder stiffness must be a finite number >= 0 in N m/rad; got {stiffness!r}")
    return k


def build_spec(mode: str = "active", stiffness: float = 0.0, xml_path: str | os.PathLike | None = None) -> mujoco.MjSpec:
    """The :class:`mujoco.MjSpec` of an arm mode.

    bound: shoulder joints and motors removed, the arms welded to the torso.
    active: everything of the XML. passive: shoulder motors removed.
    ``stiffness`` (N m/rad) is the linear shoulder spring of active and passive
    arms, spring reference 0 (arm along the torso); bound arms take none.
    """
    mode = check_mode(mode)
    k = check_stiffness(stiffness)
    if mode == "bound" and k != 0.0:
        raise ValueError(f"bound arms have no shoulder joint to carry a spring; got stiffness {k}")
    path = pathlib.Path(xml_path) if xml_path is not None else model_path()
    if not path.is_file():
        raise ValueError(f"MJCF model file not found: expected an existing file, got {str(path)!r}")
    spec = mujoco.MjSpec.from_file(str(path))
    for name in ARM_JOINTS:
        if mode in ("bound", "passive"):
            spec.delete(spec.actuator(name))
        if mode == "bound":
            spec.delete(spec.joint(name))
        else:
            spec.joint(name).stiffness[0] = k
            spec.joint(name).springref = 0.0
    spec.modelname = f"armswing_biped2d_{mode}"
    return spec


@functools.lru_cache(maxsize=32)
def _compiled(mode: str, stiffness: float) -> mujoco.MjModel:
    return build_spec(mode, stiffness).compile()


def load_model(mode: str = "active", stiffness: float = 0.0) -> mujoco.MjModel:
    """The MuJoCo model of an arm mode (docs/spec.md section 6).

    Args:
      mode: ``bound`` (nq = nv = 9, nu = 6), ``active`` (11, 11, 8) or
        ``passive`` (11, 11, 6).
      stiffness: shoulder spring, N m/rad, finite and >= 0 (0 for bound).

    Returns a fresh copy, so callers may edit it.
    """
    mode = check_mode(mode)
    return copy.deepcopy(_compiled(mode, check_stiffness(stiffness)))
