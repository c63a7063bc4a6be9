"""Replay a gait and answer two questions apart, then write what was asked for (report, plot, video, still).

- consistency (:mod:`armswing_mj.walk.consistency`): is the trajectory what the optimiser claims?
  MuJoCo's forward dynamics with the phase's contacts as equality constraints, open loop, no gains.
- walkability (:mod:`armswing_mj.walk.walker`, :mod:`armswing_mj.walk.checks`): does it walk N steps
  in MuJoCo's soft contacts? By default under the whole-body QP controller on the phase clock
  (:mod:`armswing_mj.walk.wholebody`); ``controller="joint-pd"`` is the first validator's
  time-indexed joint PD (:mod:`armswing_mj.walk.simulate`, one ``mujoco.rollout`` call), kept to
  compare verdicts with.
"""

from __future__ import annotations

import time

import numpy as np

from armswing_mj.robot.gaitfile import Gait
from armswing_mj.walk.checks import validate
from armswing_mj.walk.consistency import consistency
from armswing_mj.walk.control import GainSchedule
from armswing_mj.walk.report import write_report
from armswing_mj.walk.simulate import Run, simulate
from armswing_mj.walk.walker import MIN_SINGLE, TOE_WAIT, walk
from armswing_mj.walk.wholebody import COP_MARGIN, LIFT_FADE, LIFT_RISE, SWING_LIFT, WholeBodyGains

#: The walkability controllers: name -> what the report says of it.
CONTROLLERS = {
    "wholebody": (
        f"task-space inverse dynamics QP (friction cones, unilateral heel and toe forces, the stance "
        f"foot's centre of pressure {COP_MARGIN * 1000:g} mm inside the sole, torque limits) on the phase clock (toe impact and heel landing reset it; the heel counts after "
        f"{MIN_SINGLE:g} of single support, double support waits up to {TOE_WAIT * 1000:g} ms for the "
        f"toe), the reference moved along the floor to where the front heel landed; correction of bounded authority: the swing foot's reference raised by up to "
        f"{SWING_LIFT * 1000:g} mm (ramped over the first {LIFT_RISE:g} and last {LIFT_FADE:g} of "
        f"single support)"
    ),
    "joint-pd": "time-indexed reference, feedforward torques plus a joint PD scheduled by phase and stance role "
    "(the first validator)",
}


#: The step whose middle the still shows, and the first step the plot draws (if the run has it).
SHOWN_STEP = 2


def walkability_run(gait: Gait, steps: int = 10, *, gain_scale: float = 1.0, controller: str = "wholebody") -> Run:
    """The walkability run of ``steps`` steps under ``controller`` (:data:`CONTROLLERS`), every feedback
    gain times ``gain_scale``."""
    if isinstance(gain_scale, bool) or not (isinstance(gain_scale, int | float) and 0 < gain_scale < float("inf")):
        raise ValueError(f"gain scale must be a finite number > 0, got {gain_scale!r}")
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}; got {controller!r}")
    if controller == "wholebody":
        return walk(gait, steps, gains=WholeBodyGains().scaled(gain_scale))
    return simulate(gait, steps, schedule=GainSchedule().scaled(gain_scale))


def replay(gait: Gait, steps: int = 10, *, gain_scale: float = 1.0, controller: str = "wholebody") -> tuple[Run, dict]:
    """(run, report) of ``steps`` steps of a gait under ``controller`` (:data:`CONTROLLERS`), every
    feedback gain times ``gain_scale``.

    The report's ``checks`` and ``per_step`` are the walkability's, ``consistency`` the consistency's;
    ``walkable`` and ``consistent`` their verdicts, ``passed`` both; ``controller`` names the controller
    and says what it does; ``wall_seconds`` the time of the walking simulation."""
    start = time.perf_counter()
    run = walkability_run(gait, steps, gain_scale=gain_scale, controller=controller)
    seconds = time.perf_counter() - start
    report = validate(gait, run, steps)
    report["walkable"] = report["passed"]
    report["consistency"] = consistency(gait)
    report["consistent"] = report["consistency"]["passed"]
    report["passed"] = report["walkable"] and report["consistent"]
    report["gain_scale"] = gain_scale
    report["controller"] = {"name": controller, "description": CONTROLLERS[controller], **run.controller}
    report["wall_seconds"] = round(seconds, 3)
    return run, report


def write_outputs(
    gait: Gait,
    run: Run,
    report: dict,
    *,
    report_path=None,
    plot=None,
    video=None,
    still=None,
    ghost: bool = True,
    video_options: dict | None = None,
) -> list:
    """Write the requested outputs of a replay (``video_options``: for
    :func:`armswing_mj.viz.render.write_video`); returns their paths."""
    written = []
    steps = report["steps_requested"]
    if report_path:
        written.append(write_report(report_path, report))
    if plot:
        from armswing_mj.viz.plots import plot_replay

        written.append(plot_replay(plot, gait, run, first_step=min(SHOWN_STEP, max(0, steps - 2)), steps=min(2, steps)))
    if video or still:
        from armswing_mj.viz.render import write_still, write_video

        ghost_q = run.qpos_ref if ghost else None
        if video:
            written.append(write_video(video, gait, run.time, run.qpos, ghost_q, **(video_options or {})))
        if still:
            i = int(np.searchsorted(run.time, (min(SHOWN_STEP, steps - 1) + 0.5) * gait.step_time))
            i = min(i, len(run.time) - 1)
            written.append(write_still(still, gait, run.qpos[i], None if ghost_q is None else ghost_q[i]))
    return written
