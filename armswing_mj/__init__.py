"""armswing-mj: arm swing in optimal planar biped walking, on MuJoCo."""

from armswing_mj.model import build_spec, load_model, model_path
from armswing_mj.params import ARM_MODES, DEFAULT_LIMITS, GEOMETRY, BipedGeometry, GaitLimits

__version__ = "0.1.0"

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
