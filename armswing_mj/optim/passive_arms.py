"""Passive arms: each arm a pendulum hanging from the moving shoulder (eq. 9), integrated by RK4.

With the locomotor motion prescribed, the arm rows of eq. 1 with zero shoulder
torque are, for an arm of mass m, CoM at l below the shoulder, inertia I_S about
the shoulder, absolute angle phi = root_pitch + s and shoulder spring k:

    I_S phi'' = -m l [(g + a_z) sin(phi) - a_x cos(phi)] - k s

(a_x, a_z) the shoulder's acceleration. This is eq. 9 written in the shoulder's
frame (tests check it against the MuJoCo rows); the two arms are independent
given the torso's motion. RK4 with fixed steps, the locomotor motion sampled at
the steps and their midpoints.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def rk4_steps(
    acceleration: Callable[[int, Any], Any], h: Any, q: Any, v: Any, steps: int
) -> tuple[list[Any], list[Any]]:
    """Classical RK4 of q'' = acceleration(j, q), the forcing sampled at index j: 2n at the start of
    step n, 2n + 1 at its midpoint, 2n + 2 at its end. Returns the positions and rates at the step
    points, lists of steps + 1. Works on any number type (CasADi symbols in the transcription)."""
    qs, vs = [q], [v]
    for n in range(steps):
        i = 2 * n
        a1 = acceleration(i, q)
        q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
        a2 = acceleration(i + 1, q2)
        q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = acceleration(i + 1, q3)
        q4, v4 = q + h * v3, v + h * a3
        a4 = acceleration(i + 2, q4)
        q, v = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4), v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        qs.append(q)
        vs.append(v)
    return qs, vs


def arm_swing(arm_angles: np.ndarray) -> tuple[float, str]:
    """(maximum amplitude in degrees, phase relation) of the two arms' angles (N, 2) over a step.

    With eq. 10 the step after this one has the arms swapped, so arms in opposite phase
    (s2 = -s1) repeat every stride 2T and arms in phase (s2 = s1) every step T. The
    relation is "opposite" or "in phase" by the sign of the correlation of s1 and s2
    (|r| > 0.5), else "mixed"; "still" below 0.5 degrees.
    """
    amplitude = float(np.degrees(np.abs(arm_angles).max()))
    if amplitude < 0.5:
        return amplitude, "still"
    r = float(np.corrcoef(arm_angles[:, 0], arm_angles[:, 1])[0, 1])
    return amplitude, "opposite" if r < -0.5 else "in phase" if r > 0.5 else "mixed"


def resonance_order(stride: float, period: float) -> int:
    """j of eq. 23: the integer nearest to 2T / To."""
    return max(1, round(stride / period))
