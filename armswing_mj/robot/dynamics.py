"""Inverse dynamics of the gait phases from ``mj_inverse`` (docs/spec.md section 3).

Eq. 1, D qdd + N + Q = B Gamma + J1^T r1 + J2^T r2, is split into joint
torques Gamma and ground reactions r. MuJoCo's ``mj_inverse`` with contacts
and constraints disabled gives the left-hand side (minus the shoulder
springs); the contact Jacobians come from :mod:`armswing_mj.robot.kinematics`.

Conventions (docs/spec.md section 6): forces in N act at the contact sites; moments in
N m about +y; single support foot 1 wrench (fx, fz, my) with my about heel_1;
double support point forces at heel_1 and toe_2.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from armswing_mj.robot.biped import Biped


def inverse_dynamics(biped: Biped, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """Left-hand side of eq. 1, ``D qacc + bias - passive``, (N, nv) in N or N m.

    Args: qpos (N, nq) or (nq,), qvel and qacc (N, nv) or (nv,).
    """
    qpos = biped.check_batch("qpos", qpos, biped.nq)
    qvel = biped.check_batch("qvel", qvel, biped.nv)
    qacc = biped.check_batch("qacc", qacc, biped.nv)
    if not qpos.shape[0] == qvel.shape[0] == qacc.shape[0]:
        raise ValueError(f"qpos, qvel, qacc need the same number of rows; got {qpos.shape[0]}, {qvel.shape[0]}, {qacc.shape[0]}")
    m, d = biped.model, biped.data
    out = np.empty((qpos.shape[0], biped.nv))
    for i in range(qpos.shape[0]):
        d.qpos[:] = qpos[i]
        d.qvel[:] = qvel[i]
        d.qacc[:] = qacc[i]
        mujoco.mj_inverse(m, d)
        out[i] = d.qfrc_inverse
    return out


@dataclasses.dataclass(frozen=True)
class SingleSupport:
    """Split of eq. 1 with foot 1 flat. Shapes for N samples.

    tau: (N, nu) actuator torques, N m. wrench: (N, 3) foot 1 (fx, fz, my about heel_1).
    residual: (N,) relative residual of eq. 1, ||lhs - B tau - J1^T r1|| / ||lhs||;
      for passive arms this is the arm rows, which vanish only if the arm
      accelerations obey eq. 9.
    """

    tau: np.ndarray
    wrench: np.ndarray
    residual: np.ndarray


def split_single_support(biped: Biped, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray,
                         lhs: np.ndarray | None = None) -> SingleSupport:
    """Torques and foot-1 wrench for single support (n + 3 = nv unknowns of the base and
    actuated rows; a unique solution). ``lhs`` may pass a precomputed :func:`inverse_dynamics`."""
    qpos = biped.check_batch("qpos", qpos, biped.nq)
    if lhs is None:
        lhs = inverse_dynamics(biped, qpos, qvel, qacc)
    jac = biped.kin.foot_jacobian(biped.kin.frames(qpos), 1)  # (N, 3, nv)
    base = biped.base
    wrench = np.linalg.solve(np.transpose(jac[:, :, base], (0, 2, 1)), lhs[:, base][..., None])[..., 0]
    contact = np.einsum("nkv,nk->nv", jac, wrench)
    tau = (lhs - contact)[:, biped.actuated] / biped.model.actuator_gear[:, 0]
    residual = lhs - contact - tau @ biped.B.T
    return SingleSupport(tau, wrench, _relative(residual, lhs))


@dataclasses.dataclass(frozen=True)
class DoubleSupport:
    """Split of eq. 1 with point contacts at heel_1 and toe_2. Shapes for N samples.

    tau: (N, nu), N m. r1, r2: (N, 2) forces (fx, fz) at heel_1 and toe_2, N.
    r2x_opt: (N,) the unconstrained minimiser of tau^T tau (Appendix A, eq. A.7).
    interval: (N, 2) admissible [lower, upper] of r2x (friction cones and fz >= 0 on
      both feet); lower > upper when none exists.
    feasible: (N,) bool, an admissible r2x exists; where it does not, r2x is the
      one of least worst violation and the cone margins show that violation.
    residual: (N,) relative residual of eq. 1 (arm rows for passive arms).
    """

    tau: np.ndarray
    r1: np.ndarray
    r2: np.ndarray
    r2x_opt: np.ndarray
    interval: np.ndarray
    feasible: np.ndarray
    residual: np.ndarray


def split_double_support(biped: Biped, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray, *,
                         mu: float | None = None, lhs: np.ndarray | None = None) -> DoubleSupport:
    """Torques and reactions in double support, r2x chosen per Appendix A.

    Gamma = F1 + F2 r2x; r2x* = -(F2^T F2)^-1 F1^T F2, clamped to the interval
    where mu fz >= |fx| and fz >= 0 hold at both contacts (mu from the biped's
    limits unless given).
    """
    mu = biped.limits.mu if mu is None else float(mu)
    qpos = biped.check_batch("qpos", qpos, biped.nq)
    if lhs is None:
        lhs = inverse_dynamics(biped, qpos, qvel, qacc)
    frames = biped.kin.frames(qpos)
    jh = biped.kin.site_jacobian(frames, "heel_1")  # (N, 2, nv)
    jt = biped.kin.site_jacobian(frames, "toe_2")
    base = biped.base
    # base rows: [jh_x, jh_z, jt_z]^T [r1x, r1z, r2z] = lhs_base - jt_x^T r2x
    g = np.stack([jh[:, 0, base], jh[:, 1, base], jt[:, 1, base]], axis=-1)  # (N, 3, 3)
    rhs = np.stack([lhs[:, base], -jt[:, 0, base]], axis=-1)  # (N, 3, 2): constant and r2x parts
    sol = np.linalg.solve(g, rhs)  # (N, 3, 2): [r1x, r1z, r2z] = sol[..., 0] + sol[..., 1] r2x
    act = biped.actuated
    gear = biped.model.actuator_gear[:, 0]
    # Gamma = F1 + F2 r2x
    contact0 = jh[:, 0, :] * sol[:, 0, 0, None] + jh[:, 1, :] * sol[:, 1, 0, None] + jt[:, 1, :] * sol[:, 2, 0, None]
    contact1 = jh[:, 0, :] * sol[:, 0, 1, None] + jh[:, 1, :] * sol[:, 1, 1, None] + jt[:, 1, :] * sol[:, 2, 1, None] + jt[:, 0, :]
    f1 = (lhs - contact0)[:, act] / gear
    f2 = -contact1[:, act] / gear
    r2x_opt = -np.einsum("ni,ni->n", f1, f2) / np.einsum("ni,ni->n", f2, f2)
    # the four force components, affine in r2x: value = c0 + c1 r2x
    c0 = np.stack([sol[:, 0, 0], sol[:, 1, 0], np.zeros(len(lhs)), sol[:, 2, 0]], axis=-1)  # r1x r1z r2x r2z
    c1 = np.stack([sol[:, 0, 1], sol[:, 1, 1], np.ones(len(lhs)), sol[:, 2, 1]], axis=-1)
    lower, upper = admissible_interval(c0, c1, mu)
    feasible = lower <= upper
    r2x = np.where(feasible, np.clip(r2x_opt, lower, np.maximum(lower, upper)), 0.0)
    if not feasible.all():
        bad = ~feasible
        r2x[bad] = least_violating(c0[bad], c1[bad], mu, r2x_opt[bad])
    forces = c0 + c1 * r2x[:, None]
    tau = f1 + f2 * r2x[:, None]
    r1, r2 = forces[:, :2], forces[:, 2:]
    residual = lhs - np.einsum("nkv,nk->nv", jh, r1) - np.einsum("nkv,nk->nv", jt, r2) - tau @ biped.B.T
    return DoubleSupport(tau, r1, r2, r2x_opt, np.stack([lower, upper], axis=-1), feasible, _relative(residual, lhs))


def friction_cone_rows(fx, fz, mu: float, fz_min=0.0) -> tuple:
    """The friction cone of a contact force as three rows >= 0: fz - fz_min, mu fz - fx, mu fz + fx
    (eq. 14-15). Plain arithmetic, so it takes arrays or CasADi symbols alike: the optimiser's
    numerical problem, its symbolic transcription and Appendix A's r2x interval share it."""
    return fz - fz_min, mu * fz - fx, mu * fz + fx


def zmp_rows(fz, my, sole_length: float, margin=0.0) -> tuple:
    """The ZMP of a foot wrench inside its sole as two rows >= 0 (eq. 16): the ZMP behind the heel,
    -my / fz, in [margin, Lp - margin], multiplied through by fz > 0: -my - margin fz and
    (Lp - margin) fz + my. Arrays or CasADi symbols alike."""
    return -my - margin * fz, (sole_length - margin) * fz + my


def centre_of_pressure(fz, my):
    """The ZMP of a foot wrench (fz N, my N m about the heel) as its distance ahead of the heel, m."""
    return -my / fz


def _cone_rows(c0: np.ndarray, c1: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """The six inequalities a + b r2x >= 0 (fz >= 0, mu fz -+ fx >= 0, both contacts): a, b (N, 6).

    The normal forces do not depend on r2x (the CoM equations fix r1z and r2z
    from the sum r1x + r2x, Appendix A); slopes below 1e-9 (the slope of r2x
    itself is 1) are rounding and set to 0 so that they bound nothing.
    """
    a, b = [], []
    for fx, fz in ((0, 1), (2, 3)):
        a += friction_cone_rows(c0[:, fx], c0[:, fz], mu)
        b += friction_cone_rows(c1[:, fx], c1[:, fz], mu)
    b = np.stack(b, -1)
    return np.stack(a, -1), np.where(np.abs(b) < 1e-9, 0.0, b)


def least_violating(c0: np.ndarray, c1: np.ndarray, mu: float, r2x_opt: np.ndarray) -> np.ndarray:
    """Where no r2x is admissible: among the r2x of largest smallest cone margin min_i(a_i + b_i r2x),
    the one closest to r2x_opt, (N,).

    The margin is concave and piecewise linear in r2x: its largest value M lies at the crossing
    of two rows (or everywhere on a flat part); the r2x reaching M form the interval where every
    row a_i - M + b_i r2x >= 0, and r2x_opt is clamped to it. Closest-to-optimum keeps the choice
    continuous where rows that do not depend on r2x (a negative normal force) flatten the margin.
    """
    a, b = _cone_rows(c0, c1, mu)
    i, j = np.triu_indices(a.shape[1], 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = -(a[:, i] - a[:, j]) / (b[:, i] - b[:, j])
    cand = np.concatenate([r2x_opt[:, None], np.where(np.isfinite(cross), cross, r2x_opt[:, None])], axis=1)
    best = np.min(a[:, :, None] + b[:, :, None] * cand[:, None, :], axis=1).max(axis=1)
    lower, upper = _interval(a - best[:, None], b)
    return np.clip(r2x_opt, lower, np.maximum(lower, upper))


def admissible_interval(c0: np.ndarray, c1: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """Interval of r2x where, for forces (r1x, r1z, r2x, r2z) = c0 + c1 r2x (N, 4),
    fz >= 0 and mu fz -+ fx >= 0 hold at both contacts. Returns (lower, upper), (N,) each."""
    return _interval(*_cone_rows(c0, c1, mu))


def _interval(rows_a: np.ndarray, rows_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Interval of r where every row a + b r >= 0 holds, rows (N, m): (lower, upper), (N,) each.

    Each inequality bounds r from below (b > 0) or above (b < 0); with b = 0 it holds everywhere
    or nowhere (then lower = inf, upper = -inf).
    """
    n = rows_a.shape[0]
    lower = np.full(n, -np.inf)
    upper = np.full(n, np.inf)
    for a, b in zip(rows_a.T, rows_b.T):
        with np.errstate(divide="ignore", invalid="ignore"):
            root = -a / b
        lower = np.where(b > 0, np.maximum(lower, root), lower)
        upper = np.where(b < 0, np.minimum(upper, root), upper)
        never = (b == 0) & (a < 0)
        lower = np.where(never, np.inf, lower)
        upper = np.where(never, -np.inf, upper)
    return lower, upper


@dataclasses.dataclass(frozen=True)
class Impact:
    """Toe impact of foot 1 (eq. 5): qvel_plus (nv,), impulse (3,) = (Ix, Iz, Imy about heel_1) in N s."""

    qvel_plus: np.ndarray
    impulse: np.ndarray


def impact_map(biped: Biped, qpos: np.ndarray, qvel_minus: np.ndarray) -> Impact:
    """Velocities after foot 1 lands flat: [[D, -J1^T], [J1, 0]] [qd+, I1] = [D qd-, 0].

    qpos (nq,) and qvel_minus (nv,): the state just before the impact.
    """
    qpos = biped.check_batch("qpos", qpos, biped.nq)
    qvel_minus = biped.check_batch("qvel_minus", qvel_minus, biped.nv)[0]
    big_d = biped.mass_matrix(qpos[0])
    j1 = biped.kin.foot_jacobian(biped.kin.frames(qpos), 1)[0]
    nv = biped.nv
    kkt = np.zeros((nv + 3, nv + 3))
    kkt[:nv, :nv] = big_d
    kkt[:nv, nv:] = -j1.T
    kkt[nv:, :nv] = j1
    sol = np.linalg.solve(kkt, np.concatenate([big_d @ qvel_minus, np.zeros(3)]))
    return Impact(sol[:nv], sol[nv:])


def passive_arm_acceleration(biped: Biped, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """Accelerations of unactuated shoulders from the arm rows of eq. 1 (eq. 9):
    qdd_u = -Duu^-1 (Dul qdd_l + H_u), H_u including the shoulder springs.

    qpos (nq,), qvel (nv,), qacc (nv,) with the locomotor accelerations (its arm
    entries are ignored). Returns (n_arms,) in rad/s^2. The arm rows of the
    contact Jacobians are zero, so no ground reaction enters.
    """
    arms = biped.passive_arms
    if arms.size == 0:
        raise ValueError(f"the {biped.mode} model has no passive arms")
    qacc0 = np.array(biped.check_batch("qacc", qacc, biped.nv)[0])
    qacc0[arms] = 0.0
    rows = inverse_dynamics(biped, qpos, qvel, qacc0)[0, arms]
    big_d = biped.mass_matrix(qpos)
    return -np.linalg.solve(big_d[np.ix_(arms, arms)], rows)


def zmp_single_support(biped: Biped, qpos: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """World x of foot 1's centre of pressure (N,), m: x_heel - my / fz."""
    qpos = biped.check_batch("qpos", qpos, biped.nq)
    wrench = biped.check_batch("wrench", wrench, 3)
    heel = biped.kin.site(biped.kin.frames(qpos), "heel_1")[:, 0]
    return heel + centre_of_pressure(wrench[:, 1], wrench[:, 2])


def _relative(residual: np.ndarray, lhs: np.ndarray) -> np.ndarray:
    return np.linalg.norm(residual, axis=1) / np.maximum(np.linalg.norm(lhs, axis=1), 1e-300)
