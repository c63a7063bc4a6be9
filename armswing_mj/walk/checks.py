"""The replay's checks: per-step figures of a simulated run, and one small function per check.

Each check returns a :class:`Check`: value, threshold, direction (the value must be ``<=`` or
``>=`` the threshold), unit and verdict; :func:`validate` gathers them into the report.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.ndimage import uniform_filter1d

from armswing_mj.robot.dynamics import centre_of_pressure
from armswing_mj.robot.gaitfile import Gait, grf_columns
from armswing_mj.robot.kinematics import BipedKinematics
from armswing_mj.robot.phases import CONTACTS, WALK, Phase
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.control import step_labels
from armswing_mj.walk.simulate import Run


@dataclasses.dataclass(frozen=True)
class Thresholds:
    """Pass/fail limits of the replay checks (per step, over the steps completed).

    tracking_rms, tracking_max: joint tracking error of actuated joints, rad, outside the grace
      windows (MuJoCo's soft impact takes milliseconds to turn the velocities the rigid gait turns at
      once, and a heel that lands early starts the next step's reference there).
    feedback_share: rms ||tau_fb|| / rms ||tau_ff||, outside the grace windows too.
    grf_rms: rms difference of MuJoCo's foot forces and the gait's, as a fraction of m g,
      outside the grace windows (the gait's impact is instantaneous, MuJoCo's lasts ms).
    friction_ratio: largest |fx| / fz of a loaded foot (fz > ``loaded`` m g) outside the grace
      windows, forces read as a force plate does (``force_window``), against this limit; None: the
      gait's own mu (meta.mu, the cone it was optimised in).
    slip: horizontal travel of a contact point while touching, m.
    foot_lift: the stance foot is flat in single support while its heel and toe contact points stay
      within this of the floor outside the grace windows, m: MuJoCo's soft contact sinks the sole
      about 0.25 mm, a foot that tips over its heel or toe lifts the other end by millimetres.
      (The centre of pressure of MuJoCo's heel and toe forces, each step's ``zmp_margin``, is
      reported, not judged: it is as noisy as the split of the load between two stiff contacts of
      one rigid sole, while the foot's heights say whether it turned.)
    arm_period: passive arm state at each step start against the gait's, as a fraction of the
      gait's arm motion (angles against the arm's half range, rates against its peak rate; at least
      0.05 rad and 0.5 rad/s): a 60 deg swing is not judged by the tolerance of a 5 deg one.
    arm_growth: largest growth per step of that deviation of a periodic arm motion.
    grace: time around each phase boundary where contacts of both phases are expected, s.
    settle: time after the toe impact that MuJoCo's soft contact takes to bring the new
      stance foot down flat (heel and toe within ``foot_lift`` of the floor; the rigid model
      does it at once); the force, friction and flat-foot checks skip it, and each step reports
      its actual settling time, s.
    force_window: contact forces are averaged over this window before the centre of
      pressure and the friction ratio (a force plate of 1 / window bandwidth): single
      0.5 ms steps of contact chatter are solver noise, not a slipping foot, s.
    loaded: a foot is loaded (its friction ratio counts) above this fraction of m g.
    fall_height: torso (hip) height below which the biped has fallen, m; fall_pitch: |torso pitch|, rad.
    """

    tracking_rms: float = 0.05
    tracking_max: float = 0.15
    feedback_share: float = 0.5
    grf_rms: float = 0.25
    friction_ratio: float | None = None
    slip: float = 0.01
    foot_lift: float = 0.0005
    arm_period: float = 0.2
    arm_growth: float = 1.0
    grace: float = 0.03
    settle: float = 0.08
    force_window: float = 0.005
    loaded: float = 0.1
    fall_height: float = 0.5
    fall_pitch: float = 0.8


@dataclasses.dataclass(frozen=True)
class Check:
    """One check's verdict: ``value`` must be ``direction`` (``<=`` or ``>=``) ``threshold``, in ``unit``."""

    value: float | str | list
    threshold: float | str
    direction: str
    unit: str
    passed: bool

    def as_dict(self) -> dict:
        return {
            "pass": self.passed,
            "value": self.value,
            "threshold": self.threshold,
            "direction": self.direction,
            "unit": self.unit,
        }


def compare(value: float, direction: str, threshold: float, unit: str) -> Check:
    """value <= or >= threshold (a NaN value fails either way)."""
    passed = value <= threshold if direction == "<=" else value >= threshold
    return Check(value, threshold, direction, unit, bool(passed))


def _interp_phase(gait: Gait, t_local: np.ndarray, column: int) -> np.ndarray:
    """Linear interpolation of a grf column within each phase (the impact sample is duplicated)."""
    out = np.empty_like(t_local)
    ds = t_local < gait.ds_time
    n = gait.n_ds
    out[ds] = np.interp(t_local[ds], gait.t[:n], gait.grf[:n, column])
    out[~ds] = np.interp(t_local[~ds], gait.t[n:], gait.grf[n:, column])
    return out


def fallen(physics: Physics, qpos: np.ndarray, th: Thresholds) -> np.ndarray:
    """Whether each configuration qpos (..., nq) has fallen: the hip below ``fall_height`` or the torso
    pitched beyond ``fall_pitch``."""
    return (physics.hip_height(qpos) < th.fall_height) | (np.abs(physics.torso_pitch(qpos)) > th.fall_pitch)


def fall_time(physics: Physics, run: Run, th: Thresholds) -> float | None:
    """The first time of a fallen configuration (:func:`fallen`), s."""
    down = fallen(physics, run.qpos, th)
    return float(run.time[np.argmax(down)]) if down.any() else None


def _foot_forces(
    gait: Gait, run: Run, sel: np.ndarray, lab: dict, calm: np.ndarray, width: int, weight: float, th: Thresholds
) -> tuple[float, list[float]]:
    """MuJoCo's force sums per foot against the gait's grf (rms over the calm samples, per weight), and each
    foot's largest |fx| / fz while loaded (the forces averaged over ``width`` samples)."""
    grf_ref = np.column_stack(
        [_interp_phase(gait, run.local[sel], c) for c in grf_columns("fx_1", "fz_1", "fx_2", "fz_2")]
    )
    grf_sim = np.column_stack(
        [
            run.force[lab["heel_1"]][sel] + run.force[lab["toe_1"]][sel],
            run.force[lab["heel_2"]][sel] + run.force[lab["toe_2"]][sel],
        ]
    )
    grf_rms = float(np.sqrt(np.mean((grf_sim[calm] - grf_ref[calm]) ** 2)) / weight)
    ratio = []
    plate = uniform_filter1d(grf_sim, width, axis=0)
    for j in range(2):
        fx, fz = plate[:, 2 * j], plate[:, 2 * j + 1]
        loaded = calm & (fz > th.loaded * weight)
        ratio.append(float(np.max(np.abs(fx[loaded]) / fz[loaded])) if loaded.any() else 0.0)
    return grf_rms, ratio


def _slip(run: Run, sel: np.ndarray, sites: dict) -> float:
    """The largest horizontal travel of a contact point while it keeps touching, m."""
    slip = 0.0
    for g in CONTACTS:
        touch = run.touching[g][sel]
        both = touch[1:] & touch[:-1]
        slip = max(slip, float(np.sum(np.abs(np.diff(sites[g][sel][:, 0]))[both])))
    return slip


def _unexpected_contacts(run: Run, sel: np.ndarray, lab: dict, calm: np.ndarray, phase: np.ndarray) -> list[str]:
    """The contact points touching in a phase where the gait has them off, away from the boundaries."""
    expected = {spec.phase: {lab[n] for n in spec.pinned} for spec in WALK.phases}
    return sorted(
        g
        for g in CONTACTS
        if any((run.touching[g][sel] & calm & (phase == p)).any() and g not in expected[p] for p in expected)
    )


def step_figures(gait: Gait, run: Run, k: int, physics: Physics, sites: dict, th: Thresholds) -> dict:
    """The figures of step ``k`` of a run (tracking, feedback, forces, friction, slip, contacts, ZMP, settling)."""
    sel = run.step == k
    weight, sole = physics.weight, physics.sole_length
    lab = step_labels(k)
    t_local = run.local[sel]
    phase = run.phase[sel]
    # away from the phase boundaries: the gait's impact is instantaneous, MuJoCo's lasts ms
    calm = ~((np.abs(t_local - gait.ds_time) < th.grace) | (t_local < th.grace) | (gait.step_time - t_local < th.grace))
    tracked = calm.copy()
    settling = (t_local >= gait.ds_time) & (t_local < gait.ds_time + th.settle)
    width = max(1, round(th.force_window / (run.time[1] - run.time[0])))
    fz_heel = uniform_filter1d(run.force[lab["heel_1"]][sel][:, 1], width)
    fz_toe = uniform_filter1d(run.force[lab["toe_1"]][sel][:, 1], width)
    lift = np.maximum(sites[lab["heel_1"]][sel][:, 1], sites[lab["toe_1"]][sel][:, 1])  # stance foot, m
    flat = lift <= th.foot_lift
    # settling time: from the impact to the start of the last unbroken flat-foot stretch of the window
    window = np.flatnonzero((t_local >= gait.ds_time) & (t_local < gait.ds_time + 2 * th.settle))
    broken = window[~flat[window]]
    settle_time = float(t_local[broken[-1]] - gait.ds_time) if broken.size else 0.0
    calm &= ~settling
    act = physics.actuated
    err = (run.qpos[sel][:, act] - run.qpos_ref[sel][:, act])[tracked]
    ff = np.sqrt(np.mean(np.sum(run.tau_ff[sel][tracked] ** 2, axis=1)))
    fb = np.sqrt(np.mean(np.sum(run.tau_fb[sel][tracked] ** 2, axis=1)))
    grf_rms, ratio = _foot_forces(gait, run, sel, lab, calm, width, weight, th)
    slip, unexpected = _slip(run, sel, sites), _unexpected_contacts(run, sel, lab, calm, phase)
    # centre of pressure of the stance foot in single support, from MuJoCo's heel and toe forces
    ss = calm & (phase == Phase.SINGLE)
    fz_h, fz_t = fz_heel[ss], fz_toe[ss]
    cop = fz_t * sole / np.maximum(fz_h + fz_t, 1e-9)  # from the heel, along the sole
    margin = float(np.min(np.minimum(cop, sole - cop))) if ss.any() else float("nan")
    foot_lift = float(np.max(lift[ss])) if ss.any() else float("nan")
    return {
        "step": k,
        "tracking_rms": float(np.sqrt(np.mean(err**2))),
        "tracking_max": float(np.abs(err).max()),
        "tracking_rms_per_joint": dict(zip(physics.actuator_names, np.sqrt(np.mean(err**2, 0)).round(5).tolist())),
        "feedback_share": float(fb / ff),
        "grf_rms": grf_rms,
        "friction_ratio": dict(zip(("foot_1", "foot_2"), ratio)),
        "slip": slip,
        "unexpected_contacts": unexpected,
        "zmp_margin": margin,
        "foot_lift": foot_lift,
        "settle_time": settle_time,
    }


def _worst(steps: list[dict], key: str) -> float:
    return max((s[key] for s in steps), default=float("nan"))


def no_fall(steps: list[dict], n_steps: int, fell_at: float | None) -> Check:
    """Every requested step completed without a fall."""
    return Check(
        f"{len(steps)} of {n_steps} steps", "all steps", "==", "steps", fell_at is None and len(steps) == n_steps
    )


def friction_ratio(steps: list[dict], gait: Gait, th: Thresholds) -> Check:
    """The largest |fx| / fz of a loaded foot in any step, against ``th.friction_ratio`` (None: the gait's mu)."""
    worst = max((max(s["friction_ratio"].values()) for s in steps), default=float("nan"))
    return compare(worst, "<=", float(gait.meta.mu) if th.friction_ratio is None else th.friction_ratio, "1")


def unexpected_contacts(steps: list[dict]) -> Check:
    """No contact of the wrong phase away from the phase boundaries."""
    found = sorted({g for s in steps for g in s["unexpected_contacts"]})
    return Check(found, "none", "==", "contacts", not found)


def zmp_reference(gait: Gait, sole_length: float) -> Check:
    """The gait's own ZMP stays on the sole in single support (1 um of rounding allowed)."""
    ss = gait.phase == Phase.SINGLE
    zmp = centre_of_pressure(gait.grf[ss, grf_columns("fz_1")[0]], gait.grf[ss, grf_columns("my_1")[0]])
    margin = float(np.min(np.minimum(zmp, sole_length - zmp)))
    return Check(margin, 0.0, ">=", "m", margin >= -1e-6)


def arm_deviations(physics: Physics, run: Run, gait: Gait, steps: list[dict]) -> list[float]:
    """Passive arms (eq. 10 as the paper means it): the deviation of the arm state from the gait's at
    the start of each step after the first (the first instant of the step on the run's reference
    clock), as a fraction of the gait's arm motion: the larger of the angles' deviation over the arm's
    half range (at least 0.05 rad) and the rates' over its peak rate (at least 0.5 rad/s)."""
    arms = physics.arm_dofs
    angle = max(0.05, float(np.max(np.ptp(gait.qpos[:, arms], axis=0))) / 2)
    rate = max(0.5, float(np.max(np.abs(gait.qvel[:, arms]))))
    starts = [int(np.argmax(run.step == k)) for k in range(1, len(steps) + 1) if (run.step == k).any()]
    return [
        float(
            max(
                np.abs(run.qpos[i, arms] - run.qpos_ref[i, arms]).max() / angle,
                np.abs(run.qvel[i, arms] - run.qvel_ref[i, arms]).max() / rate,
            )
        )
        for i in starts
    ]


def arm_growth(deviations: list[float]) -> float:
    """The growth of the arm deviation per step: the geometric mean of the ratios of successive step
    starts over the second half of the run (> 1: a drifting arm motion; <= 1: a periodic one, reached
    or approached). NaN with fewer than three step starts."""
    tail = np.maximum(np.asarray(deviations[len(deviations) // 2 :]), 1e-12)
    if len(deviations) < 3 or tail.size < 2:
        return float("nan")
    return float(np.exp(np.mean(np.diff(np.log(tail)))))


def arm_periodicity(deviations: list[float], th: Thresholds) -> Check:
    """The arm state at the last step start is the gait's, within ``arm_period``; a run with no step start
    after the first (nothing to compare) fails."""
    return compare(deviations[-1] if deviations else float("nan"), "<=", th.arm_period, "of the arm's motion")


def arm_drift(deviations: list[float], th: Thresholds) -> Check:
    """The arm motion is periodic (deviation per step not growing beyond ``arm_growth``) unless it stays
    within ``arm_period`` anyway; a run with no step start after the first fails (no motion to judge)."""
    growth = arm_growth(deviations)
    small = bool(deviations) and max(deviations) <= th.arm_period
    return Check(growth, th.arm_growth, "<=", "per step", bool(deviations) and bool(small or growth <= th.arm_growth))


def validate(gait: Gait, run: Run, steps: int, thresholds: Thresholds = Thresholds()) -> dict:
    """The validation report of a run of ``steps`` steps: per step and overall figures, each
    check with its threshold, direction, unit and verdict."""
    th = thresholds
    physics = Physics.of(gait.arms)
    kin = BipedKinematics(physics.model)
    fell_at = fall_time(physics, run, th)
    frames = kin.frames(run.qpos)
    sites = {g: kin.site(frames, g) for g in CONTACTS}
    per_step = []
    for k in range(steps):
        sel = run.step == k
        if not sel.any() or (fell_at is not None and run.time[sel][-1] >= fell_at):
            break
        per_step.append(step_figures(gait, run, k, physics, sites, th))
    s = per_step
    checks = {
        "no_fall": no_fall(s, steps, fell_at),
        "tracking_rms": compare(_worst(s, "tracking_rms"), "<=", th.tracking_rms, "rad"),
        "tracking_max": compare(_worst(s, "tracking_max"), "<=", th.tracking_max, "rad"),
        "feedback_share": compare(_worst(s, "feedback_share"), "<=", th.feedback_share, "1"),
        "grf_rms": compare(_worst(s, "grf_rms"), "<=", th.grf_rms, "m g"),
        "friction_ratio": friction_ratio(s, gait, th),
        "slip": compare(_worst(s, "slip"), "<=", th.slip, "m"),
        "unexpected_contacts": unexpected_contacts(s),
        "foot_flat": compare(_worst(s, "foot_lift"), "<=", th.foot_lift, "m"),
        "impact_settle": compare(_worst(s, "settle_time"), "<=", th.settle, "s"),
        "zmp_reference": zmp_reference(gait, physics.sole_length),
    }
    if gait.arms.swinging_freely:
        deviations = arm_deviations(physics, run, gait, s)
        for k, d in enumerate(deviations[: len(s) - 1], start=1):
            s[k]["arm_deviation"] = d
        checks["arm_periodicity"] = arm_periodicity(deviations, th)
        checks["arm_drift"] = arm_drift(deviations, th)
    verdicts = {k: c.as_dict() for k, c in checks.items()}
    return {
        "gait": {
            "mode": gait.mode,
            "speed": gait.speed,
            "stiffness": gait.stiffness,
            "criterion": gait.meta.criterion,
        },
        "steps_requested": steps,
        "steps_completed": len(s),
        "fall_time": fell_at,
        "checks": verdicts,
        "passed": all(v["pass"] for v in verdicts.values()),
        "per_step": s,
    }
