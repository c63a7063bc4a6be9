"""Walkability (issue 12, question b): a gait walked N steps in MuJoCo's soft contacts by the
whole-body controller of :mod:`armswing_mj.walk.wholebody`, its reference on the phase clock.

The reference's clock (:class:`armswing_mj.walk.control.PhaseClock`) jumps at the biped's own
events: the front toe's impact starts single support, the swing heel's landing starts the next step
(a heel touch counts as the landing after :data:`MIN_SINGLE` of single support; earlier ones are
scuffs, which the checks report). A heel that has not landed by the step's end does not stop the
clock: the reference goes on into the next double support, so it keeps the gait's pace. The
controller runs every :data:`~armswing_mj.walk.loop.CONTROL_PERIOD` s (:class:`~armswing_mj.walk.loop.ClosedLoop`);
the run records every MuJoCo timestep.
"""

from __future__ import annotations

import copy
import functools
import math

import mujoco
import numpy as np

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.model import build_spec
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.checks import Thresholds
from armswing_mj.walk.control import PhaseClock
from armswing_mj.walk.loop import ClosedLoop
from armswing_mj.walk.reference import ReferenceSample
from armswing_mj.walk.simulate import Run, add_contact_sensors, contact_readings
from armswing_mj.walk.wholebody import WholeBodyController, WholeBodyGains

#: A swing heel's touch is its landing after this fraction of single support.
MIN_SINGLE = 0.8
#: Double support waits at most this long for a late toe impact, s.
TOE_WAIT = 0.03
#: A walk that has not completed its steps after this many times their duration has stalled.
TIME_ALLOWANCE = 1.5


@functools.lru_cache(maxsize=16)
def _walker_model(arms: ArmConfig, leg_torque_max: float | None) -> mujoco.MjModel:
    spec = build_spec(arms, leg_torque_max=leg_torque_max)
    add_contact_sensors(spec)
    return spec.compile()


def walker_model(gait: Gait) -> mujoco.MjModel:
    """The gait's model (the MJCF's motors, the legs' bound the gait's own) with heel and toe contact
    sensors; a fresh copy, callers may edit it (e.g. its friction)."""
    return copy.deepcopy(_walker_model(gait.arms, gait.leg_torque_max))


def walk(
    gait: Gait, steps: int = 10, *, gains: WholeBodyGains | None = None, model: mujoco.MjModel | None = None
) -> Run:
    """The :class:`~armswing_mj.walk.simulate.Run` of ``steps`` steps from the gait's initial state,
    until the steps are done, the biped falls (:func:`~armswing_mj.walk.checks.fallen`) or the walk
    stalls (:data:`TIME_ALLOWANCE`)."""
    if isinstance(steps, bool) or not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    m = model if model is not None else walker_model(gait)
    physics = Physics(m)
    controller = WholeBodyController(gait, m, gains)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = gait.qpos[0], gait.qvel[0]
    mujoco.mj_forward(m, d)
    loop = ClosedLoop(m, d, physics, PhaseClock(gait, min_single=MIN_SINGLE, wait=False, toe_wait=TOE_WAIT))
    clock = loop.clock
    n_max = loop.frame_skip * math.ceil(TIME_ALLOWANCE * steps * gait.step_time / loop.period)
    th = Thresholds()
    nu = m.nu
    qpos, qvel = np.empty((n_max, m.nq)), np.empty((n_max, m.nv))
    sensors = np.empty((n_max, m.nsensordata))
    tau_ff, tau_fb = np.empty((n_max, nu)), np.empty((n_max, nu))
    qpos_ref, qvel_ref = np.empty((n_max, m.nq)), np.empty((n_max, m.nv))
    phase, step, local = np.empty(n_max, int), np.empty(n_max, int), np.empty(n_max)
    n = 0
    while clock.step < steps and n < n_max:
        tau, ref = controller(loop.prepare(), clock)

        def record(_: int, ref: ReferenceSample = ref) -> None:
            nonlocal n
            qpos[n], qvel[n], sensors[n] = d.qpos, d.qvel, d.sensordata
            tau_ff[n], tau_fb[n] = ref.tau[0], d.actuator_force - ref.tau[0]
            qpos_ref[n], qvel_ref[n] = ref.qpos[0], ref.qvel[0]
            phase[n], step[n], local[n] = ref.phase[0], clock.step, clock.local
            n += 1

        loop.tick(tau, record)
        if loop.down(th):
            break
    touching, force, point = contact_readings(physics, sensors[:n])
    time = (np.arange(n) + 1) * m.opt.timestep
    stats = {"qp_solves": controller.periods, "qp_failures": controller.failures}
    return Run(
        time,
        qpos[:n],
        qvel[:n],
        tau_ff[:n],
        tau_fb[:n],
        qpos_ref[:n],
        qvel_ref[:n],
        phase[:n],
        step[:n],
        local[:n],
        touching,
        force,
        point,
        stats,
    )
