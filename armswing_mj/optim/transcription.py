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
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, cast

import casadi as ca
import numpy as np

from armswing_mj.optim.passive_arms import rk4_steps
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.cubic import cubic
from armswing_mj.robot.dynamics import friction_cone_rows, zmp_rows
from armswing_mj.robot.kinematics import STRAIGHT, direction
from armswing_mj.robot.params import HEIGHT_SCALE, PERIODICITY_SCALE

if TYPE_CHECKING:
    from armswing_mj.robot.physics import ArmPendulum

#: Entries of the parameter vector p: what changes between problems of one mode and layout, so that
#: one transcription serves a whole speed or stiffness chain and every continuation stage.
PARAMETERS = ("speed", "stiffness", "clearance", "zmp_margin", "normal_force_min")


def parameter_values(problem: GaitProblem) -> np.ndarray:
    """The p vector of a problem: speed (m/s), fixed stiffness (N m/rad), clearance (m), ZMP margin (m),
    least double-support normal force (fraction of the weight)."""
    lim = problem.biped.limits
    return np.array(
        [
            problem.speed,
            cast(ArmConfig, problem.layout.arms).stiffness,
            lim.clearance,
            lim.zmp_margin,
            lim.normal_force_min,
        ]
    )


#: CasADi's elementary functions by the numpy names the formulas use
_SIN, _COS, _ATAN2 = ca.sin, ca.cos, ca.atan2


def _vec(items: Iterable[Any]) -> ca.SX:
    return cast(ca.SX, ca.vertcat(*items))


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
                raise ValueError(
                    f"symbolic dynamics expects unrotated inertia frames; body {m.body(i).name!r} is rotated"
                )
        if np.any(m.dof_damping) or np.any(m.dof_armature) or np.any(m.dof_frictionloss):
            raise ValueError("symbolic dynamics expects no joint damping, armature or friction loss")
        self.gravity = float(-m.opt.gravity[2])
        self.arm_dofs = list(b.arm_dofs)
        self.actuated = list(b.actuated)
        self.gear = m.actuator_gear[:, 0].copy()
        self.compile()

    # ---- kinematics -------------------------------------------------------------------------------------
    def frames(self, q: ca.SX) -> tuple[list[Any], list[Any], list[Any], list[Any]]:
        """Body origins (x, z) and pitch cos/sin of configuration q (nq,): lists over bodies."""
        kin = self.kin
        angle, cos, sin, pos = [0.0], [1.0], [0.0], [(0.0, 0.0)]
        for body in range(1, kin.nbody):
            row = kin.pitch_jacobian[body]
            a = sum(float(row[i]) * q[i] for i in np.flatnonzero(row)) if np.any(row) else 0.0  # type: ignore[index, misc]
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
    def point(
        frames: tuple[list[Any], list[Any], list[Any], list[Any]], body: int, offset: np.ndarray | tuple[float, float]
    ) -> ca.SX:
        pos, _, cos, sin = frames
        ox, oz = float(offset[0]), float(offset[1])
        return _vec([pos[body][0] + cos[body] * ox + sin[body] * oz, pos[body][1] + cos[body] * oz - sin[body] * ox])

    def site(self, frames: tuple[list[Any], list[Any], list[Any], list[Any]], name: str) -> ca.SX:
        c = self.kin.sites[name]
        return self.point(frames, c.body, c.offset)

    def pitch_row(self, body: int) -> np.ndarray:
        return cast(np.ndarray, self.kin.pitch_jacobian[body])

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


def _wrap(angle: ca.SX) -> ca.SX:
    return angle - 2 * math.pi * ca.floor((angle + math.pi) / (2 * math.pi))


def _interval(rows_a: list[Any], rows_b: list[Any]) -> tuple[Any, Any]:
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


def _simpson_weights(n: int) -> np.ndarray:
    """Composite Simpson's rule's weights of n (odd) samples spaced 1 apart."""
    return cast(np.ndarray, np.array([1.0] + [4.0 if i % 2 else 2.0 for i in range(1, n - 1)] + [1.0]) / 3)


def _entries(v: ca.SX) -> list[ca.SX]:
    """The entries of an SX vector, as the list the per-sample methods take."""
    return [v[i] for i in range(v.numel())]


@dataclasses.dataclass(frozen=True)
class Transcription:
    """CasADi expressions of one problem, in the symbols ``x`` (n,) and ``p`` (len(PARAMETERS),): the
    criterion C, the inequality rows g (feasible where >= 0, named blocks :attr:`groups`), the
    equalities h, and the step at its samples (:attr:`samples`, :meth:`sampled`).

    The expressions are ``MX`` graphs of the per-sample ``SX`` functions of
    :meth:`ProblemTranscriber._functions`, each mapped over its samples: :meth:`function`,
    :meth:`sampled` and :meth:`jacobian` expand them into one ``SX`` graph for CasADi's virtual machine,
    and the per-sample structure is what a C code generator keeps small.

    ``split`` holds the free r2x of each double-support sample (N) of a transcription with a free
    split (empty otherwise): the expressions are then functions of ``vertcat(x, split)``
    (:attr:`variables`). ``appendix_a`` is Appendix A's r2x at each sample, a function of x and p
    (the one the rows use when the split is not free; a start for a free split).

    ``pairs`` names the two-sided limits among the rows of g (torque, joint rate, joint range): each
    (offset, widths) holds rows a = g[offset:offset + k] and b = g[offset + k:offset + 2k], k = widths.size,
    with a + b = widths, constants of the family (a two-sided limit lo <= e <= hi written as e - lo >= 0
    and hi - e >= 0, scaled). :meth:`ranged` writes each pair as one row 0 <= a <= width."""

    x: ca.MX
    p: ca.MX
    criterion: ca.MX
    inequalities: ca.MX
    equalities: ca.MX
    split: ca.MX
    appendix_a: ca.MX
    pairs: tuple[tuple[int, np.ndarray], ...] = ()
    groups: tuple[tuple[str, slice], ...] = ()
    samples: dict[str, ca.MX] = dataclasses.field(default_factory=dict)

    @property
    def variables(self) -> ca.MX:
        """x, then the free split's r2x (N), if any."""
        return ca.vertcat(self.x, self.split)

    @property
    def n_ineq(self) -> int:
        return int(self.inequalities.numel())

    @property
    def n_eq(self) -> int:
        return int(self.equalities.numel())

    def ranged(self) -> tuple[ca.MX, np.ndarray]:
        """(rows (r,), upper (r,)): the inequalities with each pair of :attr:`pairs` as its first half
        a, 0 <= a <= width, and the unpaired rows 0 <= g < inf; the same feasible set with r = m - the
        pairs' rows (an interior-point method's KKT system then has one slack per limit, not two)."""
        keep, upper = np.ones(self.n_ineq, bool), np.full(self.n_ineq, np.inf)
        for offset, widths in self.pairs:
            k = widths.size
            keep[offset + k : offset + 2 * k] = False
            upper[offset : offset + k] = widths
        rows = np.flatnonzero(keep)
        return self.inequalities[rows.tolist()], upper[rows]

    def nlp(self) -> tuple[dict[str, ca.MX], np.ndarray]:
        """IPOPT's problem: ({x: the variables, p, f: C / 1000, g: the ranged rows then the equalities},
        the rows' upper bounds (their lower bounds are 0))."""
        rows, upper = self.ranged()
        nlp = {"x": self.variables, "p": self.p, "f": self.criterion / 1000.0, "g": ca.vertcat(rows, self.equalities)}
        return nlp, np.concatenate([upper, np.zeros(self.n_eq)])

    def function(self) -> ca.Function:
        """(x (n,), p (len(PARAMETERS),)) -> (criterion, g (m,), h (q,))."""
        return ca.Function(
            "gait",
            [self.x, self.p],
            [self.criterion, self.inequalities, self.equalities],
            ["x", "p"],
            ["criterion", "g", "h"],
        ).expand()

    def sampled(self) -> ca.Function:
        """(x, p) -> the step at its samples, N = n_ds + n_ss: qpos (N, nq), qvel, qacc (N, nv), tau (N, nu) N m,
        grf (N, 6) (the gait file's columns), impulse (3,) N s, reach (m), step_length (m), step_time,
        ds_time (s), stiffness (N m/rad), arm_periodicity (eq. 10 residual, empty but for passive arms)."""
        names = list(self.samples)
        return ca.Function(
            "gait_samples", [self.x, self.p], [self.samples[n] for n in names], ["x", "p"], names
        ).expand()

    def jacobian(self) -> ca.Function:
        """(x, p) -> (dC/dx (1, n), dg/dx (m, n), dh/dx (q, n)), dense: algorithmic differentiation of the
        expanded graph."""
        values = self.function()
        x, p = values.sx_in()
        outs = values.call([x, p])
        return ca.Function(
            "gait_jac", [x, p], [ca.densify(ca.jacobian(e, x)) for e in outs], ["x", "p"], ["dcriterion", "dg", "dh"]
        )


class ProblemTranscriber:
    """Builds the :class:`Transcription` of a :class:`GaitProblem` (same rows, same order).

    With ``free_split``, the horizontal force r2x of each double-support sample is a variable
    instead of Appendix A's choice (the r2x of least torque norm inside the friction cones, a clamp:
    C has kinks where the clamp switches, which second-order methods cross slowly). The rows that
    bound it (both feet's friction cones and normal-force floor, the torque limits) are rows of the
    problem already, and Simpson's weights are positive, so at an optimum the free r2x is Appendix
    A's wherever the floor and the torque limits leave it free: the MuJoCo verdict, which uses
    Appendix A's choice, confirms it (:func:`armswing_mj.optim.solver.solve`)."""

    def __init__(self, problem: GaitProblem, *, free_split: bool = False, linear_solver: str = "symbolicqr"):
        self.problem = problem
        self.free_split = free_split
        self.linear_solver = linear_solver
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
    def _place_on_heel_1(self, q: list[Any]) -> list[Any]:
        """root_x, root_z so that heel_1 is at (0, 0); q a list of SX scalars (root entries 0)."""
        q = list(q)
        q[self.kin.root_x] = 0.0
        q[self.kin.root_z] = 0.0
        heel = self.sym.site_fn["heel_1"](_vec(q))
        q[self.kin.root_x] = -heel[0]
        q[self.kin.root_z] = -heel[1]
        return q

    def _place_single_support(self, q: list[Any]) -> list[Any]:
        q = list(q)
        q[self.kin.root_pitch] = 0.0
        row = self.sym.pitch_row(self.kin.foot[1])
        q[self.kin.root_pitch] = -sum(float(row[i]) * q[i] for i in np.flatnonzero(row))
        return self._place_on_heel_1(q)

    def _close_leg_2(self, q: list[Any], site: str, target_x: Any) -> tuple[list[Any], ca.SX]:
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
        rows: list[ca.SX | ca.DM] = [self.sym.site_jac_fn["heel_1"](q)]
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

    def _complete(self, rows: ca.SX, values: list[Any], dependent: list[int], rhs: ca.SX | None = None) -> list[Any]:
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

    def _dependent(self, *, flat: bool, site_2: str | None) -> list[int]:
        return [int(i) for i in self.kin.dependent_dofs(flat_foot_1=flat, site_2=site_2)]

    def _velocities(self, q: list[Any], v: list[Any], *, flat: bool, site_2: str | None) -> list[Any]:
        return self._complete(
            self._rows(_vec(q), flat=flat, site_2=site_2), v, self._dependent(flat=flat, site_2=site_2)
        )

    def _accelerations(self, q: list[Any], v: list[Any], a: list[Any], *, flat: bool, site_2: str | None) -> list[Any]:
        qs, vs = _vec(q), _vec(v)
        rows = self._rows(qs, flat=flat, site_2=site_2)
        bias = self._bias(qs, vs, flat=flat, site_2=site_2)
        return self._complete(rows, a, self._dependent(flat=flat, site_2=site_2), rhs=-bias)

    # ---- one step ---------------------------------------------------------------------------------------
    def _boundary(
        self, x: ca.SX, group_q: str, group_v: str, site_2: str, target_x: Any, flat: bool
    ) -> tuple[list[Any], list[Any], ca.SX]:
        lay = self.layout
        q: list[Any] = [0.0] * self.sym.nq
        for k, i in enumerate(self.free):
            q[i] = x[lay.slice(group_q)][k]
        q = self._place_single_support(q)
        q, margin = self._close_leg_2(q, site_2, target_x)
        v: list[Any] = [0.0] * self.sym.nv
        vv = x[lay.slice(group_v)]
        for k, i in enumerate(self.free if flat else self.ds_interp):
            v[i] = vv[k]
        v = self._velocities(q, v, flat=flat, site_2=site_2)
        return q, v, margin

    def _phase_point(
        self,
        s: ca.SX,
        h: ca.SX,
        start: tuple[list[Any], list[Any]],
        end: tuple[list[Any], list[Any]],
        idx: list[int],
        *,
        double: bool,
        toe_2_x: ca.SX | None = None,
    ) -> tuple[list[Any], list[Any], list[Any], ca.SX | None]:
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

    def _arm_inputs(self, q: list[Any], qd: list[Any], qdd: list[Any]) -> tuple[Any, Any, ca.SX]:
        """Torso pitch, its acceleration and the shoulder acceleration (a_x, a_z) of one sample."""
        acc = self.sym.shoulder_acc_fn(_vec(q), _vec(qd), _vec(qdd))
        pitch = self.kin.root_pitch
        return q[pitch], qdd[pitch], acc

    def _arm_acceleration(self, s: Any, pitch: Any, pitch_acc: Any, shoulder_acc: tuple[Any, Any], k: Any) -> Any:
        pend = cast("ArmPendulum", self.pendulum)  # set for passive arms, the only caller's
        phi = pitch + s
        phi_dd = (
            -pend.mass * pend.com * ((pend.gravity + shoulder_acc[1]) * _SIN(phi) - shoulder_acc[0] * _COS(phi)) - k * s
        ) / pend.inertia
        return phi_dd - pitch_acc

    def _split_ss(self, q: list[Any], lhs: ca.SX) -> tuple[ca.SX, ca.SX]:
        qs = _vec(q)
        jac = ca.vertcat(self.sym.site_jac_fn["heel_1"](qs), self.sym.foot_1_row)
        wrench = ca.solve(jac[:, self.base].T, lhs[self.base])
        rest = lhs - jac.T @ wrench
        tau = _vec([rest[dof] / self.sym.gear[a] for a, dof in enumerate(self.sym.actuated)])
        return tau, wrench

    def _split_ds(
        self, q: list[Any], lhs: ca.SX, mu: float, r2x: ca.SX | None = None
    ) -> tuple[ca.SX, list[Any], list[Any], ca.SX]:
        """(tau, r1 (fx, fz) at heel_1, r2 at toe_2, Appendix A's r2x) of a double-support sample: the
        torques and forces are affine in r2x, the free one if given, else Appendix A's."""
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
        c0: list[Any] = [sol[0, 0], sol[1, 0], 0.0, sol[2, 0]]
        c1: list[Any] = [sol[0, 1], sol[1, 1], 1.0, sol[2, 1]]
        appendix_a = self._appendix_a_r2x(f1, f2, c0, c1, mu)
        r2x = appendix_a if r2x is None else r2x
        forces = [c0[i] + c1[i] * r2x for i in range(4)]
        return f1 + f2 * r2x, forces[:2], forces[2:], appendix_a

    @staticmethod
    def _appendix_a_r2x(f1: ca.SX, f2: ca.SX, c0: list[Any], c1: list[Any], mu: float) -> ca.SX:
        """Appendix A's r2x: the least torque norm |f1 + f2 r2x| inside both friction cones (forces
        c0 + c1 r2x), clamped; with no admissible r2x, the one nearest that of least norm among those of
        largest smallest cone margin."""
        r2x_opt = -ca.dot(f1, f2) / ca.dot(f2, f2)
        rows_a: list[Any]
        rows_b: list[Any]
        rows_a, rows_b = [], []
        for fx, fz in ((0, 1), (2, 3)):
            rows_a += friction_cone_rows(c0[fx], c0[fz], mu)
            rows_b += friction_cone_rows(c1[fx], c1[fz], mu)
        rows_b = [
            ca.if_else(ca.fabs(bb) < 1e-9, 0.0, bb) if isinstance(bb, ca.SX) else (0.0 if abs(bb) < 1e-9 else bb)
            for bb in rows_b
        ]
        lower, upper = _interval(rows_a, rows_b)
        feasible = lower <= upper
        clamped = ca.fmin(ca.fmax(r2x_opt, lower), ca.fmax(lower, upper))
        # the largest margin over r2x_opt and the pairwise crossings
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
        return ca.if_else(feasible, clamped, best)

    # ---- per-sample functions ---------------------------------------------------------------------------
    def _functions(self) -> None:
        """The SX functions the step is assembled from, each of one sample or one instant:
        ``boundary`` (x, p) -> the states at 0, Tds- and T and the times; ``ds_kin``, ``ss_kin`` (the
        phase's end states, its duration, toe_2's x, the phase fraction) -> q, qd, qdd (and the loop
        margin in DS; the arms' forcing for passive arms); ``ds_dyn`` (q, qd, qdd, k, r2x) -> tau, r1, r2
        (the free r2x, or Appendix A's); ``ds_appendix`` -> Appendix A's r2x; ``ss_dyn`` -> tau and
        foot 1's wrench; ``heights`` q -> heel_2, toe_2, toe_1 z; ``impact_kkt`` -> eq. 5's matrix and
        right-hand side; ``takeoff`` -> the rear foot's vertical velocities; passive arms: ``arm_step``, one
        RK4 step of both arms (eq. 9; accumulated over a phase's steps), and ``arm_acceleration``."""
        sym, kin, lay = self.sym, self.kin, self.layout
        nq, nv = sym.nq, sym.nv
        sx = ca.SX.sym
        q0, v0, q1, v1 = sx("q0", nq), sx("v0", nv), sx("q1", nq), sx("v1", nv)
        h, toe, s, k, r2x = sx("h"), sx("toe_2_x"), sx("s"), sx("k"), sx("r2x")
        ends = ((_entries(q0), _entries(v0)), (_entries(q1), _entries(v1)))
        passive = bool(self.arms)
        for name, interp, double in (("ds", self.ds_interp, True), ("ss", self.ss_interp, False)):
            q, qd, qdd, margin = self._phase_point(s, h, *ends, interp, double=double, toe_2_x=toe)
            outs = [_vec(q), _vec(qd), _vec(qdd), cast(ca.SX, margin) if double else ca.SX(0, 1)]
            if passive:
                pitch, pitch_acc, acc = self._arm_inputs(q, qd, qdd)
                outs.append(ca.vertcat(pitch, pitch_acc, acc))
            self.fn[f"{name}_kin"] = ca.Function(f"{name}_kin", [q0, v0, q1, v1, h, toe, s], outs)
        qs, qds, qdds = sx("q", nq), sx("qd", nv), sx("qdd", nv)
        lhs = sym.lhs_fn(qs, qds, qdds, k)
        mu = self.problem.biped.limits.mu
        tau, r1, r2, appendix_a = self._split_ds(_entries(qs), lhs, mu, r2x if self.free_split else None)
        self.fn["ds_dyn"] = ca.Function("ds_dyn", [qs, qds, qdds, k, r2x], [tau, _vec(r1), _vec(r2)])
        self.fn["ds_appendix"] = ca.Function("ds_appendix", [qs, qds, qdds, k], [appendix_a])
        self.fn["ss_dyn"] = ca.Function("ss_dyn", [qs, qds, qdds, k], list(self._split_ss(_entries(qs), lhs)))
        self.fn["heights"] = ca.Function(
            "heights", [qs], [_vec([sym.site_fn[n](qs)[1] for n in ("heel_2", "toe_2", "toe_1")])]
        )
        big_d = sym.mass_fn(qs)
        j1 = ca.vertcat(sym.site_jac_fn["heel_1"](qs), sym.foot_1_row)
        self.fn["impact_kkt"] = ca.Function(
            "impact_kkt",
            [qs, qds],
            [ca.blockcat([[big_d, -j1.T], [j1, ca.SX.zeros(3, 3)]]), ca.vertcat(big_d @ qds, ca.SX.zeros(3))],
        )
        self.fn["takeoff"] = ca.Function(
            "takeoff", [qs, qds], [_vec([(sym.site_jac_fn[n](qs) @ qds)[1] for n in ("heel_2", "toe_2")])]
        )
        x, p = sx("x", lay.size), sx("p", len(PARAMETERS))
        params = {name: p[i] for i, name in enumerate(PARAMETERS)}
        d = x[lay.slice("step_length")][0]
        step_time = d / params["speed"]
        toe_2_x = -(d - self.sole_length)
        q_end, v_end, m_end = self._boundary(x, "q_end", "v_end", "heel_2", d, flat=True)
        q_ds, v_minus, m_ds = self._boundary(x, "q_ds", "v_ds", "toe_2", toe_2_x, flat=False)
        q_start = [q_end[i] for i in self.perm]
        v_start = [v_end[i] for i in self.perm]
        q_start[kin.root_x] = q_start[kin.root_x] - d
        stiffness = x[lay.slice("stiffness")][0] if cast(ArmConfig, lay.arms).free else params["stiffness"]
        self.fn["boundary"] = ca.Function(
            "boundary",
            [x, p],
            [
                _vec(q_start),
                _vec(v_start),
                _vec(q_ds),
                _vec(v_minus),
                _vec(q_end),
                _vec(v_end),
                ca.vertcat(m_end, m_ds),
                d,
                step_time,
                x[lay.slice("ds_ratio")][0] * step_time,
                stiffness,
                toe_2_x,
            ],
        )
        if passive:  # one RK4 step of both arms, the forcing at its start, midpoint and end; the arms' s''
            state, ends, hh = sx("state", 4), sx("forcing", 4, 3), sx("h")

            def acceleration(j: int, angle: Any) -> Any:
                return self._arm_acceleration(angle, ends[0, j], ends[1, j], (ends[2, j], ends[3, j]), k)

            runs = [rk4_steps(acceleration, hh, state[arm], state[2 + arm], 1) for arm in range(2)]
            self.fn["arm_step"] = ca.Function(
                "arm_step",
                [state, ends, hh, k],
                [ca.vertcat(runs[0][0][1], runs[1][0][1], runs[0][1][1], runs[1][1][1])],
            )
            self.fn["arm_acceleration"] = ca.Function(
                "arm_acceleration",
                [state, ends[:, 0], k],
                [ca.vertcat(*[acceleration(0, state[arm]) for arm in range(2)])],
            )

    def _with_arms(self, rows: ca.MX, arm_rows: ca.MX) -> ca.MX:
        """``rows`` (nq, N) with the passive-arm rows replaced by ``arm_rows`` (2, N)."""
        out = [rows[i, :] for i in range(rows.shape[0])]
        for arm, dof in enumerate(self.arms):
            out[dof] = arm_rows[arm, :]
        return ca.vertcat(*out)

    def _phase(
        self,
        name: str,
        n: int,
        start: tuple[ca.MX, ca.MX],
        end: tuple[ca.MX, ca.MX],
        h: ca.MX,
        toe: ca.MX,
        k: ca.MX,
        x0_arms: tuple[ca.MX, ca.MX] | None = None,
    ) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX]:
        """q, qd, qdd (nv, n) of a phase's samples and its loop margins (DS), from the phase's kinematics
        mapped over its points (passive arms: the RK4 points, then the arms integrated)."""
        passive = bool(self.arms)
        sub = self.problem.arm_substeps
        n_eval = (n - 1) * 2 * sub + 1 if passive else n
        out = self.fn[f"{name}_kin"].map(n_eval)(*start, *end, h, toe, ca.DM(np.linspace(0.0, 1.0, n_eval)).T)
        at = list(range(0, n_eval, 2 * sub if passive else 1))
        q, qd, qdd, margin = (o[:, at] if o.numel() else o for o in out[:4])
        if passive:  # RK4 of both arms (eq. 9) over the phase's steps, one step function accumulated
            assert x0_arms is not None  # given for passive arms
            steps = (n_eval - 1) // 2
            forcing = out[4]
            ends = [forcing[:, 2 * i : 2 * i + 3] for i in range(steps)]
            run = self.fn["arm_step"].mapaccum(steps)(
                ca.vertcat(*x0_arms),
                ca.horzcat(*ends),
                ca.repmat(h / ((n - 1) * sub), 1, steps),
                ca.repmat(k, 1, steps),
            )
            states = ca.horzcat(ca.vertcat(*x0_arms), run)[:, list(range(0, steps + 1, sub))]  # at the samples
            sdd = self.fn["arm_acceleration"].map(n)(states, forcing[:, at], k)
            q, qd, qdd = (
                self._with_arms(q, states[:2, :]),
                self._with_arms(qd, states[2:, :]),
                self._with_arms(qdd, sdd),
            )
        return q, qd, qdd, margin

    # ---- the problem ------------------------------------------------------------------------------------
    def transcribe(self) -> Transcription:
        problem, b = self.problem, self.problem.biped
        lim, lay = b.limits, self.layout
        n_ds, n_ss = problem.n_ds, problem.n_ss
        self.fn: dict[str, ca.Function] = {}
        self._functions()
        x = ca.MX.sym("x", lay.size)
        p = ca.MX.sym("p", len(PARAMETERS))
        split = ca.MX.sym("r2x", n_ds) if self.free_split else ca.MX(0, 1)
        q_0, v_0, q_ds, v_minus, q_end, v_end, m_ends, d, step_time, ds_time, k, toe = self.fn["boundary"](x, p)
        arm_0 = x[lay.slice("arm_0")] if self.arms else None
        q, qd, qdd, m_loop = self._phase(
            "ds",
            n_ds,
            (q_0, v_0),
            (q_ds, v_minus),
            ds_time,
            toe,
            k,
            (cast(ca.MX, arm_0)[0:2], cast(ca.MX, arm_0)[2:4]) if self.arms else None,
        )
        q_ds, v_minus = q[:, -1], qd[:, -1]  # with the arms as integrated
        tau_ds, r1, r2 = self.fn["ds_dyn"].map(n_ds)(
            q, qd, qdd, k, split.T if self.free_split else ca.MX.zeros(1, n_ds)
        )
        appendix_a = self.fn["ds_appendix"].map(n_ds)(q, qd, qdd, k).T
        kkt, rhs = self.fn["impact_kkt"](q_ds, v_minus)
        sol = ca.solve(kkt, rhs, self.linear_solver)
        v_plus, impulse = sol[: self.sym.nv], sol[self.sym.nv :]
        arms = list(self.arms)
        q_s, qd_s, qdd_s, _ = self._phase(
            "ss",
            n_ss,
            (q_ds, v_plus),
            (q_end, v_end),
            step_time - ds_time,
            toe,
            k,
            (q_ds[arms], v_plus[arms]) if arms else None,
        )
        tau_ss, wrench = self.fn["ss_dyn"].map(n_ss)(q_s, qd_s, qdd_s, k)
        qpos, qvel, qacc, tau = (ca.horzcat(a, b_) for a, b_ in ((q, q_s), (qd, qd_s), (qdd, qdd_s), (tau_ds, tau_ss)))
        power = ca.sum1(tau**2)
        criterion = (
            ds_time / (n_ds - 1) * ca.dot(ca.DM(_simpson_weights(n_ds)), power[:n_ds].T)
            + (step_time - ds_time) / (n_ss - 1) * ca.dot(ca.DM(_simpson_weights(n_ss)), power[n_ds:].T)
        ) / d

        mu, w, lp = lim.mu, problem.weight, self.sole_length
        reach = ca.vertcat(m_ends, m_loop.T)
        groups: list[tuple[str, ca.MX]] = [("reach", reach / HEIGHT_SCALE)]

        def cone(fx: ca.MX, fz: ca.MX, fz_min: Any = 0.0) -> ca.MX:
            return cast(ca.MX, ca.vertcat(*friction_cone_rows(fx, fz, mu, fz_min)) / w)

        def zmp_inside(fz: ca.MX, my: ca.MX) -> ca.MX:
            return cast(ca.MX, ca.vertcat(*zmp_rows(fz, my, lp, p[PARAMETERS.index("zmp_margin")])))

        fz_min = p[PARAMETERS.index("normal_force_min")] * w
        groups.append(
            ("friction_ds", ca.vertcat(cone(r1[0, :].T, r1[1, :].T, fz_min), cone(r2[0, :].T, r2[1, :].T, fz_min)))
        )
        groups.append(("friction_ss", cone(wrench[0, :].T, wrench[1, :].T)))
        groups.append(("zmp_ss", zmp_inside(wrench[1, :].T, wrench[2, :].T) / (w * lp)))
        mom = w * step_time  # impulse scale, N s
        groups.append(
            (
                "impulse",
                ca.vertcat(cone(impulse[0], impulse[1]) * w / mom, zmp_inside(impulse[1], impulse[2]) / (mom * lp)),
            )
        )
        groups.append(("takeoff", self.fn["takeoff"](q_ds, v_plus)))
        z = self.fn["heights"].map(n_ds + n_ss)(qpos)  # heel_2, toe_2, toe_1
        frac = np.linspace(0.0, 1.0, n_ss)
        clear = p[PARAMETERS.index("clearance")] * ca.DM(4 * frac * (1 - frac))
        groups.append(
            (
                "clearance",
                ca.vertcat(
                    z[0, n_ds:-1].T - clear[:-1], z[1, n_ds + 1 :].T - clear[1:], z[2, : n_ds - 1].T, z[0, 1:n_ds].T
                )
                / HEIGHT_SCALE,
            )
        )
        n = n_ds + n_ss
        pairs = []

        def paired(name: str, lower_rows: ca.MX, upper_rows: ca.MX, widths: np.ndarray) -> None:
            pairs.append((sum(int(rows.numel()) for _, rows in groups), np.asarray(widths, float)))
            groups.append((name, ca.vertcat(ca.vec(lower_rows), ca.vec(upper_rows))))

        tmax = ca.repmat(ca.DM(b.torque_max), 1, n)
        scale = float(b.torque_max.max())
        paired("torque", (tmax - tau) / scale, (tmax + tau) / scale, np.tile(2 * b.torque_max / scale, n))
        vmax = lim.joint_speed_max
        rates = qvel[list(problem.speed_joints), :]
        paired("speed", (vmax - rates) / vmax, (vmax + rates) / vmax, np.full(n * len(problem.speed_joints), 2.0))
        angles = qpos[list(problem.range_joints), :]
        paired(
            "range",
            angles - ca.repmat(ca.DM(problem.range_lower), 1, n),
            ca.repmat(ca.DM(problem.range_upper), 1, n) - angles,
            np.tile(problem.range_upper - problem.range_lower, n),
        )
        periodicity = ca.MX(0, 1)
        if arms:  # eq. 10: the arms at T, swapped, are the arms at 0
            assert arm_0 is not None  # set for passive arms
            s_end, sd_end = q_s[arms, -1], qd_s[arms, -1]
            periodicity = ca.vertcat(
                s_end[1] - arm_0[0], s_end[0] - arm_0[1], sd_end[1] - arm_0[2], sd_end[0] - arm_0[3]
            )
        slices, start = [], 0
        for name, rows in groups:
            slices.append((name, slice(start, start + int(rows.numel()))))
            start += int(rows.numel())
        zeros = ca.MX.zeros(1, n_ds)
        grf = ca.horzcat(ca.vertcat(r1, zeros, r2, zeros), ca.vertcat(wrench, ca.MX.zeros(3, n_ss)))
        sampled = {
            "qpos": qpos.T,
            "qvel": qvel.T,
            "qacc": qacc.T,
            "tau": tau.T,
            "grf": grf.T,
            "impulse": impulse,
            "reach": reach,
            "step_length": d,
            "step_time": step_time,
            "ds_time": ds_time,
            "stiffness": k,
            "arm_periodicity": periodicity,
        }
        return Transcription(
            x=x,
            p=p,
            criterion=criterion,
            inequalities=ca.vertcat(*(r for _, r in groups)),
            equalities=ca.DM(PERIODICITY_SCALE[: periodicity.numel()]) * periodicity if arms else periodicity,
            split=split,
            appendix_a=appendix_a,
            pairs=tuple(pairs),
            groups=tuple(slices),
            samples=sampled,
        )


def transcribe(problem: GaitProblem, *, free_split: bool = False, linear_solver: str = "symbolicqr") -> Transcription:
    """The :class:`Transcription` of a problem; with ``free_split``, r2x of each double-support sample
    a variable (:class:`ProblemTranscriber`). ``linear_solver``: CasADi's solver of eq. 5's KKT system,
    ``symbolicqr`` (it expands into the SX graph of the virtual machine) or ``qr`` (it generates C)."""
    return ProblemTranscriber(problem, free_split=free_split, linear_solver=linear_solver).transcribe()
