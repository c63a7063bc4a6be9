"""The env's reward: four named terms, summed (the Rewards table of
:class:`~armswing_mj.walk.env.ArmSwingWalkerEnv` gives each with its weight and unit)."""

from __future__ import annotations

import dataclasses

import numpy as np

#: Width of the speed reward's bell, m/s, and of the tracking reward's, rad^2.
SPEED_REWARD_WIDTH = 0.2
TRACKING_REWARD_WIDTH = 0.1


@dataclasses.dataclass(frozen=True)
class RewardWeights:
    """The weights of the reward's terms, and the speed the speed term is a bell around."""

    speed: float  #: weight of the speed bell (1)
    ctrl: float  #: weight of |tau / bound|^2 (1): the largest control cost is ctrl nu
    healthy: float  #: reward per healthy step
    tracking: float  #: weight of the tracking bell (1)
    target_speed: float  #: V, m/s


def reward_terms(
    weights: RewardWeights,
    *,
    velocity: float,
    effort: float,
    healthy: bool,
    tracking_error: np.ndarray | None,
) -> dict[str, float]:
    """The terms of one step's reward, by their ``info`` keys.

    ``velocity``: the centre of mass's forward velocity, m/s; ``effort``: the step's mean |tau / bound|^2 of
    the applied torques (1, at most nu); ``tracking_error`` (nj,): q - q_ref over the joints, rad, or None
    (no tracking term).
    """
    terms = {
        "reward_speed": weights.speed * float(np.exp(-(((velocity - weights.target_speed) / SPEED_REWARD_WIDTH) ** 2))),
        "reward_ctrl": -weights.ctrl * effort,
        "reward_survive": weights.healthy if healthy else 0.0,
        "reward_tracking": 0.0,
    }
    if tracking_error is not None and weights.tracking > 0:
        terms["reward_tracking"] = weights.tracking * float(np.exp(-np.sum(tracking_error**2) / TRACKING_REWARD_WIDTH))
    return terms
