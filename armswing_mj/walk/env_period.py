"""One policy period of the env: the policy's torque held over ``frame_skip`` physics steps while the
reference controller (residual mode), the reference clock and the pushes run at the closed loop's own
period inside it (the Control period section of :class:`~armswing_mj.walk.env.ArmSwingWalkerEnv`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import mujoco
import numpy as np

from armswing_mj.robot.physics import Physics
from armswing_mj.walk.control import PhaseClock
from armswing_mj.walk.env_actions import Actions
from armswing_mj.walk.loop import ClosedLoop, control_frames

#: MuJoCo's warnings after which it resets the simulation (state and time): such a step ends the episode.
#: A reset is seen by the time (cheap, every period); these name it (the episode's counts: a reset clears them).
UNSTABLE = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


def policy_loop(
    model: mujoco.MjModel, data: mujoco.MjData, physics: Physics, clock: PhaseClock | None, frame_skip: int
) -> ClosedLoop:
    """The closed loop inside policy periods of ``frame_skip`` timesteps: at the reference's own period (1 ms,
    or one timestep where ``frame_skip`` is no whole number of 1 ms periods), its stance servo ringing when held longer."""
    inner = control_frames(model)
    return ClosedLoop(model, data, physics, clock, frame_skip=inner if frame_skip % inner == 0 else 1)


@dataclasses.dataclass(frozen=True)
class Period:
    """What one policy period applied: the mean sum (tau / bound)^2 of its torques (1), their mean tau^T tau
    (N^2 m^2), the first push force met (N, 0 if none), and MuJoCo's warnings if it reset the simulation."""

    effort: float
    torque_squared: float
    force: float
    unstable: str


class PolicyPeriods:
    """Policy periods of ``periods`` closed-loop periods each on ``loop``: ``reference`` (None: no residual)
    gives the reference controller's torque (N m) at the present state; ``push(t)`` sets the torso's push at
    time t and returns its force; the loop's reference clock (if it has one) follows the contacts."""

    def __init__(
        self,
        loop: ClosedLoop,
        actions: Actions,
        periods: int,
        *,
        reference: Callable[[], np.ndarray] | None,
        push: Callable[[float], float],
    ):
        self.loop, self.actions, self.periods = loop, actions, periods
        self.reference, self.push = reference, push
        self.pushes = True  # whether the episode's push schedule holds any push (the env sets it at reset)
        self.clock_last = 0.0  # the time the clock was last moved to (the reset's, then each period's end)

    def run(self, residual: np.ndarray) -> Period:
        """Hold ``residual`` (N m; on top of the reference's in residual mode) over one policy period: period by
        period where a reference controller, a reference clock or a push acts, else (nothing to do inside it)
        in one hold."""
        if self.reference is None and self.loop.clock is None and not self.pushes:
            return self._held(residual, holds=1, periods=self.periods)
        return self._held(residual, holds=self.periods, periods=1)

    def _held(self, residual: np.ndarray, *, holds: int, periods: int) -> Period:
        """``holds`` holds of ``periods`` closed-loop periods each, the torque recomputed before each."""
        loop, data = self.loop, self.loop.data
        span = periods * loop.period
        effort = torque_squared = force = 0.0
        unstable = ""
        for done in range(1, holds + 1):
            time_before = float(data.time)
            pushed = self.push(time_before) if self.pushes else 0.0  # set (or cleared) every hold
            force = force or pushed
            tau = self.actions.clip(residual + self.reference() if self.reference is not None else residual)
            loop.hold(tau, periods=periods)
            effort, torque_squared = effort + self.actions.effort(tau), torque_squared + float(tau @ tau)
            if float(data.time) < time_before + 0.5 * span:  # MuJoCo reset the state mid-hold
                raised = [w.name[len("mjWARN_") :] for w in UNSTABLE if data.warning[w].number > 0]
                unstable = ", ".join(raised) or "reset"
                data.time = time_before + span  # the episode's clock runs on
            if loop.clock is not None:  # as ReferenceController.__call__ with contact flags
                loop.advance_clock(float(data.time) - self.clock_last)
                self.clock_last = float(data.time)
            if unstable:  # the policy period ends here, its clock at its end
                data.time += (holds - done) * span
                break
        return Period(effort / done, torque_squared / done, force, unstable)
