"""The gymnasium ids of :class:`~armswing_mj.walk.env.ArmSwingWalkerEnv`: two for RL at a 10 ms policy period
on 1 ms physics steps, one for control at the class's 1 ms (docs/env.md tables them)."""

from __future__ import annotations

import importlib.resources
import pathlib

import gymnasium

#: The registered ids (importing :mod:`armswing_mj.walk.env` registers them: gymnasium >= 1.0 loads no plugin entry points, so
#: ``gymnasium.make("armswing_mj.walk.env:" + ID)`` works without an import; the package itself does not
#: import gymnasium, which the optimiser's workers never need). v1: the control cost on normalised torques,
#: the residual scaled, the RL period and episode (v0 charged torques in N m and had no RL id).
#:
#: ``ENV_ID``, for RL from scratch: active arms, no reference, a 10 ms policy period on 1 ms physics steps,
#: 1,000-step (10 s) episodes, as Walker2d-v5's 8 ms and 1,000 steps.
ENV_ID = "armswing_mj/ArmSwingWalker-v1"
#: ``RESIDUAL_ENV_ID``, the reference-tracking id: the same period and episode, the action a residual on the
#: reference controller of the packaged 1 m/s active-arm optimum (:data:`REFERENCE_GAIT`): the zero action walks.
RESIDUAL_ENV_ID = "armswing_mj/ArmSwingWalkerResidual-v1"
#: ``CONTROL_ENV_ID``, for control at the reference controller's own period: the class's defaults (the MJCF's
#: 0.5 ms steps, 1 ms policy period, 20 s episodes ended by ``episode_duration``, no TimeLimit).
CONTROL_ENV_ID = "armswing_mj/ArmSwingWalkerControl-v1"
#: The RL ids' period and episode: physics step (s), physics steps per policy step, episode (s), policy steps.
RL_TIMESTEP, RL_FRAME_SKIP, RL_EPISODE_DURATION, RL_EPISODE_STEPS = 0.001, 10, 10.0, 1000
#: The residual id's reference: ``gaits/active_1.0.npz``, installed as package data.
REFERENCE_GAIT = pathlib.Path(str(importlib.resources.files("armswing_mj.models") / "active_1.0.npz"))

_RL = {"timestep": RL_TIMESTEP, "frame_skip": RL_FRAME_SKIP, "episode_duration": RL_EPISODE_DURATION}
_REGISTRY = {
    ENV_ID: ({**_RL, "arm_mode": "active"}, RL_EPISODE_STEPS),
    RESIDUAL_ENV_ID: ({**_RL, "reference_gait": str(REFERENCE_GAIT), "residual": True}, RL_EPISODE_STEPS),
    CONTROL_ENV_ID: ({}, None),
}
for _id, (_kwargs, _steps) in _REGISTRY.items():
    if _id not in gymnasium.registry:
        gymnasium.register(
            id=_id, entry_point="armswing_mj.walk.env:ArmSwingWalkerEnv", kwargs=_kwargs, max_episode_steps=_steps
        )
