"""The gait problem as a CasADi expression graph: the one formulation, with exact first and second derivatives.

The map x -> [C, g(x), h(x)] of docs/spec.md sections 2-4 is written once, as one CasADi ``SX``
graph, so that the solver gets the chain rule through the cubic phases (eq. 7), the double-support
loop closure, the leg swap, the toe impact (eq. 5), the Appendix A choice of r2x (clamp and
least-violation branches included), the passive-arm RK4 integration (eq. 9) and the inverse dynamics
(eq. 1) by algorithmic differentiation: exact, no finite differences. The same graph gives the step
at its samples (:meth:`Transcription.sampled`); MuJoCo judges them (:mod:`armswing_mj.robot.laws`).

The step: double support [0, Tds]: root_pitch, hip_1, knee_1, ankle_1, hip_2 (and active shoulders)
are cubic in time between the state at 0 and the state just before the impact; knee_2 and ankle_2
close the loop to toe_2, the base keeps heel_1 at x = 0; velocities and accelerations satisfy the
differentiated loop closure. The toe impact maps the velocities (eq. 5). Single support [Tds, T]:
every joint is cubic between the post-impact state and the state at T, foot 1 stays flat. The state
at 0 is the state at T with legs and arms swapped and shifted back by d.

The numbers are read from the compiled model and the problem (one source):
body offsets, joint axes, masses, CoMs and inertias from the ``MjModel``
(bodies unrotated, hinges about y, no damping or armature: the planar
Newton-Euler projection below is then MuJoCo's ``qfrc_inverse`` exactly; a
test checks it at random states), limits and sample counts from the problem.
The rows of g and h are those of :mod:`armswing_mj.optim.problem`'s table, in its order (named
blocks: :attr:`Transcription.groups`).

Inverse dynamics: for bodies b with mass m_b, CoM c_b(q) and pitch theta_b(q),

    lhs = sum_b m_b J_cb^T (J_cb qdd + Jdot_cb qd - g) + I_b j_b^T j_b qdd + k s

(J_cb = dc_b/dq, j_b = dtheta_b/dq, s the shoulder angles of a spring k),
which is D qdd + N + Q - passive of eq. 1; D = sum_b m_b J_cb^T J_cb + I_b j_b^T j_b.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from armswing_mj.optim.passive_arms import rk4_steps
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot.cubic import cubic
from armswing_mj.robot.dynamics import friction_cone_rows, zmp_rows
from armswing_mj.robot.kinematics import STRAIGHT, direction
from armswing_mj.robot.params import HEIGHT_SCALE, PERIODICITY_SCALE

#: Entries of the parameter vector p: what changes between problems of one mode and layout, so that
#: one transcription serves a whole speed or stiffness chain and every continuation stage.
PARAMETERS = ("speed", "stiffness", "clearance", "zmp_margin", "normal_force_min")


def parameter_values(problem: GaitProblem) -> np.ndarray:
    """The p vector of a problem: speed (m/s), fixed stiffness (N m/rad), clearance (m), ZMP margin (m),
    least double-support normal force (fraction of the weight)."""
    lim = problem.biped.limits
    return np.array([problem.speed, problem.layout.arms.stiffness, lim.clearance, lim.zmp_margin, lim.normal_force_min])


#: CasADi's elementary functions by the numpy names the formulas use
_SIN, _COS, _ATAN2 = ca.sin, ca.cos, ca.atan2


def _vec(items) -> ca.SX:
    return ca.vertcat(*items)


class SymbolicBiped:
    """Planar kinematics and dynamics of a biped model on CasADi ``SX`` vectors (one sample).

    Built from the :class:`armswing_mj.robot.kinematics.BipedKinematics` of the problem, which
    read the tree from the compiled model.
    """

    def __init__(self, problem: GaitProblem):
        b = problem.biped
        self.kin, self.model = b.kin, b.model
        self.nq, self.nv = b.nq, b.nv
        m = b.model
        self.bodies = [i for i in range(1, m.nbody) if m.body_mass[i] > 0]
        for i in self.bodies:
            if not np.allclose(m.body_iquat[i], [1, 0, 0, 0]):
                raise ValueError(f"symbolic dynamics expects unrotated inertia frames; body {m.body(i).name!r} is rotated")
        if np.any(m.dof_damping) or np.any(m.dof_armature) or np.any(m.dof_frictionloss):
            raise ValueError("symbolic dynamics expects no joint damping, armature or friction loss")
        self.gravity = float(-m.opt.gravity[2])
        self.arm_dofs = list(b.arm_dofs)
        self.actuated = list(b.actuated)
        self.gear = m.actuator_gear[:, 0].copy()
        self.compile()

    # ---- kinematics -------------------------------------------------------------------------------------
    def frames(self, q: ca.SX) -> tuple[list, list, list, list]:
        """Body origins (x, z) and pitch cos/sin of configuration q (nq,): lists over bodies."""
        kin = self.kin
        angle, cos, sin, pos = [0.0], [1.0], [0.0], [(0.0, 0.0)]
        for body in range(1, kin.nbody):
            row = kin.pitch_jacobian[body]
            a = sum(float(row[i]) * q[i] for i in np.flatnonzero(row)) if np.any(row) else 0.0
            angle.append(a)
            cos.append(_COS(a) if np.any(row) else 1.0)
            sin.append(_SIN(a) if np.any(row) else 0.0)
            p = kin.parent[body]
            ox, oz = kin.offset[body]
            x = pos[p][0] + cos[p] * ox + sin[p] * oz
            z = pos[p][1] + cos[p] * oz - sin[p] * ox
            for jt in kin.joints[body]:
                if not jt.hinge:
                    ax, az = jt.axis
                    x = x + q[jt.qposadr] * (cos[p] * ax + sin[p] * az)
                    z = z + q[jt.qposadr] * (cos[p] * az - sin[p] * ax)
            pos.append((x, z))
        return pos, angle, cos, sin

    @staticmethod
    def point(frames, body: int, offset) -> ca.SX:
        pos, _, cos, sin = frames
        ox, oz = float(offset[0]), float(offset[1])
        return _vec([pos[body][0] + cos[body] * ox + sin[body] * oz, pos[body][1] + cos[body] * oz - sin[body] * ox])

    def site(self, frames, name: str) -> ca.SX:
        c = self.kin.sites[name]
        return self.point(frames, c.body, c.offset)

    def pitch_row(self, body: int) -> np.ndarray:
        return self.kin.pitch_jacobian[body]

    # ---- functions of one sample, differentiated with respect to their own symbols ------------------------
    def compile(self) -> None:
        """Build the per-sample functions (site positions, Jacobians and Jdot qd; eq. 1; D)."""
        nv = self.nv
        q, qd, qdd, k = ca.SX.sym("q", nv), ca.SX.sym("qd", nv), ca.SX.sym("qdd", nv), ca.SX.sym("k")
        frames = self.frames(q)
        self.site_fn, self.site_jac_fn, self.site_bias_fn = {}, {}, {}
        for name in self.kin.sites:
            p = self.site(frames, name)
            jac = ca.jacobian(p, q)
            self.site_fn[name] = ca.Function(f"site_{name}", [q], [p])
            self.site_jac_fn[name] = ca.Function(f"jac_{name}", [q], [jac])
            self.site_bias_fn[name] = ca.Function(f"bias_{name}", [q, qd], [ca.jtimes(jac @ qd, q, qd)])
        m = self.model
        lhs = ca.SX.zeros(nv)
        big_d = ca.SX.zeros(nv, nv)
        grav = ca.DM([0.0, self.gravity])
        for body in self.bodies:
            c = self.point(frames, body, m.body_ipos[body][[0, 2]])
            jac = ca.jacobian(c, q)
            acc = jac @ qdd + ca.jtimes(jac @ qd, q, qd)
            j = ca.DM(self.pitch_row(body)).T
            mass, inertia = float(m.body_mass[body]), float(m.body_inertia[body][1])
            lhs += mass * (jac.T @ (acc + grav)) + inertia * (j.T @ (j @ qdd))
            big_d += mass * (jac.T @ jac) + inertia * (j.T @ j)
        for dof in self.arm_dofs:
            lhs[dof] += k * q[dof]
        self.lhs_fn = ca.Function("inverse_dynamics", [q, qd, qdd, k], [lhs])
        self.mass_fn = ca.Function("mass_matrix", [q], [big_d])
        tibia = self.kin.parent[self.kin.foot[2]]
        femur = self.kin.parent[tibia]
        self.knee_2_fn = ca.Function("knee_2", [q], [_vec(frames[0][tibia]), frames[1][femur]])
        self.foot_1_row = ca.DM(self.pitch_row(self.kin.foot[1])).T
        if self.arm_dofs:
            sh = self.point(frames, self.model.body("arm_1").id, (0.0, 0.0))
            jac = ca.jacobian(sh, q)
            self.shoulder_acc_fn = ca.Function("shoulder_acc", [q, qd, qdd], [jac @ qdd + ca.jtimes(jac @ qd, q, qd)])


def _wrap(angle):
    return angle - 2 * math.pi * ca.floor((angle + math.pi) / (2 * math.pi))


def _interval(rows_a: list, rows_b: list):
    """(lower, upper) of r where every a + b r >= 0; lower = inf when a row
    with b = 0 fails."""
    lower, upper = -ca.inf, ca.inf
    never = 0
    for a, bb in zip(rows_a, rows_b):
        root = -a / ca.if_else(bb == 0, 1.0, bb)
        lower = ca.if_else(bb > 0, ca.fmax(lower, root), lower)
        upper = ca.if_else(bb < 0, ca.fmin(upper, root), upper)
        never = ca.logic_or(never, ca.logic_and(bb == 0, a < 0))
    return ca.if_else(never, ca.inf, lower), ca.if_else(never, -ca.inf, upper)


def _simpson(values: list, h) -> ca.SX:
    """Composite Simpson's rule of an odd number of samples spaced h apart."""
    n = len(values)
    w = [1.0] + [4.0 if i % 2 else 2.0 for i in range(1, n - 1)] + [1.0]
    return h / 3 * sum(wi * v for wi, v in zip(w, values))


@dataclasses.dataclass(frozen=True)
class Transcription:
    """CasADi functions of one problem: ``f(x) -> [C / c_scale; g; h]``, its Jacobian and the
    Hessian of the Lagrangian; ``n_ineq`` rows of g, ``n_eq`` rows of h.

    ``split`` holds the free r2x of each double-support sample (N) of a transcription with a free
    split (empty otherwise): the expressions are then functions of ``vertcat(x, split)``
    (:attr:`variables`). ``appendix_a`` is Appendix A's r2x at each sample, a function of x and p
    (the one the rows use when the split is not free; a start for a free split).

    ``pairs`` names the two-sided limits among the rows of g (torque, joint rate, joint range): each
    (offset, widths) holds rows a = g[offset:offset + k] and b = g[offset + k:offset + 2k], k = widths.size,
    with a + b = widths, constants of the family (a two-sided limit lo <= e <= hi written as e - lo >= 0
    and hi - e >= 0, scaled). :meth:`ranged` writes each pair as one row 0 <= a <= width."""

    x: ca.SX
    p: ca.SX
    criterion: ca.SX
    inequalities: ca.SX
    equalities: ca.SX
    split: ca.SX
    appendix_a: ca.SX
    pairs: tuple[tuple[int, np.ndarray], ...] = ()
    groups: tuple[tuple[str, slice], ...] = ()
    samples: dict = dataclasses.field(default_factory=dict)

    @property
    def variables(self) -> ca.SX:
        """x, then the free split's r2x (N), if any."""
        return ca.vertcat(self.x, self.split)

    @property
    def n_ineq(self) -> int:
        return int(self.inequalities.numel())

    @property
    def n_eq(self) -> int:
        return int(self.equalities.numel())

    def ranged(self) -> tuple[ca.SX, np.ndarray]:
        """(rows (r,), upper (r,)): the inequalities with each pair of :attr:`pairs` as its first half
        a, 0 <= a <= width, and the unpaired rows 0 <= g < inf; the same feasible set with r = m - the
        pairs' rows (an interior-point method's KKT system then has one slack per limit, not two)."""
        keep, upper = np.ones(self.n_ineq, bool), np.full(self.n_ineq, np.inf)
        for offset, widths in self.pairs:
            k = widths.size
            keep[offset + k:offset + 2 * k] = False
            upper[offset:offset + k] = widths
        rows = np.flatnonzero(keep)
        return self.inequalities[rows.tolist()], upper[rows]

    def function(self) -> ca.Function:
        """(x (n,), p (len(PARAMETERS),)) -> (criterion, g (m,), h (q,))."""
        return ca.Function("gait", [self.x, self.p], [self.criterion, self.inequalities, self.equalities],
                           ["x", "p"], ["criterion", "g", "h"])

    def sampled(self) -> ca.Function:
        """(x, p) -> the step at its samples, N = n_ds + n_ss: qpos (N, nq), qvel, qacc (N, nv), tau (N, nu) N m,
        grf (N, 6) (the gait file's columns), impulse (3,) N s, reach (m), step_length (m), step_time,
        ds_time (s), stiffness (N m/rad), arm_periodicity (eq. 10 residual, empty but for passive arms)."""
        names = list(self.samples)
        return ca.Function("gait_samples", [self.x, self.p], [self.samples[n] for n in names], ["x", "p"], names)

    def jacobian(self) -> ca.Function:
        """(x, p) -> (dC/dx (1, n), dg/dx (m, n), dh/dx (q, n)), dense."""
        return ca.Function("gait_jac", [self.x, self.p], [ca.densify(ca.jacobian(e, self.x)) for e in
                                                          (self.criterion, self.inequalities, self.equalities)],
                           ["x", "p"], ["dcriterion", "dg", "dh"])


class ProblemTranscriber:
    """Builds the :class:`Transcription` of a :class:`GaitProblem` (same rows, same order).

    With ``free_split``, the horizontal force r2x of each double-support sample is a variable
    instead of Appendix A's choice (the r2x of least torque norm inside the friction cones, a clamp:
    C has kinks where the clamp switches, which second-order methods cross slowly). The rows that
    bound it (both feet's friction cones and normal-force floor, the torque limits) are rows of the
    problem already, and Simpson's weights are positive, so at an optimum the free r2x is Appendix
    A's wherever the floor and the torque limits leave it free: the MuJoCo verdict, which uses
    Appendix A's choice, confirms it (:func:`armswing_mj.optim.solver.solve`)."""

    def __init__(self, problem: GaitProblem, *, free_split: bool = False):
        self.problem = problem
        self.free_split = free_split
        self.sym = SymbolicBiped(problem)
        b = problem.biped
        kin = b.kin
        self.kin = kin
        self.free = list(problem.free)
        self.ds_interp = list(problem.ds_interp)
        self.ss_interp = list(problem.ss_interp)
        self.arms = list(problem.arms)
        self.pendulum = b.arm if self.arms else None
        self.base = list(b.base)
        lay = problem.layout
        self.layout = lay
        self.shank = kin.offset[kin.foot[2]]
        self.sole_length = b.sole_length
        self.perm = [int(i) for i in b.joint_swap]

    # ---- configurations ---------------------------------------------------------------------------------
    def _place_on_heel_1(self, q: list) -> list:
        """root_x, root_z so that heel_1 is at (0, 0); q a list of SX scalars (root entries 0)."""
        q = list(q)
        q[self.kin.root_x] = 0.0
        q[self.kin.root_z] = 0.0
        heel = self.sym.site_fn["heel_1"](_vec(q))
        q[self.kin.root_x] = -heel[0]
        q[self.kin.root_z] = -heel[1]
        return q

    def _place_single_support(self, q: list) -> list:
        q = list(q)
        q[self.kin.root_pitch] = 0.0
        row = self.sym.pitch_row(self.kin.foot[1])
        q[self.kin.root_pitch] = -sum(float(row[i]) * q[i] for i in np.flatnonzero(row))
        return self._place_on_heel_1(q)

    def _close_leg_2(self, q: list, site: str, target_x) -> tuple[list, ca.SX]:
        """knee_2, ankle_2 putting ``site`` at (target_x, 0): the two-link branch nearer flat."""
        kin, sym = self.kin, self.sym
        knee, femur_angle = sym.knee_2_fn(_vec(q))
        u = (target_x - knee[0], -knee[1])
        a = float(np.linalg.norm(self.shank))
        sole = kin.sites[site].offset
        bl = float(np.linalg.norm(sole))
        r = ca.sqrt(u[0] ** 2 + u[1] ** 2)
        cos_delta = ca.fmin(ca.fmax((a * a + r * r - bl * bl) / (2 * a * ca.fmax(r, 1e-12)), -STRAIGHT), STRAIGHT)
        dir_u = _ATAN2(-u[1], u[0])
        branches = []
        for elbow in (1.0, -1.0):
            phi1 = dir_u + elbow * ca.acos(cos_delta)
            w = (u[0] - a * _COS(phi1), u[1] + a * _SIN(phi1))
            phi2 = _ATAN2(-w[1], w[0])
            shank_angle = phi1 - float(direction(self.shank))
            foot_angle = _wrap(phi2 - float(direction(sole)))
            branches.append((shank_angle, foot_angle))
        margin = ca.fmin((a + bl) - r, r - abs(a - bl))
        take = ca.fabs(branches[1][1]) < ca.fabs(branches[0][1])
        shank_angle = ca.if_else(take, branches[1][0], branches[0][0])
        foot_angle = ca.if_else(take, branches[1][1], branches[0][1])
        q = list(q)
        q[kin.knee_2] = shank_angle - femur_angle
        q[kin.ankle_2] = foot_angle - shank_angle
        return q, margin

    def _rows(self, q: ca.SX, *, flat: bool, site_2: str | None) -> ca.SX:
        """Velocity constraint rows A (m, nv) of a contact situation: heel_1 fixed (2), foot 1 not rotating
        (1, if ``flat``), ``site_2`` of foot 2 fixed (2, if given)."""
        rows = [self.sym.site_jac_fn["heel_1"](q)]
        if flat:
            rows.append(self.sym.foot_1_row)
        if site_2 is not None:
            rows.append(self.sym.site_jac_fn[site_2](q))
        return ca.vertcat(*rows)

    def _bias(self, q: ca.SX, qd: ca.SX, *, flat: bool, site_2: str | None) -> ca.SX:
        """Adot qd of :meth:`_rows`."""
        rows = [self.sym.site_bias_fn["heel_1"](q, qd)]
        if flat:
            rows.append(ca.SX.zeros(1))
        if site_2 is not None:
            rows.append(self.sym.site_bias_fn[site_2](q, qd))
        return ca.vertcat(*rows)

    def _complete(self, rows: ca.SX, values: list, dependent: list, rhs=None) -> list:
        """Solve rows @ v = rhs for the dependent entries, the others from ``values``."""
        independent = [i for i in range(self.sym.nv) if i not in dependent]
        v_ind = _vec([values[i] for i in independent])
        b = -(rows[:, independent] @ v_ind)
        if rhs is not None:
            b = b + rhs
        sol = ca.solve(rows[:, dependent], b)
        out = list(values)
        for k, i in enumerate(dependent):
            out[i] = sol[k]
        return out

    def _dependent(self, *, flat: bool, site_2: str | None) -> list:
        return [int(i) for i in self.kin.dependent_dofs(flat_foot_1=flat, site_2=site_2)]

    def _velocities(self, q: list, v: list, *, flat: bool, site_2: str | None) -> list:
        return self._complete(self._rows(_vec(q), flat=flat, site_2=site_2), v, self._dependent(flat=flat, site_2=site_2))

    def _accelerations(self, q: list, v: list, a: list, *, flat: bool, site_2: str | None) -> list:
        qs, vs = _vec(q), _vec(v)
        rows = self._rows(qs, flat=flat, site_2=site_2)
        bias = self._bias(qs, vs, flat=flat, site_2=site_2)
        return self._complete(rows, a, self._dependent(flat=flat, site_2=site_2), rhs=-bias)

    # ---- one step ---------------------------------------------------------------------------------------
    def _boundary(self, x, group_q, group_v, site_2, target_x, flat):
        lay = self.layout
        q = [0.0] * self.sym.nq
        for k, i in enumerate(self.free):
            q[i] = x[lay.slice(group_q)][k]
        q = self._place_single_support(q)
        q, margin = self._close_leg_2(q, site_2, target_x)
        v = [0.0] * self.sym.nv
        vv = x[lay.slice(group_v)]
        for k, i in enumerate(self.free if flat else self.ds_interp):
            v[i] = vv[k]
        v = self._velocities(q, v, flat=flat, site_2=site_2)
        return q, v, margin

    def _phase_point(self, s, h, start, end, idx, *, double, toe_2_x=None):
        """qpos, qvel, qacc (lists) at phase fraction s; loop margin (DS) or None."""
        nq = self.sym.nq
        p0 = _vec([start[0][i] for i in idx])
        v0 = _vec([start[1][i] for i in idx])
        p1 = _vec([end[0][i] for i in idx])
        v1 = _vec([end[1][i] for i in idx])
        p, v, a = cubic(s, h, p0, v0, p1, v1)
        q, qd, qdd = [0.0] * nq, [0.0] * nq, [0.0] * nq
        for k, i in enumerate(idx):
            q[i], qd[i], qdd[i] = p[k], v[k], a[k]
        margin = None
        if double:
            q = self._place_on_heel_1(q)
            q, margin = self._close_leg_2(q, "toe_2", toe_2_x)
            flat, site_2 = False, "toe_2"
        else:
            q = self._place_single_support(q)
            flat, site_2 = True, None
        qd = self._velocities(q, qd, flat=flat, site_2=site_2)
        qdd = self._accelerations(q, qd, qdd, flat=flat, site_2=site_2)
        return q, qd, qdd, margin

    def _arm_inputs(self, q, qd, qdd):
        """Torso pitch, its acceleration and the shoulder acceleration (a_x, a_z) of one sample."""
        acc = self.sym.shoulder_acc_fn(_vec(q), _vec(qd), _vec(qdd))
        pitch = self.kin.root_pitch
        return q[pitch], qdd[pitch], acc

    def _arm_acceleration(self, s, pitch, pitch_acc, shoulder_acc, k):
        pend = self.pendulum
        phi = pitch + s
        phi_dd = (-pend.mass * pend.com * ((pend.gravity + shoulder_acc[1]) * _SIN(phi) - shoulder_acc[0] * _COS(phi))
                  - k * s) / pend.inertia
        return phi_dd - pitch_acc

    def _swing_arms(self, points, s0, sd0, h, k):
        """RK4 of both arms over a phase sampled at steps and midpoints (points: list of (q, qd, qdd));
        fills the arm entries at the step points; returns the step points."""
        inputs = [self._arm_inputs(*p) for p in points]
        steps = (len(points) - 1) // 2

        def f(j, qq):
            pitch, pitch_acc, acc = inputs[j]
            return self._arm_acceleration(qq, pitch, pitch_acc, acc, k)

        runs = [rk4_steps(f, h, s0[arm], sd0[arm], steps) for arm in range(2)]
        arm_s, arm_sd = [r[0] for r in runs], [r[1] for r in runs]
        out = []
        for n in range(steps + 1):
            q, qd, qdd = (list(a) for a in points[2 * n])
            pitch, pitch_acc, acc = inputs[2 * n]
            for arm, dof in enumerate(self.arms):
                q[dof], qd[dof] = arm_s[arm][n], arm_sd[arm][n]
            for arm, dof in enumerate(self.arms):
                qdd[dof] = self._arm_acceleration(q[dof], pitch, pitch_acc, acc, k)
            out.append((q, qd, qdd))
        return out

    def _impact(self, q, v_minus):
        nv = self.sym.nv
        qs = _vec(q)
        big_d = self.sym.mass_fn(qs)
        j1 = ca.vertcat(self.sym.site_jac_fn["heel_1"](qs), self.sym.foot_1_row)
        kkt = ca.blockcat([[big_d, -j1.T], [j1, ca.SX.zeros(3, 3)]])
        sol = ca.solve(kkt, ca.vertcat(big_d @ _vec(v_minus), ca.SX.zeros(3)))
        return [sol[i] for i in range(nv)], sol[nv:]

    def step(self, x: ca.SX):
        """The sampled step: lists of (q, qd, qdd) for DS and SS samples, impact, reach margins, times."""
        lay, problem, kin = self.layout, self.problem, self.kin
        d = x[lay.slice("step_length")][0]
        ratio = x[lay.slice("ds_ratio")][0]
        k = x[lay.slice("stiffness")][0] if lay.arms.free else self.params["stiffness"]
        step_time = d / self.params["speed"]
        ds_time = ratio * step_time
        toe_2_x = -(d - self.sole_length)
        q_end, v_end, m_end = self._boundary(x, "q_end", "v_end", "heel_2", d, flat=True)
        q_ds, v_minus, m_ds = self._boundary(x, "q_ds", "v_ds", "toe_2", toe_2_x, flat=False)
        q_0 = [q_end[p] for p in self.perm]
        v_0 = [v_end[p] for p in self.perm]
        q_0[kin.root_x] = q_0[kin.root_x] - d
        passive = len(self.arms) > 0
        sub = problem.arm_substeps
        n_ds, n_ss = problem.n_ds, problem.n_ss
        n_eval_ds = (n_ds - 1) * 2 * sub + 1 if passive else n_ds
        ds, margins = [], []
        for i in range(n_eval_ds):
            q, qd, qdd, margin = self._phase_point(i / (n_eval_ds - 1), ds_time, (q_0, v_0), (q_ds, v_minus),
                                                   self.ds_interp, double=True, toe_2_x=toe_2_x)
            ds.append((q, qd, qdd))
            margins.append(margin)
        m_loop = margins[::2 * sub] if passive else margins
        periodicity = []
        q_ds, v_minus = list(q_ds), list(v_minus)
        if passive:
            arm_0 = x[lay.slice("arm_0")]
            ds = self._swing_arms(ds, [arm_0[0], arm_0[1]], [arm_0[2], arm_0[3]],
                                  ds_time / ((n_ds - 1) * sub), k)
            for dof in self.arms:
                q_ds[dof], v_minus[dof] = ds[-1][0][dof], ds[-1][1][dof]
            ds = ds[::sub]
        v_plus, impulse = self._impact(q_ds, v_minus)
        n_eval_ss = (n_ss - 1) * 2 * sub + 1 if passive else n_ss
        ss = []
        for i in range(n_eval_ss):
            q, qd, qdd, _ = self._phase_point(i / (n_eval_ss - 1), step_time - ds_time, (q_ds, v_plus),
                                              (q_end, v_end), self.ss_interp, double=False)
            ss.append((q, qd, qdd))
        if passive:
            ss = self._swing_arms(ss, [q_ds[a] for a in self.arms], [v_plus[a] for a in self.arms],
                                  (step_time - ds_time) / ((n_ss - 1) * sub), k)
            ss = ss[::sub]
            s_end = [ss[-1][0][a] for a in self.arms]
            sd_end = [ss[-1][1][a] for a in self.arms]
            arm_0 = x[lay.slice("arm_0")]
            periodicity = [s_end[1] - arm_0[0], s_end[0] - arm_0[1], sd_end[1] - arm_0[2], sd_end[0] - arm_0[3]]
        reach = [m_end, m_ds] + m_loop
        return {"ds": ds, "ss": ss, "v_plus": v_plus, "impulse": impulse, "reach": reach, "d": d,
                "step_time": step_time, "ds_time": ds_time, "k": k, "periodicity": periodicity}

    # ---- dynamics splits --------------------------------------------------------------------------------
    def _split_ss(self, q, lhs):
        qs = _vec(q)
        jac = ca.vertcat(self.sym.site_jac_fn["heel_1"](qs), self.sym.foot_1_row)
        wrench = ca.solve(jac[:, self.base].T, lhs[self.base])
        rest = lhs - jac.T @ wrench
        tau = _vec([rest[dof] / self.sym.gear[a] for a, dof in enumerate(self.sym.actuated)])
        return tau, wrench

    def _split_ds(self, q, lhs, mu):
        qs = _vec(q)
        jh = self.sym.site_jac_fn["heel_1"](qs)
        jt = self.sym.site_jac_fn["toe_2"](qs)
        base = self.base
        g = ca.horzcat(jh[0, base].T, jh[1, base].T, jt[1, base].T)
        sol = ca.solve(g, ca.horzcat(lhs[base], -jt[0, base].T))  # (3, 2)
        contact0 = jh[0, :].T * sol[0, 0] + jh[1, :].T * sol[1, 0] + jt[1, :].T * sol[2, 0]
        contact1 = jh[0, :].T * sol[0, 1] + jh[1, :].T * sol[1, 1] + jt[1, :].T * sol[2, 1] + jt[0, :].T
        act, gear = self.sym.actuated, self.sym.gear
        f1 = _vec([(lhs[dof] - contact0[dof]) / gear[a] for a, dof in enumerate(act)])
        f2 = _vec([-contact1[dof] / gear[a] for a, dof in enumerate(act)])
        r2x_opt = -ca.dot(f1, f2) / ca.dot(f2, f2)
        c0 = [sol[0, 0], sol[1, 0], 0.0, sol[2, 0]]
        c1 = [sol[0, 1], sol[1, 1], 1.0, sol[2, 1]]
        rows_a, rows_b = [], []
        for fx, fz in ((0, 1), (2, 3)):
            rows_a += friction_cone_rows(c0[fx], c0[fz], mu)
            rows_b += friction_cone_rows(c1[fx], c1[fz], mu)
        rows_b = [ca.if_else(ca.fabs(bb) < 1e-9, 0.0, bb) if isinstance(bb, ca.SX) else (0.0 if abs(bb) < 1e-9 else bb)
                  for bb in rows_b]
        lower, upper = _interval(rows_a, rows_b)
        feasible = lower <= upper
        clamped = ca.fmin(ca.fmax(r2x_opt, lower), ca.fmax(lower, upper))
        # no admissible r2x: the one closest to r2x_opt among those of largest smallest cone margin
        # (Appendix A): the largest margin over r2x_opt and the pairwise crossings
        cands = [r2x_opt]
        for i in range(6):
            for j in range(i + 1, 6):
                den = rows_b[i] - rows_b[j]
                ok = den != 0
                cands.append(ca.if_else(ok, -(rows_a[i] - rows_a[j]) / ca.if_else(ok, den, 1.0), r2x_opt))
        best_margin = None
        for c in cands:
            margin = rows_a[0] + rows_b[0] * c
            for a, bb in zip(rows_a[1:], rows_b[1:]):
                margin = ca.fmin(margin, a + bb * c)
            best_margin = margin if best_margin is None else ca.fmax(best_margin, margin)
        low_m, up_m = _interval([a - best_margin for a in rows_a], rows_b)
        best = ca.fmin(ca.fmax(r2x_opt, low_m), ca.fmax(low_m, up_m))
        r2x = ca.if_else(feasible, clamped, best)
        self._appendix_a.append(r2x)
        if self.free_split:
            r2x = self._free_r2x[len(self._appendix_a) - 1]
        forces = [c0[i] + c1[i] * r2x for i in range(4)]
        tau = f1 + f2 * r2x
        return tau, forces[:2], forces[2:]

    # ---- the problem ------------------------------------------------------------------------------------
    def transcribe(self) -> Transcription:
        problem, b = self.problem, self.problem.biped
        lim = b.limits
        x = ca.SX.sym("x", self.layout.size)
        p = ca.SX.sym("p", len(PARAMETERS))
        self.params = {name: p[i] for i, name in enumerate(PARAMETERS)}
        st = self.step(x)
        k = st["k"]
        ds, ss = st["ds"], st["ss"]
        self._free_r2x = ca.SX.sym("r2x", len(ds)) if self.free_split else ca.SX(0, 1)
        self._appendix_a = []
        mu, w, lp = lim.mu, problem.weight, self.sole_length
        ds_split = [self._split_ds(q, self.sym.lhs_fn(_vec(q), _vec(qd), _vec(qdd), k), mu) for q, qd, qdd in ds]
        ss_split = [self._split_ss(q, self.sym.lhs_fn(_vec(q), _vec(qd), _vec(qdd), k)) for q, qd, qdd in ss]
        tau = [t for t, _, _ in ds_split] + [t for t, _ in ss_split]
        power = [ca.sumsqr(t) for t in tau]
        n_ds = len(ds)
        h_ds = st["ds_time"] / (n_ds - 1)
        h_ss = (st["step_time"] - st["ds_time"]) / (len(ss) - 1)
        criterion = (_simpson(power[:n_ds], h_ds) + _simpson(power[n_ds:], h_ss)) / st["d"]

        groups = [_vec(st["reach"]) / HEIGHT_SCALE]
        names = ["reach"]

        def cone(fx: list, fz: list, fz_min=0.0):
            return ca.vertcat(*friction_cone_rows(_vec(fx), _vec(fz), mu, fz_min)) / w

        fz_min = self.params["normal_force_min"] * w
        groups.append(ca.vertcat(cone([r1[0] for _, r1, _ in ds_split], [r1[1] for _, r1, _ in ds_split], fz_min),
                                 cone([r2[0] for _, _, r2 in ds_split], [r2[1] for _, _, r2 in ds_split], fz_min)))
        groups.append(cone([wr[0] for _, wr in ss_split], [wr[1] for _, wr in ss_split]))
        names += ["friction_ds", "friction_ss"]
        def zmp_inside(fz: list, my: list):
            return ca.vertcat(*zmp_rows(_vec(fz), _vec(my), lp, self.params["zmp_margin"]))

        groups.append(zmp_inside([wr[1] for _, wr in ss_split], [wr[2] for _, wr in ss_split]) / (w * lp))
        names.append("zmp_ss")
        imp = st["impulse"]
        mom = w * st["step_time"]
        groups.append(ca.vertcat(cone([imp[0]], [imp[1]]) * w / mom, zmp_inside([imp[1]], [imp[2]]) / (mom * lp)))
        names.append("impulse")
        q_imp = _vec(ss[0][0])
        v_plus = _vec(st["v_plus"])
        groups.append(_vec([(self.sym.site_jac_fn[s](q_imp) @ v_plus)[1] for s in ("heel_2", "toe_2")]))
        names.append("takeoff")
        z = {s: [] for s in ("heel_2", "toe_2", "toe_1")}
        for q, _, _ in ds + ss:
            for s, heights in z.items():
                heights.append(self.sym.site_fn[s](_vec(q))[1])
        n_ss = len(ss)
        s_ss = [i / (n_ss - 1) for i in range(n_ss)]
        clear = [self.params["clearance"] * 4 * s * (1 - s) for s in s_ss]
        groups.append(_vec([z["heel_2"][n_ds + i] - clear[i] for i in range(n_ss - 1)]
                           + [z["toe_2"][n_ds + i] - clear[i] for i in range(1, n_ss)]
                           + z["toe_1"][:n_ds - 1] + z["heel_2"][1:n_ds]) / HEIGHT_SCALE)
        names.append("clearance")
        pairs = []

        def paired(name: str, rows: ca.SX, widths) -> None:
            pairs.append((sum(int(gr.numel()) for gr in groups), np.asarray(widths, float)))
            groups.append(rows)
            names.append(name)

        tmax = b.torque_max
        samples = ds + ss
        paired("torque", _vec([tmax[a] - t[a] for t in tau for a in range(len(tmax))]
                    + [tmax[a] + t[a] for t in tau for a in range(len(tmax))]) / float(tmax.max()),
               np.tile(2 * tmax / float(tmax.max()), len(tau)))
        vmax = lim.joint_speed_max
        paired("speed", _vec([vmax - qd[j] for _, qd, _ in samples for j in problem.speed_joints]
                    + [vmax + qd[j] for _, qd, _ in samples for j in problem.speed_joints]) / vmax,
               np.full(len(samples) * len(problem.speed_joints), 2.0))
        paired("range", _vec([q[j] - lo for q, _, _ in samples for j, lo in zip(problem.range_joints, problem.range_lower)]
                    + [hi - q[j] for q, _, _ in samples for j, hi in zip(problem.range_joints, problem.range_upper)]),
               np.tile(problem.range_upper - problem.range_lower, len(samples)))
        scale = PERIODICITY_SCALE
        eq = _vec([scale[i] * p for i, p in enumerate(st["periodicity"])]) if st["periodicity"] else ca.SX(0, 1)
        slices, start = [], 0
        for name, rows in zip(names, groups):
            slices.append((name, slice(start, start + int(rows.numel()))))
            start += int(rows.numel())
        grf = [ca.vertcat(r1[0], r1[1], 0.0, r2[0], r2[1], 0.0) for _, r1, r2 in ds_split] \
            + [ca.vertcat(wr[0], wr[1], wr[2], 0.0, 0.0, 0.0) for _, wr in ss_split]
        sampled = {"qpos": ca.horzcat(*[_vec(q) for q, _, _ in samples]).T,
                   "qvel": ca.horzcat(*[_vec(qd) for _, qd, _ in samples]).T,
                   "qacc": ca.horzcat(*[_vec(qdd) for _, _, qdd in samples]).T,
                   "tau": ca.horzcat(*tau).T, "grf": ca.horzcat(*grf).T, "impulse": imp,
                   "reach": _vec(st["reach"]), "step_length": st["d"], "step_time": st["step_time"],
                   "ds_time": st["ds_time"], "stiffness": k,
                   "arm_periodicity": _vec(st["periodicity"]) if st["periodicity"] else ca.SX(0, 1)}
        return Transcription(x=x, p=p, criterion=criterion, inequalities=ca.vertcat(*groups), equalities=eq,
                             split=self._free_r2x, appendix_a=ca.vertcat(*self._appendix_a), pairs=tuple(pairs),
                             groups=tuple(slices), samples=sampled)


def transcribe(problem: GaitProblem, *, free_split: bool = False) -> Transcription:
    """The :class:`Transcription` of a problem; with ``free_split``, r2x of each double-support sample
    a variable (:class:`ProblemTranscriber`)."""
    return ProblemTranscriber(problem, free_split=free_split).transcribe()
