"""The optimal-gait problem of one mode and speed: criterion and constraints (docs/spec.md section 4).

Every constraint is written g >= 0 and scaled to order one: forces by the
weight m g, moments by m g Lp, torques by their limit, rates by their limit,
heights in cm. The groups (each a row block) are:

============  ==================================================================
group         law, on which samples
============  ==================================================================
reach         loop closure possible (two-link reach margin), boundaries + DS
friction_ds   fz >= fz_min, mu fz -+ fx >= 0 at heel_1 and toe_2, DS samples
friction_ss   fz >= 0, mu fz -+ fx >= 0 for foot 1's wrench, SS samples
zmp_ss        -lp + e <= ZMP - ankle <= ld - e, e the ZMP margin (as -my - e fz >= 0,
              (Lp - e) fz + my >= 0), SS
impulse       friction and ZMP (with its margin) of the impact impulse
takeoff       vertical velocity of heel_2 and toe_2 just after impact >= 0
clearance     swing heel_2, toe_2 height >= clearance * 4 s (1 - s) in SS, s the SS
              time fraction (not where they touch: toe_2 at Tds, heel_2 at T);
              no penetration in DS: toe_1 and heel_2 >= 0
torque        |tau_i| <= limit, all samples
speed         |qd_j| <= limit for every non-root joint, all samples
range         joint and torso-pitch ranges, all samples
============  ==================================================================

The criterion C = (1/d) int_0^T tau^T tau dt (N^2 m s) is integrated with
Simpson's rule on each phase's uniform samples (the tau of the file).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.integrate

from armswing_mj.optim.trajectory import StepBuilder, StepMotion
from armswing_mj.optim.variables import GaitLayout
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.biped import Biped
from armswing_mj.robot.dynamics import (
    DoubleSupport,
    SingleSupport,
    centre_of_pressure,
    friction_cone_rows,
    inverse_dynamics,
    split_double_support,
    split_single_support,
    zmp_rows,
)
from armswing_mj.robot.gaitfile import grf_columns
from armswing_mj.robot.params import DEFAULT_LIMITS, DEFAULT_SAMPLES, GaitLimits, check_speed

#: Heights and loop-reach margins enter the constraints in this unit, m (1 cm): order one.
HEIGHT_SCALE = 0.01


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """Everything computed at one variable vector."""

    x: np.ndarray
    motion: StepMotion
    tau: np.ndarray  # (N, nu) N m
    grf: np.ndarray  # (N, 6) foot 1 (fx, fz, my), foot 2 (fx, fz, my)
    zmp: np.ndarray  # (N,) world x, NaN in DS
    ds: DoubleSupport
    ss: SingleSupport
    criterion: float  # N^2 m s
    constraints: np.ndarray  # (m,) scaled, feasible where >= 0
    groups: tuple[tuple[str, slice], ...]
    equalities: np.ndarray  # (p,) scaled, feasible where == 0 (passive arm periodicity)

    def violation(self) -> float:
        """Largest scaled violation: max(0, -g) of the inequalities, |h| of the equalities."""
        worst = float(max(0.0, -self.constraints.min())) if self.constraints.size else 0.0
        return max(worst, float(np.abs(self.equalities).max())) if self.equalities.size else worst

    def violations_by_group(self) -> dict[str, float]:
        out = {name: float(max(0.0, -self.constraints[s].min())) for name, s in self.groups if s.stop > s.start}
        if self.equalities.size:
            out["arm_periodicity"] = float(np.abs(self.equalities).max())
        return out


def simpson(values: np.ndarray, t: np.ndarray) -> float:
    """Simpson's rule of samples (N,) on uniform t (N,), N odd."""
    return float(scipy.integrate.simpson(values, x=t))


class GaitProblem:
    """Criterion and constraints of the optimal gait for an arm configuration and a speed.

    Args:
      arms: the :class:`ArmConfig` (a mode name: its arms without a spring); a free stiffness is a
        variable, its ``stiffness`` the start value.
      speed: V in m/s.
      n_ds, n_ss: samples of double and single support (odd).
      limits: the gait limits (used when no ``biped`` is given).
    """

    def __init__(self, arms: ArmConfig | str, speed: float, *, n_ds: int = DEFAULT_SAMPLES[0],
                 n_ss: int = DEFAULT_SAMPLES[1],
                 limits: GaitLimits = DEFAULT_LIMITS, biped: Biped | None = None):
        self.speed = check_speed(speed)
        self.biped = biped if biped is not None else Biped(arms, limits=limits)
        self.layout = GaitLayout(self.biped.arm_config, limits=self.biped.limits)
        self.builder = StepBuilder(self.biped, self.layout, self.speed, n_ds=n_ds, n_ss=n_ss)
        b = self.biped
        self.weight = b.weight
        self.range_joints = np.array([i for i, n in enumerate(b.joint_names) if n not in ("root_x", "root_z")], int)
        lim = b.limits
        self.range_lower = np.array([lim.joint_range(b.joint_names[i]).lower for i in self.range_joints])
        self.range_upper = np.array([lim.joint_range(b.joint_names[i]).upper for i in self.range_joints])
        self.speed_joints = np.array([i for i, n in enumerate(b.joint_names) if not n.startswith("root")], int)

    #: scale of the passive-arm periodicity residuals: angles in rad, rates in units of 10 rad/s
    _periodicity_scale = np.array([1.0, 1.0, 0.1, 0.1])

    @property
    def size(self) -> int:
        return self.layout.size

    def evaluate(self, x: np.ndarray) -> Evaluation:
        b, lim = self.biped, self.biped.limits
        motion = self.builder.build(x)
        n_ds = motion.n_ds
        b.set_stiffness(motion.stiffness)  # a free spring enters the arm rows at its present value
        lhs = inverse_dynamics(b, motion.qpos, motion.qvel, motion.qacc)
        sl_ds, sl_ss = slice(0, n_ds), slice(n_ds, None)
        ds = split_double_support(b, motion.qpos[sl_ds], motion.qvel[sl_ds], motion.qacc[sl_ds], lhs=lhs[sl_ds])
        ss = split_single_support(b, motion.qpos[sl_ss], motion.qvel[sl_ss], motion.qacc[sl_ss], lhs=lhs[sl_ss])
        tau = np.concatenate([ds.tau, ss.tau])
        n = len(motion.t)
        grf = np.zeros((n, 6))
        grf[sl_ds, grf_columns("fx_1", "fz_1")] = ds.r1
        grf[sl_ds, grf_columns("fx_2", "fz_2")] = ds.r2
        grf[sl_ss, grf_columns("fx_1", "fz_1", "my_1")] = ss.wrench
        zmp = np.full(n, np.nan)
        zmp[sl_ss] = centre_of_pressure(ss.wrench[:, 1], ss.wrench[:, 2])  # heel_1 is at x = 0
        power = np.sum(tau**2, axis=1)
        t = motion.t
        criterion = (simpson(power[sl_ds], t[sl_ds]) + simpson(power[sl_ss], t[sl_ss])) / motion.step_length

        mu, w, lp = lim.mu, self.weight, b.sole_length
        groups: list[tuple[str, np.ndarray]] = []
        groups.append(("reach", motion.reach / HEIGHT_SCALE))

        def cone(fx, fz, fz_min=0.0):
            return np.concatenate(friction_cone_rows(fx, fz, mu, fz_min)) / w

        fz_min = lim.normal_force_min * w
        groups.append(("friction_ds", np.concatenate([cone(ds.r1[:, 0], ds.r1[:, 1], fz_min),
                                                      cone(ds.r2[:, 0], ds.r2[:, 1], fz_min)])))
        groups.append(("friction_ss", cone(ss.wrench[:, 0], ss.wrench[:, 1])))
        def zmp_inside(fz, my):
            return np.concatenate(zmp_rows(fz, my, lp, lim.zmp_margin))

        groups.append(("zmp_ss", zmp_inside(ss.wrench[:, 1], ss.wrench[:, 2]) / (w * lp)))
        imp = motion.impact.impulse
        mom = w * motion.step_time  # impulse scale, N s
        groups.append(("impulse", np.concatenate([cone(imp[:1], imp[1:2]) * w / mom,
                                                  zmp_inside(imp[1:2], imp[2:3]) / (mom * lp)])))
        q_imp = motion.qpos[n_ds]
        frames_imp = b.kin.frames(q_imp[None])
        v_plus = motion.impact.qvel_plus[None]
        takeoff = [b.kin.site_velocity(frames_imp, v_plus, s)[0, 1] for s in ("heel_2", "toe_2")]
        groups.append(("takeoff", np.array(takeoff)))

        frames = b.kin.frames(motion.qpos)
        z = {s: b.kin.site(frames, s)[:, 1] for s in ("heel_2", "toe_2", "toe_1")}
        s_ss = (motion.t[n_ds:] - motion.ds_time) / (motion.step_time - motion.ds_time)
        clear = lim.clearance * 4 * s_ss * (1 - s_ss)
        groups.append(("clearance", np.concatenate([
            z["heel_2"][n_ds:-1] - clear[:-1], z["toe_2"][n_ds + 1:] - clear[1:],  # swing foot in SS
            z["toe_1"][:n_ds - 1], z["heel_2"][1:n_ds]]) / HEIGHT_SCALE))  # no penetration in DS
        groups.append(("torque", np.concatenate([(b.torque_max - tau).ravel(), (b.torque_max + tau).ravel()]) / b.torque_max.max()))
        qd = motion.qvel[:, self.speed_joints]
        vmax = lim.joint_speed_max
        groups.append(("speed", np.concatenate([(vmax - qd).ravel(), (vmax + qd).ravel()]) / vmax))
        q = motion.qpos[:, self.range_joints]
        groups.append(("range", np.concatenate([(q - self.range_lower).ravel(), (self.range_upper - q).ravel()])))

        slices, start = [], 0
        for name, g in groups:
            slices.append((name, slice(start, start + g.size)))
            start += g.size
        return Evaluation(x=np.array(x, float), motion=motion, tau=tau, grf=grf, zmp=zmp, ds=ds, ss=ss,
                          criterion=float(criterion), constraints=np.concatenate([g for _, g in groups]),
                          groups=tuple(slices),
                          equalities=self._periodicity_scale[:motion.arm_periodicity.size] * motion.arm_periodicity)
