"""The closed loop of a walking biped in MuJoCo: one control held over a control period, then its
reference's phase clock moved on by the contacts the biped has.

One loop for the walkability replay (:mod:`armswing_mj.walk.walker`), the push study
(:mod:`armswing_mj.walk.push`) and the gymnasium env (:mod:`armswing_mj.walk.env`). A period is
``frame_skip`` MuJoCo timesteps: ``mj_step1`` (positions and velocities: what a controller reads),
the control, ``mj_step2`` (actuation, constraint forces, integration), then ``frame_skip - 1`` whole
``mj_step`` s with the control held; computed in that order, it is ``mj_step(model, data, frame_skip)``.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from armswing_mj.robot.phases import CONTACTS
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.checks import Thresholds, fallen
from armswing_mj.walk.control import PhaseClock

#: The control period of every closed loop, s (two MuJoCo timesteps of 0.5 ms): the env's default too.
CONTROL_PERIOD = 0.001


def control_frames(model: mujoco.MjModel, period: float = CONTROL_PERIOD) -> int:
    """MuJoCo timesteps per control period; ValueError unless the period is a whole number of them."""
    frames = round(period / model.opt.timestep)
    if frames < 1 or abs(frames * model.opt.timestep - period) > 1e-9 * period:
        raise ValueError(
            f"the control period must be a whole number of MuJoCo timesteps ({model.opt.timestep:g} s), "
            f"got {period!r} s"
        )
    return frames


class ClosedLoop:
    """A biped's model and data under a control law, its reference on ``clock`` (None: no reference).

    Args:
      model, data: the simulation; physics: its named read-out (contacts, fall).
      clock: the reference's :class:`~armswing_mj.walk.control.PhaseClock` (replace it to restart it).
      frame_skip: MuJoCo timesteps per control period (default :data:`CONTROL_PERIOD`'s).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        physics: Physics,
        clock: PhaseClock | None,
        *,
        frame_skip: int | None = None,
    ):
        self.model, self.data, self.physics, self.clock = model, data, physics, clock
        self.frame_skip = control_frames(model) if frame_skip is None else frame_skip
        self._prepared = False

    @property
    def period(self) -> float:
        """The control period, s."""
        return self.frame_skip * self.model.opt.timestep

    def prepare(self) -> mujoco.MjData:
        """``mj_step1``: the present state's positions, velocities and contacts, for a controller to read."""
        mujoco.mj_step1(self.model, self.data)
        self._prepared = True
        return self.data

    def hold(self, ctrl: np.ndarray, record: Callable[[int], None] | None = None, *, periods: int = 1) -> None:
        """Hold ``ctrl`` over ``periods`` control periods; ``record(substep)`` after each MuJoCo timestep."""
        if not self._prepared:
            mujoco.mj_step1(self.model, self.data)
        self._prepared = False
        self.data.ctrl[:] = ctrl
        mujoco.mj_step2(self.model, self.data)
        if record is not None:
            record(0)
        elif periods * self.frame_skip > 1:  # nothing to record: MuJoCo's own loop
            mujoco.mj_step(self.model, self.data, periods * self.frame_skip - 1)
            return
        for sub in range(1, periods * self.frame_skip):
            mujoco.mj_step(self.model, self.data)
            if record is not None:
                record(sub)

    def touching(self) -> dict[str, bool]:
        """Which heel and toe touch the floor (the contacts of the last timestep)."""
        return dict(zip(CONTACTS, self.physics.touching(self.data) > 0))

    def advance_clock(self, dt: float | None = None) -> float:
        """Move the clock on by ``dt`` s (default the period) with the contacts; the new reference time."""
        assert self.clock is not None, "a loop without a reference has no clock"
        return self.clock.advance(self.period if dt is None else dt, self.touching())

    def tick(self, ctrl: np.ndarray, record: Callable[[int], None] | None = None) -> float:
        """:meth:`hold` then :meth:`advance_clock`: one period of the loop; the new reference time."""
        self.hold(ctrl, record)
        return self.advance_clock()

    def down(self, thresholds: Thresholds) -> bool:
        """A non-finite state, or fallen (:func:`~armswing_mj.walk.checks.fallen`)."""
        q = self.data.qpos
        return not np.all(np.isfinite(q)) or bool(fallen(self.physics, q, thresholds))
