"""Test-wide settings: off-screen rendering through EGL (set before mujoco is first imported), the
solver on CasADi's virtual machine whatever compiled libraries the user's cache holds (a library's
rounding sends IPOPT down other paths; tests/test_compiled.py turns it on where it is the subject), and
one BLAS thread per test process unless the caller set one (two xdist workers on two cores: BLAS
threads on top spun 2 of the suite's 15 CPU minutes in the kernel; the solver holds BLAS to one thread
in a solve anyway, and tests/test_optimize.py compares 1 and 2 threads explicitly)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ["ARMSWING_COMPILED"] = "0"
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
