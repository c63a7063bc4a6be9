"""The step's per-sample functions (:mod:`armswing_mj.optim.transcription` maps them over the samples):
configurations placed on the stance contacts, the double-support loop closed, velocities and accelerations
from the differentiated closure, the phases' cubic points, the passive arms' forcing, the split of the
inverse dynamics into torques and ground reactions (Appendix A's r2x), as SX functions of one sample."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, cast

import casadi as ca
import numpy as np

from armswing_mj.optim.passive_arms import rk4_steps
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.cubic import cubic
from armswing_mj.robot.dynamics import friction_cone_rows
from armswing_mj.robot.kinematics import STRAIGHT, direction
from armswing_mj.robot.phases import Hold, Phase, PhaseSpec, Transition, floor_spot

if TYPE_CHECKING:
    from armswing_mj.robot.physics import ArmPendulum
from armswing_mj.optim.symbolic import _ATAN2, _COS, _SIN, SymbolicBiped, _vec

#: Entries of the parameter vector p: what changes between problems of one mode and layout, so that
#: one transcription serves a whole speed or stiffness chain and every continuation stage.
PARAMETERS = ("speed", "stiffness", "clearance", "zmp_margin", "normal_force_min")
#: The variable groups (:class:`armswing_mj.optim.variables.GaitLayout`) of the state at each phase's end:
#: just before the toe impact, and at T.
END_STATES = {Phase.DOUBLE: ("q_ds", "v_ds"), Phase.SINGLE: ("q_end", "v_end")}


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


def _entries(v: ca.SX) -> list[ca.SX]:
    """The entries of an SX vector, as the list the per-sample methods take."""
    return [v[i] for i in range(v.numel())]


class SampleFunctions:
    """The per-sample SX functions of a problem (``fn``, built by :meth:`_functions`) and the helpers they are
    written with; :class:`armswing_mj.optim.transcription.ProblemTranscriber` assembles the step from them."""

    def __init__(self, problem: GaitProblem, *, free_split: bool = False, linear_solver: str = "symbolicqr"):
        self.problem = problem
        self.free_split = free_split
        self.linear_solver = linear_solver
        self.sym = SymbolicBiped(problem)
        b = problem.biped
        kin = b.kin
        self.kin = kin
        self.structure = problem.structure
        self.free = list(problem.free)
        self.arms = list(problem.arms)
        self.pendulum = b.arm if self.arms else None
        self.base = list(b.base)
        lay = problem.layout
        self.layout = lay
        self.shank = kin.offset[kin.foot[2]]
        self.sole_length = b.sole_length
        self.perm = [int(i) for i in b.joint_swap]
        self.fn: dict[str, ca.Function] = {}  # the per-sample functions, by name (:meth:`_functions`)

    # ---- configurations ---------------------------------------------------------------------------------
    def _place_on(self, q: list[Any], point: str) -> list[Any]:
        """root_x, root_z so that ``point`` of foot 1 is at its floor spot (heel_1 at (0, 0)); q a list of SX
        scalars (root entries 0)."""
        q = list(q)
        q[self.kin.root_x] = 0.0
        q[self.kin.root_z] = 0.0
        at = self.sym.site_fn[point](_vec(q))
        spot = floor_spot(point, 0.0, self.sole_length)
        q[self.kin.root_x] = -at[0] if spot == 0.0 else spot - at[0]
        q[self.kin.root_z] = -at[1]
        return q

    def _flat_foot_1(self, q: list[Any]) -> list[Any]:
        """root_pitch so that foot 1 is flat."""
        q = list(q)
        q[self.kin.root_pitch] = 0.0
        row = self.sym.pitch_row(self.kin.foot[1])
        q[self.kin.root_pitch] = -sum(float(row[i]) * q[i] for i in np.flatnonzero(row))
        return q

    def _placed(self, q: list[Any], holds: tuple[Hold, Hold], spot_2: Any) -> tuple[list[Any], ca.SX | None]:
        """The configuration of the free coordinates ``q`` with the contacts ``holds``: foot 1 flat if so
        held, its pivot at its floor spot, leg 2 closed to its pivot at x = ``spot_2``; (q, the loop margin,
        None with foot 2 off the floor)."""
        pivot_1, pivot_2 = holds[0].pivot(1), holds[1].pivot(2)
        if pivot_1 is None:
            raise ValueError("a phase with foot 1 off the floor has no placement yet (flight is not written)")
        if holds[0] is Hold.FLAT:
            q = self._flat_foot_1(q)
        q = self._place_on(q, pivot_1)
        if pivot_2 is None:
            return q, None
        return self._close_leg_2(q, pivot_2, spot_2)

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

    def _rows(self, q: ca.SX, holds: tuple[Hold, Hold]) -> ca.SX:
        """Velocity constraint rows A (m, nv) of the contacts ``holds``: each foot's pivot fixed (2 each),
        foot 1 not rotating (1) if flat."""
        rows: list[ca.SX | ca.DM] = []
        for foot, hold in enumerate(holds, start=1):
            pivot = hold.pivot(foot)
            if pivot is not None:
                rows.append(self.sym.site_jac_fn[pivot](q))
            if hold is Hold.FLAT:
                rows.append(self._flat_row(foot))
        return ca.vertcat(*rows)

    def _flat_row(self, foot: int) -> ca.DM:
        if foot != 1:
            raise ValueError("only foot 1 can be held flat (no gait structure holds the rear foot flat)")
        return self.sym.foot_1_row

    def _bias(self, q: ca.SX, qd: ca.SX, holds: tuple[Hold, Hold]) -> ca.SX:
        """Adot qd of :meth:`_rows`."""
        rows = []
        for foot, hold in enumerate(holds, start=1):
            pivot = hold.pivot(foot)
            if pivot is not None:
                rows.append(self.sym.site_bias_fn[pivot](q, qd))
            if hold is Hold.FLAT:
                rows.append(ca.SX.zeros(1))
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

    def _dependent(self, holds: tuple[Hold, Hold]) -> list[int]:
        """The dofs the contacts ``holds`` fix, given the others."""
        flat = holds[0] is Hold.FLAT
        return [int(i) for i in self.kin.dependent_dofs(flat_foot_1=flat, site_2=holds[1].pivot(2))]

    def _interpolated(self, holds: tuple[Hold, Hold]) -> list[int]:
        """The dofs cubic in a phase with the contacts ``holds``: those the contacts leave free, passive
        arms apart (integrated)."""
        fixed = set(self._dependent(holds)) | set(self.arms)
        return [i for i in range(self.sym.nv) if i not in fixed]

    def _velocities(self, q: list[Any], v: list[Any], holds: tuple[Hold, Hold]) -> list[Any]:
        return self._complete(self._rows(_vec(q), holds), v, self._dependent(holds))

    def _accelerations(self, q: list[Any], v: list[Any], a: list[Any], holds: tuple[Hold, Hold]) -> list[Any]:
        qs, vs = _vec(q), _vec(v)
        return self._complete(self._rows(qs, holds), a, self._dependent(holds), rhs=-self._bias(qs, vs, holds))

    # ---- one step ---------------------------------------------------------------------------------------
    def _boundary(self, x: ca.SX, spec: PhaseSpec, d: Any) -> tuple[list[Any], list[Any], ca.SX]:
        """The state at the end of the phase ``spec`` from its variables (:data:`END_STATES`): the
        configuration with the phase's point on the floor too (or lifted), the velocities with the phase's contacts
        (and the point still, where it lands without impact); (q, qd, the loop margin)."""
        lay = self.layout
        group_q, group_v = END_STATES[spec.phase]
        q: list[Any] = [0.0] * self.sym.nq
        for k, i in enumerate(self.free):
            q[i] = x[lay.slice(group_q)][k]
        spot_2 = floor_spot(cast(str, spec.end_holds[1].pivot(2)), d, self.sole_length)
        q, margin = self._placed(q, spec.end_holds, spot_2)
        moving = spec.end_holds if spec.ends is Transition.IMPACTLESS else spec.holds
        v: list[Any] = [0.0] * self.sym.nv
        vv = x[lay.slice(group_v)]
        for k, i in enumerate(self._interpolated(moving)):
            v[i] = vv[k]
        v = self._velocities(q, v, moving)
        return q, v, cast(ca.SX, margin)

    def _phase_point(
        self,
        s: ca.SX,
        h: ca.SX,
        start: tuple[list[Any], list[Any]],
        end: tuple[list[Any], list[Any]],
        holds: tuple[Hold, Hold],
        spot_2: ca.SX,
    ) -> tuple[list[Any], list[Any], list[Any], ca.SX | None]:
        """qpos, qvel, qacc (lists) at phase fraction s of a phase with the contacts ``holds``, foot 2's pivot
        (if any) at x = ``spot_2``; the loop margin, or None with foot 2 off the floor."""
        idx = self._interpolated(holds)
        nq = self.sym.nq
        p0 = _vec([start[0][i] for i in idx])
        v0 = _vec([start[1][i] for i in idx])
        p1 = _vec([end[0][i] for i in idx])
        v1 = _vec([end[1][i] for i in idx])
        p, v, a = cubic(s, h, p0, v0, p1, v1)
        q, qd, qdd = [0.0] * nq, [0.0] * nq, [0.0] * nq
        for k, i in enumerate(idx):
            q[i], qd[i], qdd[i] = p[k], v[k], a[k]
        q, margin = self._placed(q, holds, spot_2)
        qd = self._velocities(q, qd, holds)
        qdd = self._accelerations(q, qd, qdd, holds)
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

    def _split_ss(self, q: list[Any], lhs: ca.SX, holds: tuple[Hold, Hold]) -> tuple[ca.SX, ca.SX]:
        """(tau, foot 1's wrench (fx, fz, my at its pivot)) of a sample with foot 1 welded to the floor."""
        qs = _vec(q)
        jac = self._rows(qs, holds)
        wrench = ca.solve(jac[:, self.base].T, lhs[self.base])
        rest = lhs - jac.T @ wrench
        tau = _vec([rest[dof] / self.sym.gear[a] for a, dof in enumerate(self.sym.actuated)])
        return tau, wrench

    def _split_ds(
        self, q: list[Any], lhs: ca.SX, holds: tuple[Hold, Hold], mu: float, r2x: ca.SX | None = None
    ) -> tuple[ca.SX, list[Any], list[Any], ca.SX]:
        """(tau, r1 (fx, fz) at foot 1's pivot (heel_1), r2 at foot 2's (toe_2), Appendix A's r2x) of a
        double-support sample, a point contact on each foot: the torques and forces are affine in r2x,
        the free one if given, else Appendix A's."""
        qs = _vec(q)
        jh = self.sym.site_jac_fn[cast(str, holds[0].pivot(1))](qs)
        jt = self.sym.site_jac_fn[cast(str, holds[1].pivot(2))](qs)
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
        self._kinematics_functions()
        self._dynamics_functions()
        if self.layout.toe_support:
            self._toe_functions()
            self._heel_off_boundary_function()
        else:
            self._boundary_function()
        if self.arms:
            self._arm_functions()

    def _kinematics_functions(self) -> None:
        """``ds_kin`` and ``ss_kin``: a phase's point from its end states, duration, the x of foot 2's pivot
        (toe_2 in double support) and fraction."""
        sym, sx = self.sym, ca.SX.sym
        q0, v0, q1, v1 = sx("q0", sym.nq), sx("v0", sym.nv), sx("q1", sym.nq), sx("v1", sym.nv)
        h, toe, s = sx("h"), sx("toe_2_x"), sx("s")
        ends = ((_entries(q0), _entries(v0)), (_entries(q1), _entries(v1)))
        for spec in self.structure.phases:
            if spec.phase is Phase.TOE:  # its own functions (:meth:`_toe_functions`): foot 1's rotation integrated
                continue
            name = spec.phase.short
            q, qd, qdd, margin = self._phase_point(s, h, *ends, spec.holds, toe)
            outs = [_vec(q), _vec(qd), _vec(qdd), ca.SX(0, 1) if margin is None else margin]
            if self.arms:
                pitch, pitch_acc, acc = self._arm_inputs(q, qd, qdd)
                outs.append(ca.vertcat(pitch, pitch_acc, acc))
            self.fn[f"{name}_kin"] = ca.Function(f"{name}_kin", [q0, v0, q1, v1, h, toe, s], outs)

    def _dynamics_functions(self) -> None:
        """One sample's inverse dynamics with each phase's contacts, its heights, eq. 5's KKT system and
        the take-off velocities."""
        sym, sx = self.sym, ca.SX.sym
        qs, qds, qdds, k, r2x = sx("q", sym.nq), sx("qd", sym.nv), sx("qdd", sym.nv), sx("k"), sx("r2x")
        lhs = sym.lhs_fn(qs, qds, qdds, k)
        mu = self.problem.biped.limits.mu
        ds, ss = (self.structure.spec(phase) for phase in (Phase.DOUBLE, Phase.SINGLE))
        tau, r1, r2, appendix_a = self._split_ds(_entries(qs), lhs, ds.holds, mu, r2x if self.free_split else None)
        self.fn["ds_dyn"] = ca.Function("ds_dyn", [qs, qds, qdds, k, r2x], [tau, _vec(r1), _vec(r2)])
        self.fn["ds_appendix"] = ca.Function("ds_appendix", [qs, qds, qdds, k], [appendix_a])
        self.fn["ss_dyn"] = ca.Function("ss_dyn", [qs, qds, qdds, k], list(self._split_ss(_entries(qs), lhs, ss.holds)))
        self.fn["heights"] = ca.Function(
            "heights", [qs], [_vec([sym.site_fn[n](qs)[1] for n in ("heel_2", "toe_2", "toe_1")])]
        )
        big_d = sym.mass_fn(qs)
        j1 = self._rows(qs, ss.holds)  # the impact's constraints: the contacts after it (eq. 5)
        m = j1.shape[0]
        self.fn["impact_kkt"] = ca.Function(
            "impact_kkt",
            [qs, qds],
            [ca.blockcat([[big_d, -j1.T], [j1, ca.SX.zeros(m, m)]]), ca.vertcat(big_d @ qds, ca.SX.zeros(m))],
        )
        rising = ss.off  # the points off the floor after the impact: none moves down
        self.fn["takeoff"] = ca.Function(
            "takeoff", [qs, qds], [_vec([(sym.site_jac_fn[n](qs) @ qds)[1] for n in rising])]
        )

    def _boundary_function(self) -> None:
        """``boundary`` (x, p): the states at 0, Tds- and T, the end margins, d, T, Tds, k and toe_2's x."""
        kin, lay, sx = self.kin, self.layout, ca.SX.sym
        x, p = sx("x", lay.size), sx("p", len(PARAMETERS))
        params = {name: p[i] for i, name in enumerate(PARAMETERS)}
        d = x[lay.slice("step_length")][0]
        step_time = d / params["speed"]
        toe_2_x = floor_spot("toe_2", d, self.sole_length)
        q_end, v_end, m_end = self._boundary(x, self.structure.spec(Phase.SINGLE), d)
        q_ds, v_minus, m_ds = self._boundary(x, self.structure.spec(Phase.DOUBLE), d)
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

    # ---- toe support (heel-off) ------------------------------------------------------------------------
    def _toe_point(
        self,
        s: Any,
        h: Any,
        start: tuple[list[Any], list[Any]],
        end: tuple[list[Any], list[Any]],
        foot: tuple[Any, Any, Any],
    ) -> tuple[list[Any], list[Any], list[Any]]:
        """qpos, qvel, qacc (lists) in toe support at fraction s of single support [Tds, T] (h = T - Tds):
        every joint on single support's cubic, foot 1 turned by ``foot`` = (phi, its rate, its acceleration)
        about its toe (phi = 0 flat, > 0 heel up), the base from toe_1 at its floor spot."""
        holds = self.structure.spec(Phase.TOE).holds
        joints = self._interpolated(self.structure.spec(Phase.SINGLE).holds)
        p0, v0 = _vec([start[0][i] for i in joints]), _vec([start[1][i] for i in joints])
        p1, v1 = _vec([end[0][i] for i in joints]), _vec([end[1][i] for i in joints])
        p, v, a = cubic(s, h, p0, v0, p1, v1)
        nq, pitch = self.sym.nq, self.kin.root_pitch
        q, qd, qdd = [0.0] * nq, [0.0] * nq, [0.0] * nq
        for k, i in enumerate(joints):
            q[i], qd[i], qdd[i] = p[k], v[k], a[k]
        row = self.sym.pitch_row(self.kin.foot[1])
        q = self._flat_foot_1(q)
        q[pitch] = q[pitch] + foot[0]
        for values, extra in ((qd, foot[1]), (qdd, foot[2])):
            values[pitch] = -sum(float(row[i]) * values[i] for i in np.flatnonzero(row) if i != pitch) + extra
        q = self._place_on(q, cast(str, holds[0].pivot(1)))
        qd = self._velocities(q, qd, holds)
        qdd = self._accelerations(q, qd, qdd, holds)
        return q, qd, qdd

    def _toe_unactuated(self, q: list[Any], lhs: ca.SX) -> tuple[ca.SX, ca.SX]:
        """(the force (fx, fz) at foot 1's toe, the moment about it that no actuator gives: root_pitch's row of
        eq. 1 once the force is taken out) of a toe-support sample."""
        qs = _vec(q)
        jac = self.sym.site_jac_fn[cast(str, self.structure.spec(Phase.TOE).holds[0].pivot(1))](qs)
        xz = [self.kin.root_x, self.kin.root_z]
        force = ca.solve(jac[:, xz].T, lhs[xz])
        pitch = self.kin.root_pitch
        return force, lhs[pitch] - jac[:, pitch].T @ force

    def _toe_functions(self) -> None:
        """Toe support: ``toe_rate`` (the single-support cubic's ends, h, s, the foot's (phi, rate), k) -> (rate,
        acceleration) of phi, its acceleration the one that zeroes the unactuated moment about the toe (foot 1
        turns freely about it); ``toe_step``, one RK4 step of (phi, rate) over a fraction step ds; ``toe_kin``
        -> q, qd, qdd; ``toe_dyn`` (q, qd, qdd, k) -> tau and the toe's force; ``heel_1`` q -> heel_1 z;
        ``landing`` (q, qd) -> heel_2's (x, z) and velocity."""
        sym, sx = self.sym, ca.SX.sym
        q0, v0, q1, v1 = sx("q0", sym.nq), sx("v0", sym.nv), sx("q1", sym.nq), sx("v1", sym.nv)
        h, s, y, k, acc = sx("h"), sx("s"), sx("y", 2), sx("k"), sx("acc")
        ends = ((_entries(q0), _entries(v0)), (_entries(q1), _entries(v1)))
        q, qd, qdd = self._toe_point(s, h, *ends, (y[0], y[1], acc))
        _, moment = self._toe_unactuated(q, sym.lhs_fn(_vec(q), _vec(qd), _vec(qdd), k))
        slope = ca.substitute(ca.jacobian(moment, acc), acc, 0.0)  # the moment is affine in the acceleration
        phi_dd = -ca.substitute(moment, acc, 0.0) / slope
        inputs = [q0, v0, q1, v1, h, s, y, k]
        rate = ca.Function("toe_rate", inputs, [ca.vertcat(y[1], phi_dd)])
        self.fn["toe_rate"] = rate
        ds = sx("ds")
        dt = ds * h

        def f(at: Any, state: Any) -> Any:
            return rate(q0, v0, q1, v1, h, at, state, k)

        k1 = f(s, y)
        k2 = f(s + ds / 2, y + dt / 2 * k1)
        k3 = f(s + ds / 2, y + dt / 2 * k2)
        k4 = f(s + ds, y + dt * k3)
        self.fn["toe_step"] = ca.Function(
            "toe_step", [y, s, ds, q0, v0, q1, v1, h, k], [y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)]
        )
        q, qd, qdd = (_vec(e) for e in self._toe_point(s, h, *ends, (y[0], y[1], phi_dd)))
        self.fn["toe_kin"] = ca.Function("toe_kin", inputs, [q, qd, qdd])
        qs, qds, qdds = sx("q", sym.nq), sx("qd", sym.nv), sx("qdd", sym.nv)
        lhs = sym.lhs_fn(qs, qds, qdds, k)
        force, _ = self._toe_unactuated(_entries(qs), lhs)
        jac = sym.site_jac_fn[cast(str, self.structure.spec(Phase.TOE).holds[0].pivot(1))](qs)
        rest = lhs - jac.T @ force
        tau = _vec([rest[dof] / sym.gear[a] for a, dof in enumerate(sym.actuated)])
        self.fn["toe_dyn"] = ca.Function("toe_dyn", [qs, qds, qdds, k], [tau, force])
        self.fn["heel_1"] = ca.Function("heel_1", [qs], [sym.site_fn["heel_1"](qs)[1]])
        landing = self.structure.phases[-1].point
        self.fn["landing"] = ca.Function(
            "landing", [qs, qds], [sym.site_fn[landing](qs), sym.site_jac_fn[landing](qs) @ qds]
        )

    def _heel_off_boundary_function(self) -> None:
        """``boundary`` (x, p) of a step with toe support: the state just before the impact, single support's
        cubic ends at T (every joint; the base follows the foot's rotation, integrated), its margin, d, T,
        Tds, k, toe_2's x and the toe support's share of T - Tds."""
        lay, sx = self.layout, ca.SX.sym
        x, p = sx("x", lay.size), sx("p", len(PARAMETERS))
        params = {name: p[i] for i, name in enumerate(PARAMETERS)}
        d = x[lay.slice("step_length")][0]
        step_time = d / params["speed"]
        q_ds, v_minus, m_ds = self._boundary(x, self.structure.spec(Phase.DOUBLE), d)
        q_end: list[Any] = [0.0] * self.sym.nq
        v_end: list[Any] = [0.0] * self.sym.nv
        for group_q, group_v, dofs in (
            ("q_end", "v_end", self.free),
            ("q_end_leg_2", "v_end_leg_2", [self.kin.knee_2, self.kin.ankle_2]),
        ):
            for k, i in enumerate(dofs):
                q_end[i], v_end[i] = x[lay.slice(group_q)][k], x[lay.slice(group_v)][k]
        stiffness = x[lay.slice("stiffness")][0] if cast(ArmConfig, lay.arms).free else params["stiffness"]
        self.fn["boundary"] = ca.Function(
            "boundary",
            [x, p],
            [
                _vec(q_ds),
                _vec(v_minus),
                _vec(q_end),
                _vec(v_end),
                m_ds,
                d,
                step_time,
                x[lay.slice("ds_ratio")][0] * step_time,
                stiffness,
                floor_spot("toe_2", d, self.sole_length),
                x[lay.slice("toe_share")][0],
            ],
        )

    def _arm_functions(self) -> None:
        """Passive arms: ``arm_step``, one RK4 step of both arms (eq. 9), the forcing at its start, midpoint
        and end; ``arm_acceleration``, the arms' s''."""
        sx = ca.SX.sym
        state, ends, hh, k = sx("state", 4), sx("forcing", 4, 3), sx("h"), sx("k")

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
