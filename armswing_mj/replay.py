"""Forward replay of a gait through MuJoCo's own contact dynamics, and its validation report.

The optimiser assumes rigid contacts and an instantaneous impact; MuJoCo's
soft contacts are the independent judge. Each actuated joint of the gait's
mode is driven by feedforward torque plus a joint PD whose gains follow the
phase (:class:`GainSchedule`). The PD runs inside MuJoCo, so the whole run is
one ``mujoco.rollout`` call on precomputed controls: every actuated joint gets
three actuators, all of them with the joint as transmission,

    ff:  force = u_ff = tau_ff(t) + kp(t) q_ref(t) + kd(t) qd_ref(t)
    kp:  force = -q  * u_kp,   u_kp = kp(t)
    kd:  force = -qd * u_kd,   u_kd = kd(t)

(affine gains on the actuator length and velocity), their sum clamped at the
joint's torque limit (``actuatorfrcrange``). Passive shoulders get none.
Contact sensors on the heel and toe spheres record forces and points.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import os
import pathlib

import mujoco
import numpy as np
from mujoco import rollout
from scipy.ndimage import uniform_filter1d

from armswing_mj.atomic import atomic_path
from armswing_mj.gaitfile import Gait
from armswing_mj.kinematics import BipedKinematics
from armswing_mj.model import build_spec, load_model
from armswing_mj.params import DEFAULT_LIMITS, GEOMETRY
from armswing_mj.reference import Reference

CONTACT_GEOMS = ("heel_1", "toe_1", "heel_2", "toe_2")


@dataclasses.dataclass(frozen=True)
class GainSchedule:
    """Joint PD gains of the replay: kp in N m/rad, kd in N m s/rad, by joint role.

    leg: hips and knees, always. stance_ankle: the ankle of the flat stance foot in
    single support, which holds the whole body up as an inverted pendulum (m g l
    ~ 400 N m/rad: the servo must be stiffer than gravity's toppling stiffness).
    free_ankle: the other ankles (swing foot, feet turning on heel or toe in double
    support), which move feet of 0.012 kg m^2: stiff gains there ring with the
    contact springs. shoulder: actuated arms.
    """

    leg: tuple[float, float] = (300.0, 40.0)
    stance_ankle: tuple[float, float] = (800.0, 30.0)
    free_ankle: tuple[float, float] = (50.0, 1.0)
    shoulder: tuple[float, float] = (100.0, 5.0)

    def gains(self, actuator_names, phase: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(kp, kd), (M, nu) each, for reference phases and step indices (M,)."""
        m = len(phase)
        kp, kd = np.empty((m, len(actuator_names))), np.empty((m, len(actuator_names)))
        for a, name in enumerate(actuator_names):
            if name.startswith("ankle"):
                # the joint's label in step k: odd steps swap legs, so ankle_2 is the stance ankle there
                label_1 = (name.endswith("_1")) == (step % 2 == 0)
                stance = (phase == 1) & label_1
                kp[:, a] = np.where(stance, self.stance_ankle[0], self.free_ankle[0])
                kd[:, a] = np.where(stance, self.stance_ankle[1], self.free_ankle[1])
            else:
                kp[:, a], kd[:, a] = self.shoulder if name.startswith("shoulder") else self.leg
        return kp, kd


@dataclasses.dataclass(frozen=True)
class Thresholds:
    """Pass/fail limits of the replay checks (per step, over the steps completed).

    tracking_rms, tracking_max: joint tracking error of actuated joints, rad.
    feedback_share: rms ||tau_fb|| / rms ||tau_ff||.
    grf_rms: rms difference of MuJoCo's foot forces and the gait's, as a fraction of m g,
      outside the grace windows (the gait's impact is instantaneous, MuJoCo's lasts ms).
    friction_ratio: largest |fx| / fz of a loaded foot (fz > 10% m g) outside the grace
      windows, against the gait's mu.
    slip: horizontal travel of a contact point while touching, m.
    zmp_margin: smallest distance of the stance foot's centre of pressure to the sole's
      ends in single support outside the grace windows (MuJoCo forces), m.
    arm_period: passive arm state at each step start against the gait's, rad and rad/s.
    grace: time around each phase boundary where contacts of both phases are expected, s.
    settle: time after the toe impact that MuJoCo's soft contact takes to bring the new
      stance foot to rest flat (the rigid model does it at once); the force, friction and
      ZMP checks skip it, and each step reports its actual settling time, s.
    force_window: contact forces are averaged over this window before the centre of
      pressure and the flat-foot test (a force plate of 1 / window bandwidth): single
      0.5 ms steps of contact chatter are solver noise, not a tipping foot, s.
    fall_height: torso (hip) height below which the biped has fallen, m; fall_pitch: |torso pitch|, rad.
    """

    tracking_rms: float = 0.05
    tracking_max: float = 0.15
    feedback_share: float = 0.5
    grf_rms: float = 0.25
    friction_ratio: float = DEFAULT_LIMITS.mu
    slip: float = 0.01
    zmp_margin: float = 0.002
    arm_period: float = 0.1
    grace: float = 0.03
    settle: float = 0.08
    force_window: float = 0.005
    fall_height: float = 0.5
    fall_pitch: float = 0.8


def replay_model(gait: Gait) -> mujoco.MjModel:
    """The gait's model with ff/kp/kd actuators per actuated joint and heel/toe contact sensors
    (a fresh copy: callers may edit it)."""
    return copy.deepcopy(_replay_model(gait.mode, gait.stiffness))


@functools.lru_cache(maxsize=16)
def _replay_model(mode: str, stiffness: float) -> mujoco.MjModel:
    spec = build_spec(mode, stiffness)
    joints = [a.target for a in spec.actuators]
    for act in list(spec.actuators):
        spec.delete(act)
    for joint in joints:
        limit = DEFAULT_LIMITS.torque_max(joint)
        spec.joint(joint).actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
        spec.joint(joint).actfrcrange = [-limit, limit]
        for kind, gain in (("ff", [1.0, 0.0, 0.0]), ("kp", [0.0, -1.0, 0.0]), ("kd", [0.0, 0.0, -1.0])):
            act = spec.add_actuator(name=f"{kind}_{joint}", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED if kind == "ff" else mujoco.mjtGain.mjGAIN_AFFINE
            act.gainprm[:3] = gain
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for name in CONTACT_GEOMS:
        spec.add_sensor(name=f"contact_{name}", type=mujoco.mjtSensor.mjSENS_CONTACT,
                        objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=name, reftype=mujoco.mjtObj.mjOBJ_GEOM,
                        refname="floor", intprm=[_CONTACT_DATA, 0, 1])
    return spec.compile()


# found (1), force (3), pos (3), normal (3), tangent (3): bits of mjtConDataField
_CONTACT_FIELDS = ("found", "force", "pos", "normal", "tangent")
_CONTACT_DATA = sum(1 << int(getattr(mujoco.mjtConDataField, f"mjCONDATA_{f.upper()}")) for f in _CONTACT_FIELDS)


@dataclasses.dataclass(frozen=True)
class Run:
    """A simulated run: time (M,) s, qpos (M, nq), qvel (M, nv), actuator forces (M, nu) N m,
    the reference at the same times, and per contact geom: touching (M,), force on the
    foot (M, 2) world (fx, fz) N, point (M,) world x m."""

    time: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    tau_ff: np.ndarray
    tau_fb: np.ndarray
    qpos_ref: np.ndarray
    qvel_ref: np.ndarray
    phase: np.ndarray
    step: np.ndarray
    touching: dict
    force: dict
    point: dict


def simulate(gait: Gait, steps: int = 10, *, schedule: GainSchedule = GainSchedule(),
             model: mujoco.MjModel | None = None) -> Run:
    """Roll MuJoCo out for ``steps`` steps from the gait's initial state (one rollout call)."""
    if not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    m = model if model is not None else replay_model(gait)
    dt = m.opt.timestep
    n = round(steps * gait.step_time / dt)
    times = (np.arange(n) + 1) * dt  # state after each step
    reference = Reference(gait)
    ref_now = reference.sample(np.arange(n) * dt)  # controls held over each step
    ref_next = reference.sample(times)
    joints = list(gait.meta["actuator_names"])
    dofs = np.array([list(gait.meta["joint_names"]).index(j) for j in joints])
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
    state, sensors = rollout.rollout(m, data, state0[None], ctrl[None])
    state, sensors = state[0], sensors[0]
    # full-physics state: time, qpos, qvel, act, ...
    qpos = state[:, 1:1 + m.nq]
    qvel = state[:, 1 + m.nq:1 + m.nq + m.nv]
    ref = ref_next
    limit = np.array([DEFAULT_LIMITS.torque_max(j) for j in joints])
    tau_fb = kp * (ref.qpos[:, dofs] - qpos[:, dofs]) + kd * (ref.qvel[:, dofs] - qvel[:, dofs])
    tau_fb = np.clip(ref.tau + tau_fb, -limit, limit) - ref.tau
    touching, force, point = {}, {}, {}
    for k, name in enumerate(CONTACT_GEOMS):
        block = sensors[:, 13 * k:13 * (k + 1)]
        found = block[:, 0] > 0
        f, pos, normal, tangent = block[:, 1:4], block[:, 4:7], block[:, 7:10], block[:, 10:13]
        third = np.cross(normal, tangent)
        # the sensor gives the force on geom2 (floor) in the contact frame; the foot gets its opposite
        world = -(f[:, :1] * normal + f[:, 1:2] * tangent + f[:, 2:3] * third)
        touching[name] = found
        force[name] = np.where(found[:, None], world[:, [0, 2]], 0.0)
        point[name] = np.where(found, pos[:, 0], np.nan)
    return Run(times, qpos, qvel, ref.tau, tau_fb, ref.qpos, ref.qvel, ref.phase, ref.step, touching, force, point)


def _labels(step: int) -> dict[str, str]:
    """Geom name of each gait label (heel_1...) in a step: odd steps swap the legs."""
    swap = {"1": "2", "2": "1"}
    return {f"{p}_{i}": f"{p}_{swap[i] if step % 2 else i}" for p in ("heel", "toe") for i in "12"}


def validate(gait: Gait, run: Run, steps: int, thresholds: Thresholds = Thresholds()) -> dict:
    """The validation report of a run of ``steps`` steps: per step and overall figures, each
    check with its threshold and verdict."""
    th = thresholds
    model = load_model(gait.mode, gait.stiffness)
    kin = BipedKinematics(model)
    names = list(gait.meta["joint_names"])
    act_dofs = np.array([names.index(a) for a in gait.meta["actuator_names"]])
    weight = float(model.body_subtreemass[0]) * GEOMETRY.gravity
    sole = GEOMETRY.sole_length
    pitch = run.qpos[:, names.index("root_pitch")]
    hip_z = run.qpos[:, names.index("root_z")] + model.body("torso").pos[2]
    fallen = (hip_z < th.fall_height) | (np.abs(pitch) > th.fall_pitch)
    fall_time = float(run.time[np.argmax(fallen)]) if fallen.any() else None
    frames = kin.frames(run.qpos)
    sites = {g: kin.site(frames, g) for g in CONTACT_GEOMS}
    per_step = []
    for k in range(steps):
        sel = run.step == k
        if not sel.any() or (fall_time is not None and run.time[sel][-1] >= fall_time):
            break
        lab = _labels(k)
        t_local = run.time[sel] - k * gait.step_time
        phase = run.phase[sel]
        # away from the phase boundaries: the gait's impact is instantaneous, MuJoCo's lasts ms
        calm = ~((np.abs(t_local - gait.ds_time) < th.grace) | (t_local < th.grace)
                 | (gait.step_time - t_local < th.grace))
        settling = (t_local >= gait.ds_time) & (t_local < gait.ds_time + th.settle)
        width = max(1, round(th.force_window / (run.time[1] - run.time[0])))
        fz_heel = uniform_filter1d(run.force[lab["heel_1"]][sel][:, 1], width)
        fz_toe = uniform_filter1d(run.force[lab["toe_1"]][sel][:, 1], width)
        flat = (fz_heel > 0.02 * weight) & (fz_toe > 0.02 * weight)
        # settling time: from the impact to the start of the last unbroken flat-foot stretch of the window
        window = np.flatnonzero((t_local >= gait.ds_time) & (t_local < gait.ds_time + 2 * th.settle))
        broken = window[~flat[window]]
        settle_time = float(t_local[broken[-1]] - gait.ds_time) if broken.size else 0.0
        calm &= ~settling
        err = run.qpos[sel][:, act_dofs] - run.qpos_ref[sel][:, act_dofs]
        ff = np.sqrt(np.mean(np.sum(run.tau_ff[sel] ** 2, axis=1)))
        fb = np.sqrt(np.mean(np.sum(run.tau_fb[sel] ** 2, axis=1)))
        # foot forces, MuJoCo's sums per foot against the gait's grf (foot 1 columns 0:2, foot 2 3:5)
        grf_ref = np.column_stack([_interp_phase(gait, t_local, c) for c in (0, 1, 3, 4)])
        grf_sim = np.column_stack([run.force[lab["heel_1"]][sel] + run.force[lab["toe_1"]][sel],
                                   run.force[lab["heel_2"]][sel] + run.force[lab["toe_2"]][sel]])
        grf_rms = float(np.sqrt(np.mean((grf_sim[calm] - grf_ref[calm]) ** 2)) / weight)
        ratio = []
        for j in range(2):
            fz = grf_sim[:, 2 * j + 1]
            loaded = calm & (fz > 0.1 * weight)
            ratio.append(float(np.max(np.abs(grf_sim[loaded, 2 * j]) / fz[loaded])) if loaded.any() else 0.0)
        # slip: horizontal travel of each contact point while it keeps touching
        slip = 0.0
        for g in CONTACT_GEOMS:
            touch = run.touching[g][sel]
            both = touch[1:] & touch[:-1]
            slip = max(slip, float(np.sum(np.abs(np.diff(sites[g][sel][:, 0]))[both])))
        # contacts of the wrong phase, away from the boundaries
        expected = {0: {lab["heel_1"], lab["toe_2"]}, 1: {lab["heel_1"], lab["toe_1"]}}
        unexpected = sorted(g for g in CONTACT_GEOMS
                            if any((run.touching[g][sel] & calm & (phase == p)).any() and g not in expected[p]
                                   for p in (0, 1)))
        # centre of pressure of the stance foot in single support, from MuJoCo's heel and toe forces
        ss = calm & (phase == 1)
        fz_h, fz_t = fz_heel[ss], fz_toe[ss]
        cop = fz_t * sole / np.maximum(fz_h + fz_t, 1e-9)  # from the heel, along the sole
        margin = float(np.min(np.minimum(cop, sole - cop))) if ss.any() else float("nan")
        per_step.append({
            "step": k, "tracking_rms": float(np.sqrt(np.mean(err**2))), "tracking_max": float(np.abs(err).max()),
            "tracking_rms_per_joint": dict(zip(gait.meta["actuator_names"],
                                               np.sqrt(np.mean(err**2, 0)).round(5).tolist())),
            "feedback_share": float(fb / ff), "grf_rms": grf_rms,
            "friction_ratio": dict(zip(("foot_1", "foot_2"), ratio)),
            "slip": slip, "unexpected_contacts": unexpected, "zmp_margin": margin, "settle_time": settle_time,
        })
    return _summarise(gait, run, per_step, th, fall_time, steps)


def _interp_phase(gait: Gait, t_local: np.ndarray, column: int) -> np.ndarray:
    """Linear interpolation of a grf column within each phase (the impact sample is duplicated)."""
    out = np.empty_like(t_local)
    ds = t_local < gait.ds_time
    n = gait.n_ds
    out[ds] = np.interp(t_local[ds], gait.t[:n], gait.grf[:n, column])
    out[~ds] = np.interp(t_local[~ds], gait.t[n:], gait.grf[n:, column])
    return out


def _summarise(gait, run, steps, th, fall_time, n_steps) -> dict:
    def worst(key):
        return max((s[key] for s in steps), default=float("nan"))

    checks = {
        "no_fall": (fall_time is None and len(steps) == n_steps, f"{len(steps)} of {n_steps} steps", "all steps"),
        "tracking_rms": (worst("tracking_rms") <= th.tracking_rms, worst("tracking_rms"), th.tracking_rms),
        "tracking_max": (worst("tracking_max") <= th.tracking_max, worst("tracking_max"), th.tracking_max),
        "feedback_share": (worst("feedback_share") <= th.feedback_share, worst("feedback_share"), th.feedback_share),
        "grf_rms": (worst("grf_rms") <= th.grf_rms, worst("grf_rms"), th.grf_rms),
        "friction_ratio": (max((max(s["friction_ratio"].values()) for s in steps), default=np.inf) <= th.friction_ratio,
                           max((max(s["friction_ratio"].values()) for s in steps), default=float("nan")), th.friction_ratio),
        "slip": (worst("slip") <= th.slip, worst("slip"), th.slip),
        "unexpected_contacts": (all(not s["unexpected_contacts"] for s in steps),
                                sorted({g for s in steps for g in s["unexpected_contacts"]}), "none"),
        "zmp_replay": (min((s["zmp_margin"] for s in steps), default=-1) >= th.zmp_margin,
                       min((s["zmp_margin"] for s in steps), default=float("nan")), th.zmp_margin),
        "impact_settle": (worst("settle_time") <= th.settle, worst("settle_time"), th.settle),
    }
    ss = gait.phase == 1
    zmp_ref = -gait.grf[ss, 2] / gait.grf[ss, 1]
    ref_margin = float(np.min(np.minimum(zmp_ref, GEOMETRY.sole_length - zmp_ref)))
    checks["zmp_reference"] = (ref_margin >= -1e-6, ref_margin, 0.0)
    if gait.mode == "passive":
        names = list(gait.meta["joint_names"])
        arms = [names.index("shoulder_1"), names.index("shoulder_2")]
        dt = run.time[1] - run.time[0]
        starts = [round(k * gait.step_time / dt) - 1 for k in range(1, len(steps))]
        dev = [float(max(np.abs(run.qpos[i, arms] - run.qpos_ref[i, arms]).max(),
                         np.abs(run.qvel[i, arms] - run.qvel_ref[i, arms]).max())) for i in starts if i < len(run.time)]
        checks["arm_periodicity"] = (max(dev, default=0.0) <= th.arm_period, max(dev, default=0.0), th.arm_period)
    verdicts = {k: {"pass": bool(v[0]), "value": v[1], "threshold": v[2]} for k, v in checks.items()}
    return {
        "gait": {"mode": gait.mode, "speed": gait.meta["speed"], "stiffness": gait.stiffness,
                 "criterion": gait.meta["criterion"]},
        "steps_requested": n_steps, "steps_completed": len(steps), "fall_time": fall_time,
        "checks": verdicts, "passed": all(v["pass"] for v in verdicts.values()), "per_step": steps,
    }


def write_report(path: str | os.PathLike, report: dict) -> pathlib.Path:
    """The report as JSON, written atomically."""
    path = pathlib.Path(path)
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(report, f, indent=2, default=float)
    return path


def format_report(report: dict) -> str:
    """A printed table of the checks and the per-step figures."""
    lines = [(f"replay of {report['gait']['mode']} gait at {report['gait']['speed']} m/s: "
             f"{report['steps_completed']}/{report['steps_requested']} steps, "
             f"{'PASS' if report['passed'] else 'FAIL'}"),
             f"{'check':22s} {'verdict':7s} {'value':>14s} {'threshold':>10s}"]
    for name, c in report["checks"].items():
        value = c["value"] if isinstance(c["value"], str | list) else f"{c['value']:.4g}"
        lines.append(f"{name:22s} {'pass' if c['pass'] else 'FAIL':7s} {value!s:>14s} {c['threshold']!s:>10s}")
    lines.append(f"{'step':>4s} {'rms rad':>8s} {'max rad':>8s} {'fb share':>8s} {'grf rms':>8s} {'slip m':>8s} "
                 f"{'zmp m':>7s} {'settle s':>8s}")
    for s in report["per_step"]:
        lines.append(f"{s['step']:4d} {s['tracking_rms']:8.4f} {s['tracking_max']:8.4f} {s['feedback_share']:8.3f} "
                     f"{s['grf_rms']:8.3f} {s['slip']:8.5f} {s['zmp_margin']:7.4f} {s['settle_time']:8.3f}")
    return "\n".join(lines)
