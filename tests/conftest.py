"""Test-wide settings: off-screen rendering through EGL (set before mujoco is first imported), and the
solver on CasADi's virtual machine whatever compiled libraries the user's cache holds (a library's
rounding sends IPOPT down other paths; tests/test_compiled.py turns it on where it is the subject)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ["ARMSWING_COMPILED"] = "0"
