"""armswing-mj: arm swing in optimal planar biped walking, on MuJoCo.

The package is a stack of sub-packages, each importing only those below it (docs/spec.md section 7):
``robot`` (the MJCF model, its named read-out, kinematics, inverse dynamics, the gait file),
``optim`` (the gait optimiser), ``walk`` (reference, controller, replay and its checks, rendering,
the gymnasium env), ``study`` (the paper's study and its report), and, on top, the Python face
(:mod:`armswing_mj.api`: ``load_model``, ``optimize``, ``replay``, ``render_video``, ``make_env``, ``load_gait``) and the ``cli``.
The face is imported on first use, so ``import armswing_mj`` stays light (no CasADi, no gymnasium).
"""

import importlib.metadata as _metadata
import os as _os
import sys as _sys

# MuJoCo picks its OpenGL backend when it is imported: on Linux without a display, use EGL
# (off-screen, Mesa's software EGL suffices) unless the user chose one.
if _sys.platform.startswith("linux") and "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

__version__ = _metadata.version("armswing-mj")
__all__ = [
    "Gait",
    "NotConverged",
    "Report",
    "__version__",
    "load_gait",
    "load_model",
    "make_env",
    "optimize",
    "render_video",
    "replay",
    "write_gait",
]
_API = frozenset(__all__) - {"__version__"}


def __getattr__(name: str):
    if name in _API:
        from armswing_mj import api

        return getattr(api, name)
    raise AttributeError(f"module 'armswing_mj' has no attribute {name!r}")
