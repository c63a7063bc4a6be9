"""The env's random pushes: one in each interval of an episode, drawn at reset from the env's seeded
generator (the Pushes section of :class:`~armswing_mj.walk.env.ArmSwingWalkerEnv`)."""

from __future__ import annotations

import math

import numpy as np

from armswing_mj.walk.push import PUSH_DURATION


def draw_pushes(
    rng: np.random.Generator, *, duration: float, interval: float, impulse: tuple[float, float] | None
) -> np.ndarray:
    """The pushes of an episode of ``duration`` s, (n, 3): start time s, impulse N s, direction +-1.

    One push in each ``interval`` s, at a uniform time of the interval (its last :data:`PUSH_DURATION`
    left out), of a uniform impulse in ``impulse`` = (low, high) N s, forward or backward with equal
    chance; none when ``impulse`` is None.
    """
    if impulse is None:
        return np.zeros((0, 3))
    n = math.ceil(duration / interval)
    start = (np.arange(n) + rng.uniform(0.0, 1.0, n) * (1 - PUSH_DURATION / interval)) * interval
    size = rng.uniform(*impulse, n)
    direction = rng.choice([-1.0, 1.0], n)
    return np.column_stack([start, size, direction])


def push_force(schedule: np.ndarray, t: float) -> float:
    """The horizontal force of the push of ``schedule`` acting at time ``t`` s, N (0 when none acts)."""
    on = (schedule[:, 0] <= t) & (t < schedule[:, 0] + PUSH_DURATION)
    if not on.any():
        return 0.0
    _, impulse, direction = schedule[np.flatnonzero(on)[0]]
    return float(direction * impulse / PUSH_DURATION)
