"""Is the gait what the optimiser claims? MuJoCo's forward dynamics, no controller, no gains.

Per phase, the model of the gait's arms with contacts off and the phase's contacts held as
equality constraints instead (double support: heel_1 and toe_2 pinned to the floor where they
are at the phase start; single support: foot 1 held flat, heel_1 and toe_1 pinned, which in the
plane welds it), driven open loop by the
gait's torques (a cubic spline through the file's samples, not clamped: the torque limits are the
optimiser's constraints at the samples, and a spline between two samples at the limit overshoots
it), integrated by RK4:

- shooting: from every sample's state to the next sample; the mean acceleration error over the
  interval, |dqd| / h (rad/s^2 or m/s^2), as a fraction of the phase's peak acceleration |qdd| is
  the verdict's figure: it measures whether the file's torques produce the file's motion, whatever
  the stability of the motion, at the motion's own scale (a 2 m/s gait accelerates its joints
  three times as hard as a 1 m/s one, and the spline's error between samples grows with it).
- open loop: from the phase's start (the post-impact state for single support) to its end; the
  end-state error is reported, not judged: a biped on one foot is an inverted pendulum, so the
  error of a consistent gait grows by the phase's own instability (e^(t / 0.3 s) or so).
- the constraint forces of MuJoCo at the samples against the gait's ground reactions (rms, as a
  fraction of m g);
- the first time a foot that the phase holds off the floor goes below it in the open-loop run.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import itertools

import mujoco
import numpy as np
from scipy.interpolate import CubicSpline

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait, grf_columns
from armswing_mj.robot.model import build_spec
from armswing_mj.robot.phases import PhaseSpec
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.checks import Check, compare

#: RK4 step of the consistency runs, s (the sample intervals are 2-25 ms).
TIMESTEP = 2e-4
#: Equality constraints as stiff as the step allows: time constant (s) and damping ratio, and the
#: impedance (solimp) at its largest.
CONSTRAINT_SOLREF = (0.001, 1.0)
CONSTRAINT_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: A point held off the floor touches it below this height, m.
TOUCH_DEPTH = 1e-4


@dataclasses.dataclass(frozen=True)
class ConsistencyThresholds:
    """acceleration_defect: largest mean acceleration error of a sample interval as a fraction of
      the phase's peak |qdd|. Measured over the 558 committed gaits (docs/validation/consistency/):
      at most 0.0055 outside the held-step scan (the first double-support interval of a 2.3 m/s
      gait, where the torques change by 100 N m between the first two samples and the spline cannot
      follow), 0.012-0.028 for that scan's optima at k = 44.25-51, whose double support 11 samples
      do not resolve (docs/validator.md); the same gaits with their torques 5% off: at least 0.023.
    force_rms: rms difference of MuJoCo's constraint forces and the gait's ground reactions, m g
      (committed gaits: at most 3e-4)."""

    acceleration_defect: float = 0.01
    force_rms: float = 0.02


def _spec(gait: Gait, phase: str) -> PhaseSpec:
    """The phase of the gait's structure named ``phase`` (its key: ``double_support``...): its contacts."""
    for spec in gait.structure.phases:
        if spec.phase.key == phase:
            return spec
    raise ValueError(f"the gait has no phase {phase!r}; its phases are {[s.phase.key for s in gait.structure.phases]}")


def _phase_samples(gait: Gait, phase: str) -> np.ndarray:
    return np.flatnonzero(gait.phase == _spec(gait, phase).phase)


def phase_model(gait: Gait, phase: str) -> mujoco.MjModel:
    """The gait's model for one phase: contacts off, the phase's contacts as equality constraints
    at their places at the phase start, RK4 at :data:`TIMESTEP` (a fresh copy)."""
    start = _phase_samples(gait, phase)[0]
    return copy.deepcopy(_phase_model(gait.arms, _spec(gait, phase).pinned, tuple(np.round(gait.qpos[start], 12))))


@functools.lru_cache(maxsize=32)
def _phase_model(arms: ArmConfig, pinned: tuple[str, ...], qpos0: tuple) -> mujoco.MjModel:
    physics = Physics.of(arms)
    data = mujoco.MjData(physics.model)
    data.qpos[:] = qpos0
    mujoco.mj_kinematics(physics.model, data)
    spec = build_spec(arms)
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    for act in spec.actuators:
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    for site in pinned:
        spec.worldbody.add_site(name=f"anchor_{site}", pos=data.site_xpos[physics.model.site(site).id].copy())
        eq = spec.add_equality(
            name=f"hold_{site}",
            type=mujoco.mjtEq.mjEQ_CONNECT,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            name1=site,
            name2=f"anchor_{site}",
        )
        eq.solref, eq.solimp = list(CONSTRAINT_SOLREF), list(CONSTRAINT_SOLIMP)
    return spec.compile()


def _torques(gait: Gait, samples: np.ndarray) -> CubicSpline:
    return CubicSpline(gait.t[samples], gait.tau[samples])


def _integrate(model, data, torque: CubicSpline, t0: float, t1: float, scale: float = 1.0, watch=None):
    """Step ``data`` from t0 to t1 under the torques; returns the first time a watched site goes
    below the floor (``watch``: site ids), or None."""
    n = max(1, round((t1 - t0) / TIMESTEP))
    model.opt.timestep = (t1 - t0) / n
    touched = None
    for i in range(n):
        data.ctrl[:] = scale * torque(t0 + (i + 0.5) * model.opt.timestep)
        mujoco.mj_step(model, data)
        if watch is not None and touched is None and np.any(data.site_xpos[watch, 2] < -TOUCH_DEPTH):
            touched = t0 + (i + 1) * model.opt.timestep
    return touched


def _foot_forces(model, data, pinned: tuple[str, ...]) -> np.ndarray:
    """MuJoCo's constraint forces on the feet as the gait's grf columns (fx_1, fz_1, my_1, fx_2, fz_2,
    my_2): a connect's force (world frame, on its first site) summed per foot, the moment about +y at
    the foot's first pinned point (r x f)_y = r_z f_x - r_x f_z."""
    out = np.zeros(6)
    origin = {}
    for site in pinned:
        eq = model.equality(f"hold_{site}").id
        rows = np.flatnonzero((data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (data.efc_id == eq))
        fx, fz = data.efc_force[rows][[0, 2]]
        foot = site[-1]
        x, z = data.site_xpos[model.site(site).id][[0, 2]]
        x0, z0 = origin.setdefault(foot, (x, z))
        out[grf_columns(f"fx_{foot}", f"fz_{foot}", f"my_{foot}")] += (fx, fz, (z - z0) * fx - (x - x0) * fz)
    return out


def phase_consistency(gait: Gait, phase: str, *, scale: float = 1.0) -> dict:
    """The figures of one phase (module docstring); ``scale`` multiplies the torques (a test's broken gait). A
    phase of no duration (heel-off's toe support at none) has nothing to integrate: its figures are zero."""
    samples = _phase_samples(gait, phase)
    if gait.t[samples[-1]] <= gait.t[samples[0]]:
        none = ("duration", "acceleration_defect", "peak_acceleration", "relative_defect", "force_rms")
        return dict.fromkeys(none, 0.0) | {"end_angle_error": 0.0, "end_rate_error": 0.0, "first_touch": None}
    model = phase_model(gait, phase)
    data = mujoco.MjData(model)
    torque = _torques(gait, samples)
    physics = Physics.of(gait.arms)
    spec = _spec(gait, phase)
    watch = np.array([model.site(s).id for s in spec.off])
    defects, forces, touched = [], [], None
    for a, b in itertools.pairwise(samples):
        data.qpos[:], data.qvel[:] = gait.qpos[a], gait.qvel[a]
        data.ctrl[:] = scale * gait.tau[a]
        mujoco.mj_forward(model, data)
        forces.append(_foot_forces(model, data, spec.pinned) - gait.grf[a])
        # the last interval ends on a contact (toe_2 at the impact, heel_2 at T): no touch counts there
        touch = _integrate(model, data, torque, gait.t[a], gait.t[b], scale, watch if b != samples[-1] else None)
        touched = touched if touched is not None else touch
        defects.append(float(np.abs(data.qvel - gait.qvel[b]).max() / (gait.t[b] - gait.t[a])))
    data.qpos[:], data.qvel[:] = gait.qpos[samples[0]], gait.qvel[samples[0]]
    mujoco.mj_forward(model, data)
    _integrate(model, data, torque, gait.t[samples[0]], gait.t[samples[-1]], scale)
    end = samples[-1]
    joints = physics.joints
    peak = float(np.abs(gait.qacc[samples]).max())
    return {
        "duration": float(gait.t[end] - gait.t[samples[0]]),
        "acceleration_defect": max(defects),
        "peak_acceleration": peak,
        "relative_defect": max(defects) / peak,
        "force_rms": float(np.sqrt(np.mean(np.square(forces)))) / physics.weight,
        "end_angle_error": float(np.abs(data.qpos[joints] - gait.qpos[end, joints]).max()),
        "end_rate_error": float(np.abs(data.qvel - gait.qvel[end]).max()),
        "first_touch": touched,
    }


def consistency(gait: Gait, thresholds: ConsistencyThresholds = ConsistencyThresholds(), *, scale: float = 1.0) -> dict:
    """The consistency report: per phase its figures, and the checks (value, direction, threshold,
    unit, verdict): the acceleration defect, the constraint forces, no touch of a foot held off."""
    th = thresholds
    phases = {spec.phase.key: phase_consistency(gait, spec.phase.key, scale=scale) for spec in gait.structure.phases}
    checks: dict[str, Check] = {}
    for name, f in phases.items():
        short = _spec(gait, name).phase.short
        checks[f"defect_{short}"] = compare(f["relative_defect"], "<=", th.acceleration_defect, "of peak qdd")
        checks[f"force_{short}"] = compare(f["force_rms"], "<=", th.force_rms, "m g")
        touch = f["first_touch"]
        checks[f"no_touch_{short}"] = Check(
            "none" if touch is None else f"at {touch:.4f} s", "none", "==", "s", touch is None
        )
    verdicts = {k: c.as_dict() for k, c in checks.items()}
    return {"phases": phases, "checks": verdicts, "passed": all(v["pass"] for v in verdicts.values())}
