"""The env's action: the joint torques, normalised by the MJCF's ``ctrlrange`` bounds or in N m (the
Action space section of :class:`~armswing_mj.walk.env.ArmSwingWalkerEnv`)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


class Actions:
    """Torques from actions and back: ``bound`` (nu,) N m the actuators' ``ctrlrange`` (symmetric about 0,
    else ValueError); the action commands at most ``scale`` of it (``span``, N m: the residual's share in
    residual mode, 1 otherwise); ``normalize``: actions in [-1, 1] (the torque over its span), else in N m,
    within the span."""

    def __init__(self, ctrlrange: np.ndarray, *, normalize: bool, scale: float = 1.0):
        low, high = ctrlrange.T
        if not np.array_equal(low, -high) or not np.all(high > 0):
            raise ValueError(f"actuator ctrlrange must be symmetric about 0 (torque bounds), got {ctrlrange.tolist()}")
        self.bound, self.normalize = high.copy(), normalize
        self.span = scale * self.bound
        if normalize:
            self.space = spaces.Box(-1.0, 1.0, (high.size,), np.float32)
        else:
            self.space = spaces.Box((-self.span).astype(np.float32), self.span.astype(np.float32), dtype=np.float32)

    def _vector(self, value: object, what: str) -> np.ndarray:
        nu = self.bound.size
        try:
            vector = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            vector = None
        if vector is None or vector.shape != (nu,) or not np.isfinite(vector).all():
            got = vector.tolist() if vector is not None else value
            raise ValueError(f"{what} must be {nu} finite numbers (shape ({nu},)), got {got!r}")
        return vector

    def torque(self, action: object) -> np.ndarray:
        """The torques (nu,) N m of an action, before the clip; ValueError for a non-finite action."""
        vector = self._vector(action, "action")
        return vector * self.span if self.normalize else vector

    def action(self, tau: object) -> np.ndarray:
        """The action (nu,) of torques ``tau`` (nu,) N m (beyond the space where tau is beyond the span)."""
        vector = self._vector(tau, "torque")
        return vector / self.span if self.normalize else vector

    def clip(self, tau: np.ndarray) -> np.ndarray:
        """``tau`` clipped to the bounds."""
        return np.clip(tau, -self.bound, self.bound)

    def effort(self, tau: np.ndarray) -> float:
        """|tau / bound|^2 (1): the applied torques' squares, each over its bound's (at most nu)."""
        return float(np.sum((tau / self.bound) ** 2))
