"""armswing-mj: arm swing in optimal planar biped walking, on MuJoCo."""

import os as _os
import sys as _sys

# MuJoCo picks its OpenGL backend when it is imported: on Linux without a display, use EGL
# (off-screen, Mesa's software EGL suffices) unless the user chose one.
if _sys.platform.startswith("linux") and "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

from armswing_mj.model import build_spec, load_model, model_path
from armswing_mj.params import ARM_MODES, DEFAULT_LIMITS, GEOMETRY, BipedGeometry, GaitLimits

__version__ = "0.1.0"


def _register_envs() -> None:
    import gymnasium

    env_id = "armswing_mj/ArmSwingWalker-v0"
    if env_id not in gymnasium.registry:
        gymnasium.register(id=env_id, entry_point="armswing_mj.env:ArmSwingWalkerEnv", max_episode_steps=1000)


_register_envs()

__all__ = [
    "ARM_MODES",
    "DEFAULT_LIMITS",
    "GEOMETRY",
    "BipedGeometry",
    "GaitLimits",
    "__version__",
    "build_spec",
    "load_model",
    "model_path",
]
