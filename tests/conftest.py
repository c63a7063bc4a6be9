"""Test-wide settings: off-screen rendering through EGL (set before mujoco is first imported), the
solver on CasADi's virtual machine whatever compiled libraries the user's cache holds (a library's
rounding sends IPOPT down other paths; tests/test_compiled.py turns it on where it is the subject), and
one BLAS thread per test process unless the caller set one (two xdist workers on two cores: BLAS
threads on top spun 2 of the suite's 15 CPU minutes in the kernel; the solver holds BLAS to one thread
in a solve anyway, and tests/test_optimize.py compares 1 and 2 threads explicitly)."""

import importlib.util
import os
import pathlib
import sys
import types

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ["ARMSWING_COMPILED"] = "0"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


ROOT = pathlib.Path(__file__).resolve().parents[1]


def load_script(relative: str) -> types.ModuleType:
    """A script of the repository (``scripts/NAME.py``, ``examples/NAME.py``) as a module, to test its
    functions; registered in ``sys.modules`` under its file's stem (a dataclass looks its module up there)."""
    path = ROOT / relative
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None, path
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module
