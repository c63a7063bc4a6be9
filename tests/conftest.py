"""Test-wide settings: off-screen rendering through EGL (set before mujoco is first imported)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
