"""The cubic Hermite basis (eq. 7): the optimiser's joint trajectories and the reference's interpolation
of a gait file's samples."""

from __future__ import annotations

from typing import Any


def cubic_position(s: Any, h: Any, p0: Any, v0: Any, p1: Any, v1: Any) -> Any:
    """Value of the cubic with value and slope p0, v0 at s = 0 and p1, v1 at s = 1 of a phase of h seconds
    (eq. 7), s the phase fraction. Plain arithmetic, so it takes numbers, broadcasting arrays or CasADi
    symbols alike."""
    return (
        (2 * s**3 - 3 * s**2 + 1) * p0
        + (s**3 - 2 * s**2 + s) * h * v0
        + (-2 * s**3 + 3 * s**2) * p1
        + (s**3 - s**2) * h * v1
    )


def cubic_velocity(s: Any, h: Any, p0: Any, v0: Any, p1: Any, v1: Any) -> Any:
    """Time derivative of :func:`cubic_position`."""
    return (
        ((6 * s**2 - 6 * s) * p0 + (-6 * s**2 + 6 * s) * p1) / h + (3 * s**2 - 4 * s + 1) * v0 + (3 * s**2 - 2 * s) * v1
    )


def cubic_acceleration(s: Any, h: Any, p0: Any, v0: Any, p1: Any, v1: Any) -> Any:
    """Second time derivative of :func:`cubic_position`."""
    return ((12 * s - 6) * p0 + (-12 * s + 6) * p1) / h**2 + ((6 * s - 4) * v0 + (6 * s - 2) * v1) / h


def cubic(s: Any, h: Any, p0: Any, v0: Any, p1: Any, v1: Any) -> tuple[Any, ...]:
    """(position, velocity, acceleration) of the cubic of :func:`cubic_position`."""
    return tuple(f(s, h, p0, v0, p1, v1) for f in (cubic_position, cubic_velocity, cubic_acceleration))


def cubic_weights(s: float, h: float) -> tuple[tuple[float, float, float, float], tuple[float, float, float, float]]:
    """The weights of (p0, v0, p1, v1) in :func:`cubic_position` and in :func:`cubic_velocity` at one
    phase fraction s of a phase of h seconds, numpy float64 scalars. Computed with the operations those
    functions do on numpy arrays, s**2 as s * s (numpy's arrays square so, its scalars by pow), so that
    ``w0 p0 + w1 v0 + w2 p1 + w3 v1`` gives cubic_position, and ``(w0 p0 + w2 p1) / h + w1 v0 + w3 v1``
    cubic_velocity, at a fraction of the cost of the arrays' (1, 1) broadcasting: to the last bit on one
    CPU, to a few units in the last place across CPUs (numpy's array kernels follow the vector width)."""
    s2, s3 = s * s, s**3
    position = (2 * s3 - 3 * s2 + 1, (s3 - 2 * s2 + s) * h, -2 * s3 + 3 * s2, (s3 - s2) * h)
    velocity = (6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s)
    return position, velocity
