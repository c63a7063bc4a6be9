"""A gait walked forward through MuJoCo's own contact dynamics, one ``mujoco.rollout`` call.

The optimiser assumes rigid contacts and an instantaneous impact; MuJoCo's
soft contacts are the independent judge. Each actuated joint of the gait's
arms is driven by feedforward torque plus the joint PD of
:mod:`armswing_mj.walk.control`, whose gains follow the phase. The PD runs
inside MuJoCo, so the whole run is one ``mujoco.rollout`` call on precomputed
controls: every actuated joint gets three actuators, all of them with the joint
as transmission,

    ff:  force = u_ff = tau_ff(t) + kp(t) q_ref(t) + kd(t) qd_ref(t)
    kp:  force = -q  * u_kp,   u_kp = kp(t)
    kd:  force = -qd * u_kd,   u_kd = kd(t)

(affine gains on the actuator length and velocity), their sum clamped at the
joint's torque limit (``actuatorfrcrange``: the MJCF's ctrlrange, the gait's own leg bound). Passive
shoulders get none. Contact sensors on the heel and toe spheres record forces
and points.
"""

from __future__ import annotations

import concurrent.futures
import copy
import dataclasses
import functools
import os

import mujoco
import numpy as np
from mujoco import rollout

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.model import build_spec
from armswing_mj.robot.phases import CONTACTS
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.control import GainSchedule, pd_feedback
from armswing_mj.walk.reference import Reference


def replay_model(gait: Gait) -> mujoco.MjModel:
    """The gait's model with ff/kp/kd actuators per actuated joint and heel/toe contact sensors
    (a fresh copy: callers may edit it)."""
    return copy.deepcopy(_replay_model(gait.arms, gait.leg_torque_max))


# found (1), force (3), pos (3), normal (3), tangent (3): the fields of mjtConDataField the sensors record
_CONTACT_FIELDS = (("found", 1), ("force", 3), ("pos", 3), ("normal", 3), ("tangent", 3))
_CONTACT_DATA = sum(1 << int(getattr(mujoco.mjtConDataField, f"mjCONDATA_{f.upper()}")) for f, _ in _CONTACT_FIELDS)


@functools.lru_cache(maxsize=16)
def _replay_model(arms: ArmConfig, leg_torque_max: float | None) -> mujoco.MjModel:
    spec = build_spec(arms, leg_torque_max=leg_torque_max)
    joints = [(a.target, a.ctrlrange[1]) for a in spec.actuators]
    for act in list(spec.actuators):
        spec.delete(act)
    for joint, limit in joints:
        spec.joint(joint).actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        spec.joint(joint).actfrcrange = [-limit, limit]
        for kind, gain in (("ff", [1.0, 0.0, 0.0]), ("kp", [0.0, -1.0, 0.0]), ("kd", [0.0, 0.0, -1.0])):
            act = spec.add_actuator(name=f"{kind}_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED if kind == "ff" else mujoco.mjtGain.mjGAIN_AFFINE
            act.gainprm[:3] = gain
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    add_contact_sensors(spec)
    return spec.compile()


def add_contact_sensors(spec: mujoco.MjSpec) -> None:
    """A contact sensor per heel and toe sphere against the floor (found, force, point, frame), read
    back by :func:`contact_readings`."""
    for name in CONTACTS:
        spec.add_sensor(
            name=f"contact_{name}",
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname=name,
            reftype=mujoco.mjtObj.mjOBJ_GEOM,
            refname="floor",
            intprm=[_CONTACT_DATA, 0, 1],
        )


@dataclasses.dataclass(frozen=True)
class Run:
    """A simulated run: time (M,) s, qpos (M, nq), qvel (M, nv), actuator forces (M, nu) N m (the
    gait's, tau_ff, and the rest of what the controller applied, tau_fb), the reference at the same
    instants (qpos_ref, qvel_ref; its phase, step and time within the step, local, s: a
    phase-synchronised reference runs on its own clock, not on ``time``), and per contact geom:
    touching (M,), force on the foot (M, 2) world (fx, fz) N, point (M,) world x m; controller: what the
    controller reports of itself (the whole-body walker: its QPs solved and failed)."""

    time: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    tau_ff: np.ndarray
    tau_fb: np.ndarray
    qpos_ref: np.ndarray
    qvel_ref: np.ndarray
    phase: np.ndarray
    step: np.ndarray
    local: np.ndarray
    touching: dict
    force: dict
    point: dict
    controller: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class ReplayPlan:
    """The open-loop controls of one gait's replay (:func:`replay_plan`) and what decoding its run needs."""

    gait: Gait
    model: mujoco.MjModel
    state0: np.ndarray  # full-physics state at t = 0
    ctrl: np.ndarray  # (n, 3 nu): the ff, kp, kd actuators of each joint
    ref: object  # the reference at the end of each step
    kp: np.ndarray
    kd: np.ndarray


def replay_plan(
    gait: Gait, steps: int, schedule: GainSchedule | None = None, model: mujoco.MjModel | None = None
) -> ReplayPlan:
    """The replay of ``steps`` steps as one rollout's input: the model, the state at t = 0 and the
    controls of every timestep (the gait's torques plus the PD's affine actuators, ``schedule``)."""
    schedule = schedule if schedule is not None else GainSchedule()
    if not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    m = model if model is not None else replay_model(gait)
    dt = m.opt.timestep
    n = round(steps * gait.step_time / dt)
    reference = Reference(gait)
    dofs = reference.physics.actuated
    joints = reference.physics.actuator_names
    ref_all = reference.sample(np.arange(n + 1) * dt, accelerations=False)
    ref_now, ref_next = ref_all.rows(slice(0, n)), ref_all.rows(slice(1, n + 1))  # controls held over each step
    kp, kd = schedule.gains(joints, ref_now.phase, ref_now.step)
    # implicitfast integrates the actuators' damping implicitly, i.e. with the velocity at the end of
    # the step: the damping reference is therefore the reference velocity at the end of the step too
    # (with qd_ref(t) instead, a perfect track would feel a spurious -kd dt qdd_ref torque)
    u_ff = ref_now.tau + kp * ref_now.qpos[:, dofs] + kd * ref_next.qvel[:, dofs]
    ctrl = np.empty((n, 3 * len(joints)))
    ctrl[:, 0::3], ctrl[:, 1::3], ctrl[:, 2::3] = u_ff, kp, kd
    data = mujoco.MjData(m)
    data.qpos[:], data.qvel[:] = gait.qpos[0], gait.qvel[0]
    mujoco.mj_forward(m, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, data, state0, spec)
    return ReplayPlan(gait, m, state0, ctrl, ref_next, kp, kd)


def _decode(plan: ReplayPlan, state: np.ndarray, sensors: np.ndarray) -> Run:
    """The run of a plan from its rollout states (n, nstate) and sensors (n, nsensordata)."""
    physics, gait, ref = Physics(plan.model), plan.gait, plan.ref
    n = len(plan.ctrl)
    times = (np.arange(n) + 1) * plan.model.opt.timestep  # state after each step
    _, qpos, qvel = physics.rollout_states(state)
    ref_physics = Physics.of(gait.arms)
    dofs = ref_physics.actuated
    limit = ref_physics.torque_limit
    tau_fb = pd_feedback(plan.kp, plan.kd, ref.qpos[:, dofs], qpos[:, dofs], ref.qvel[:, dofs], qvel[:, dofs])
    tau_fb = np.clip(ref.tau + tau_fb, -limit, limit) - ref.tau
    touching, force, point = contact_readings(physics, sensors)
    local = times - ref.step * gait.step_time
    return Run(
        times, qpos, qvel, ref.tau, tau_fb, ref.qpos, ref.qvel, ref.phase, ref.step, local, touching, force, point
    )


def contact_readings(physics: Physics, sensors: np.ndarray) -> tuple[dict, dict, dict]:
    """Per contact geom, from the sensors of :func:`add_contact_sensors` (sensordata rows (n, nsensordata)):
    touching (n,), the floor's force on the foot (n, 2) world (fx, fz) N, and the contact point's x (n,) m."""
    touching, force, point = {}, {}, {}
    for name in CONTACTS:
        # one row per field component (the order of _CONTACT_FIELDS), each contiguous
        found, f0, f1, f2, x, _, _, n0, n1, n2, t0, t1, t2 = np.ascontiguousarray(
            physics.sensor(sensors, f"contact_{name}").T
        )
        # the frame's third axis is normal x tangent; the sensor gives the force on geom2 (floor) in the
        # contact frame, the foot gets its opposite: its world x and z (the plane's components)
        fx = -(f0 * n0 + f1 * t0 + f2 * (n1 * t2 - n2 * t1))
        fz = -(f0 * n2 + f1 * t2 + f2 * (n0 * t1 - n1 * t0))
        touching[name] = found > 0
        force[name] = np.where(touching[name][:, None], np.stack([fx, fz], axis=1), 0.0)
        point[name] = np.where(touching[name], x, np.nan)
    return touching, force, point


def simulate(
    gait: Gait, steps: int = 10, *, schedule: GainSchedule | None = None, model: mujoco.MjModel | None = None
) -> Run:
    """Roll MuJoCo out for ``steps`` steps from the gait's initial state (one rollout call), under
    ``schedule`` (default :class:`GainSchedule`)."""
    plan = replay_plan(gait, steps, schedule, model)
    data = mujoco.MjData(plan.model)
    state, sensors = rollout.rollout(plan.model, data, plan.state0[None], plan.ctrl[None])
    return _decode(plan, state[0], sensors[0])


def simulate_many(
    gaits: list[Gait], steps: int = 10, *, schedule: GainSchedule | None = None, threads: int | None = None
) -> list[Run]:
    """:func:`simulate` of many gaits on ``threads`` threads (default: one per core), each gait one
    task (plan, ``mujoco.rollout`` call, decoding) in a thread pool; with one thread, in this thread.

    ``mujoco.rollout`` releases the GIL, so one thread's rollout runs while another plans or decodes.
    One call over the whole batch would run every simulation for the longest one's number of steps
    (a call has one ``nstep``; benchmarks/bench_replay.py prints what that costs its batch)."""
    threads = threads or os.cpu_count() or 1
    if not (isinstance(threads, int) and threads >= 1):
        raise ValueError(f"threads must be a positive integer, got {threads!r}")
    task = functools.partial(simulate, steps=steps, schedule=schedule)
    if threads == 1:
        return [task(g) for g in gaits]
    with concurrent.futures.ThreadPoolExecutor(threads) as pool:
        return list(pool.map(task, gaits))
