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
from typing import Any, cast

import casadi as ca
import numpy as np

from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.samples import PARAMETERS, SampleFunctions
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.dynamics import friction_cone_rows, zmp_rows
from armswing_mj.robot.params import HEIGHT_SCALE, PERIODICITY_SCALE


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


def _simpson_weights(n: int) -> np.ndarray:
    """Composite Simpson's rule's weights of n (odd) samples spaced 1 apart."""
    return cast(np.ndarray, np.array([1.0] + [4.0 if i % 2 else 2.0 for i in range(1, n - 1)] + [1.0]) / 3)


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


@dataclasses.dataclass(frozen=True)
class _Step:
    """A step's expressions at its samples (columns: the N = n_ds + n_ss samples, DS then SS)."""

    qpos: ca.MX  #: (nq, N)
    qvel: ca.MX  #: (nv, N)
    qacc: ca.MX  #: (nv, N)
    tau: ca.MX  #: (nu, N), N m
    r1: ca.MX  #: (2, n_ds) heel_1's force (fx, fz), N
    r2: ca.MX  #: (2, n_ds) toe_2's, N
    wrench: ca.MX  #: (3, n_ss) foot 1's (fx, fz, my)
    impulse: ca.MX  #: (3,) the toe impact's, N s
    q_ds: ca.MX  #: (nq,) at the impact
    v_plus: ca.MX  #: (nv,) just after it
    reach: ca.MX  #: the loop and end margins, m
    appendix_a: ca.MX  #: (n_ds,) Appendix A's r2x, N
    d: ca.MX  #: step length, m
    step_time: ca.MX  #: T, s
    ds_time: ca.MX  #: s
    k: ca.MX  #: shoulder stiffness, N m/rad
    swing: Any = None  #: (n_ss [+ n_toe],) the single-support fraction of each sample after the impact (None: uniform)
    toe: _Toe | None = None  #: toe support's, with heel-off


@dataclasses.dataclass(frozen=True)
class _Toe:
    """Toe support's expressions (heel-off): its n_toe samples follow single support's in :class:`_Step`."""

    force: ca.MX  #: (2, n_toe) the force (fx, fz) at toe_1, N
    heel: ca.MX  #: (1, n_toe) heel_1's height, m
    landing: ca.MX  #: (4,) heel_2's (x - d, z) at T (m) and its velocity there (m/s)
    share: ca.MX  #: its share of T - Tds
    start: ca.MX  #: heel-off, s


class ProblemTranscriber(SampleFunctions):
    """Builds the :class:`Transcription` of a :class:`GaitProblem` (same rows, same order).

    With ``free_split``, the horizontal force r2x of each double-support sample is a variable
    instead of Appendix A's choice (the r2x of least torque norm inside the friction cones, a clamp:
    C has kinks where the clamp switches, which second-order methods cross slowly). The rows that
    bound it (both feet's friction cones and normal-force floor, the torque limits) are rows of the
    problem already, and Simpson's weights are positive, so at an optimum the free r2x is Appendix
    A's wherever the floor and the torque limits leave it free: the MuJoCo verdict, which uses
    Appendix A's choice, confirms it (:func:`armswing_mj.optim.solver.solve`)."""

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
        self.fn = {}
        self._functions()
        x = ca.MX.sym("x", self.layout.size)
        p = ca.MX.sym("p", len(PARAMETERS))
        split = ca.MX.sym("r2x", self.problem.n_ds) if self.free_split else ca.MX(0, 1)
        s = self._heel_off_step(x, p, split) if self.layout.toe_support else self._step(x, p, split)
        groups: list[tuple[str, ca.MX]] = []
        self._contact_rows(s, p, groups)
        pairs = self._limit_rows(s, groups)
        periodicity = self._periodicity(s, x)
        slices, start = [], 0
        for name, rows in groups:
            slices.append((name, slice(start, start + int(rows.numel()))))
            start += int(rows.numel())
        n_ds, n_ss = self.problem.n_ds, self.problem.n_ss
        zeros = ca.MX.zeros(1, n_ds)
        grf = ca.horzcat(ca.vertcat(s.r1, zeros, s.r2, zeros), ca.vertcat(s.wrench, ca.MX.zeros(3, n_ss)))
        if s.toe is not None:  # the toe's force, no moment about it
            n_toe = self.problem.n_toe
            grf = ca.horzcat(grf, ca.vertcat(s.toe.force, ca.MX.zeros(4, n_toe)))
        sampled = {
            "qpos": s.qpos.T,
            "qvel": s.qvel.T,
            "qacc": s.qacc.T,
            "tau": s.tau.T,
            "grf": grf.T,
            "impulse": s.impulse,
            "reach": s.reach,
            "step_length": s.d,
            "step_time": s.step_time,
            "ds_time": s.ds_time,
            "stiffness": s.k,
            "arm_periodicity": periodicity,
        }
        if s.toe is not None:
            sampled["heel_off_time"] = s.toe.start
        return Transcription(
            x=x,
            p=p,
            criterion=self._criterion(s),
            inequalities=ca.vertcat(*(r for _, r in groups)),
            equalities=self._equalities(s, periodicity),
            split=split,
            appendix_a=s.appendix_a,
            pairs=tuple(pairs),
            groups=tuple(slices),
            samples=sampled,
        )

    def _step(self, x: ca.MX, p: ca.MX, split: ca.MX) -> _Step:
        """The step at its samples: both phases' kinematics, the impact (eq. 5) and the inverse dynamics."""
        lay, n_ds, n_ss = self.layout, self.problem.n_ds, self.problem.n_ss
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
        tau_ds, r1, r2, appendix_a = self._double_support_dynamics(q, qd, qdd, k, split)
        v_plus, impulse = self._impact(q_ds, v_minus)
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
        qpos, qvel, qacc, tau = (ca.horzcat(a, b) for a, b in ((q, q_s), (qd, qd_s), (qdd, qdd_s), (tau_ds, tau_ss)))
        return _Step(
            qpos,
            qvel,
            qacc,
            tau,
            r1,
            r2,
            wrench,
            impulse,
            q_ds,
            v_plus,
            ca.vertcat(m_ends, m_loop.T),
            appendix_a,
            d,
            step_time,
            ds_time,
            k,
        )

    def _impact(self, q_ds: ca.MX, v_minus: ca.MX) -> tuple[ca.MX, ca.MX]:
        """(the velocities just after the toe impact, its impulse): eq. 5's KKT system solved."""
        kkt, rhs = self.fn["impact_kkt"](q_ds, v_minus)
        sol = ca.solve(kkt, rhs, self.linear_solver)
        return sol[: self.sym.nv], sol[self.sym.nv :]

    def _double_support_dynamics(
        self, q: ca.MX, qd: ca.MX, qdd: ca.MX, k: ca.MX, split: ca.MX
    ) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX]:
        """(tau, r1, r2, Appendix A's r2x (n_ds,)) of the double-support samples, r2x the free split's if free."""
        n_ds = self.problem.n_ds
        tau, r1, r2 = self.fn["ds_dyn"].map(n_ds)(q, qd, qdd, k, split.T if self.free_split else ca.MX.zeros(1, n_ds))
        return tau, r1, r2, self.fn["ds_appendix"].map(n_ds)(q, qd, qdd, k).T

    def _heel_off_step(self, x: ca.MX, p: ca.MX, split: ca.MX) -> _Step:
        """The step with toe support: the toe impact from the state just before it (eq. 5), single support's
        cubic from there to the joints' state at T, flat on [Tds, Tho] and on the toe on [Tho, T] (foot 1's
        rotation about its toe integrated by RK4 from rest at heel-off), the state at T swapped back as the
        start of double support, and the inverse dynamics of every phase."""
        n_ds, n_ss, n_toe, sub = self.problem.n_ds, self.problem.n_ss, self.problem.n_toe, self.problem.arm_substeps
        q_ds, v_minus, q_end, v_end, m_ds, d, step_time, ds_time, k, toe, share = self.fn["boundary"](x, p)
        v_plus, impulse = self._impact(q_ds, v_minus)
        single = step_time - ds_time
        flat_end = 1 - share  # heel-off, as a fraction of single support
        u_ss = ca.DM(np.linspace(0.0, 1.0, n_ss)).T
        q_s, qd_s, qdd_s, _ = self.fn["ss_kin"].map(n_ss)(q_ds, v_plus, q_end, v_end, single, toe, flat_end * u_ss)
        tau_ss, wrench = self.fn["ss_dyn"].map(n_ss)(q_s, qd_s, qdd_s, k)
        steps = (n_toe - 1) * sub
        u = np.linspace(0.0, 1.0, steps + 1)
        at = flat_end + share * ca.DM(u[:-1]).T
        run = self.fn["toe_step"].mapaccum(steps)(
            ca.DM.zeros(2), at, ca.repmat(share / steps, 1, steps), q_ds, v_plus, q_end, v_end, single, k
        )
        states = ca.horzcat(ca.DM.zeros(2), run)[:, list(range(0, steps + 1, sub))]
        u_toe = flat_end + share * ca.DM(np.linspace(0.0, 1.0, n_toe)).T
        q_t, qd_t, qdd_t = self.fn["toe_kin"].map(n_toe)(q_ds, v_plus, q_end, v_end, single, u_toe, states, k)
        tau_toe, force = self.fn["toe_dyn"].map(n_toe)(q_t, qd_t, qdd_t, k)
        position, velocity = self.fn["landing"](q_t[:, -1], qd_t[:, -1])
        landing = ca.vertcat(position[0] - d, position[1], velocity)
        perm = [int(i) for i in self.perm]
        back = np.zeros(self.sym.nq)
        back[self.kin.root_x] = 1.0
        q_0, v_0 = q_t[perm, -1] - d * ca.DM(back), qd_t[perm, -1]  # the state at T, legs swapped, moved back by d
        q, qd, qdd, m_loop = self._phase("ds", n_ds, (q_0, v_0), (q_ds, v_minus), ds_time, toe, k)
        tau_ds, r1, r2, appendix_a = self._double_support_dynamics(q, qd, qdd, k, split)
        qpos, qvel, qacc, tau = (
            ca.horzcat(*parts)
            for parts in ((q, q_s, q_t), (qd, qd_s, qd_t), (qdd, qdd_s, qdd_t), (tau_ds, tau_ss, tau_toe))
        )
        return _Step(
            qpos,
            qvel,
            qacc,
            tau,
            r1,
            r2,
            wrench,
            impulse,
            q_ds,
            v_plus,
            ca.vertcat(m_ds, m_loop.T),
            appendix_a,
            d,
            step_time,
            ds_time,
            k,
            swing=ca.horzcat(flat_end * u_ss, u_toe).T,
            toe=_Toe(force, self.fn["heel_1"].map(n_toe)(q_t), landing, share, ds_time + flat_end * single),
        )

    def _equalities(self, s: _Step, periodicity: ca.MX) -> ca.MX:
        """Eq. 10's for passive arms, scaled; with toe support the landing at T, heel_2 on its spot (cm) and
        still (m/s)."""
        rows = ca.DM(PERIODICITY_SCALE[: periodicity.numel()]) * periodicity if self.arms else periodicity
        if s.toe is None:
            return rows
        landing = ca.vertcat(s.toe.landing[:2] / HEIGHT_SCALE, s.toe.landing[2:])
        return ca.vertcat(rows, landing)

    def _criterion(self, s: _Step) -> ca.MX:
        """C (eq. 7): Simpson's rule over each phase's squared torques, per unit of step length."""
        n_ds, n_ss = self.problem.n_ds, self.problem.n_ss
        power = ca.sum1(s.tau**2)
        if s.toe is None:
            return (
                s.ds_time / (n_ds - 1) * ca.dot(ca.DM(_simpson_weights(n_ds)), power[:n_ds].T)
                + (s.step_time - s.ds_time) / (n_ss - 1) * ca.dot(ca.DM(_simpson_weights(n_ss)), power[n_ds:].T)
            ) / s.d
        n_toe, single = self.problem.n_toe, s.step_time - s.ds_time
        flat, toe = power[n_ds : n_ds + n_ss], power[n_ds + n_ss :]
        return (
            s.ds_time / (n_ds - 1) * ca.dot(ca.DM(_simpson_weights(n_ds)), power[:n_ds].T)
            + (1 - s.toe.share) * single / (n_ss - 1) * ca.dot(ca.DM(_simpson_weights(n_ss)), flat.T)
            + s.toe.share * single / (n_toe - 1) * ca.dot(ca.DM(_simpson_weights(n_toe)), toe.T)
        ) / s.d

    def _contact_rows(self, s: _Step, p: ca.MX, groups: list[tuple[str, ca.MX]]) -> None:
        """Append the reach, friction, ZMP, impulse, take-off and clearance rows to ``groups``, scaled."""
        problem = self.problem
        n_ds, n_ss = problem.n_ds, problem.n_ss
        mu, w, lp = problem.biped.limits.mu, problem.weight, self.sole_length
        groups.append(("reach", s.reach / HEIGHT_SCALE))

        def cone(fx: ca.MX, fz: ca.MX, fz_min: Any = 0.0) -> ca.MX:
            return cast(ca.MX, ca.vertcat(*friction_cone_rows(fx, fz, mu, fz_min)) / w)

        def zmp_inside(fz: ca.MX, my: ca.MX) -> ca.MX:
            return cast(ca.MX, ca.vertcat(*zmp_rows(fz, my, lp, p[PARAMETERS.index("zmp_margin")])))

        r1, r2, wrench, impulse = s.r1, s.r2, s.wrench, s.impulse
        fz_min = p[PARAMETERS.index("normal_force_min")] * w
        groups.append(
            ("friction_ds", ca.vertcat(cone(r1[0, :].T, r1[1, :].T, fz_min), cone(r2[0, :].T, r2[1, :].T, fz_min)))
        )
        groups.append(("friction_ss", cone(wrench[0, :].T, wrench[1, :].T)))
        groups.append(("zmp_ss", zmp_inside(wrench[1, :].T, wrench[2, :].T) / (w * lp)))
        mom = w * s.step_time  # impulse scale, N s
        groups.append(
            (
                "impulse",
                ca.vertcat(cone(impulse[0], impulse[1]) * w / mom, zmp_inside(impulse[1], impulse[2]) / (mom * lp)),
            )
        )
        groups.append(("takeoff", self.fn["takeoff"](s.q_ds, s.v_plus)))
        if s.toe is not None:
            force = s.toe.force
            # weighted by the toe support's share: a toe support of no duration bears nothing (the walk's optimum
            # stays feasible: at the bound 2 m/s one the toe alone could not hold the step's end in the cone)
            groups.append(("friction_toe", s.toe.share * cone(force[0, :].T, force[1, :].T)))
            groups.append(("heel_rise", s.toe.heel[0, 1:].T / HEIGHT_SCALE))
        z = self.fn["heights"].map(int(s.qpos.shape[1]))(s.qpos)  # heel_2, toe_2, toe_1
        if s.swing is None:
            frac = np.linspace(0.0, 1.0, n_ss)
            clear = p[PARAMETERS.index("clearance")] * ca.DM(4 * frac * (1 - frac))
        else:
            clear = p[PARAMETERS.index("clearance")] * 4 * s.swing * (1 - s.swing)
        groups.append(
            (
                "clearance",
                ca.vertcat(
                    z[0, n_ds:-1].T - clear[:-1], z[1, n_ds + 1 :].T - clear[1:], z[2, : n_ds - 1].T, z[0, 1:n_ds].T
                )
                / HEIGHT_SCALE,
            )
        )

    def _limit_rows(self, s: _Step, groups: list[tuple[str, ca.MX]]) -> list[tuple[int, np.ndarray]]:
        """Append the two-sided torque, joint-rate and joint-range rows to ``groups`` (lower, then upper);
        the (first row, widths) of each pair, the ranged rows of IPOPT."""
        problem, b = self.problem, self.problem.biped
        n = int(s.qpos.shape[1])
        pairs = []

        def paired(name: str, lower_rows: ca.MX, upper_rows: ca.MX, widths: np.ndarray) -> None:
            pairs.append((sum(int(rows.numel()) for _, rows in groups), np.asarray(widths, float)))
            groups.append((name, ca.vertcat(ca.vec(lower_rows), ca.vec(upper_rows))))

        tmax = ca.repmat(ca.DM(b.torque_max), 1, n)
        scale = float(b.torque_max.max())
        paired("torque", (tmax - s.tau) / scale, (tmax + s.tau) / scale, np.tile(2 * b.torque_max / scale, n))
        vmax, limited = b.limits.joint_speed_max, problem.joint_limits
        rates = s.qvel[list(limited.rates), :]
        paired("speed", (vmax - rates) / vmax, (vmax + rates) / vmax, np.full(n * len(limited.rates), 2.0))
        angles = ca.DM(limited.angles) @ s.qpos
        paired(
            "range",
            angles - ca.repmat(ca.DM(limited.lower), 1, n),
            ca.repmat(ca.DM(limited.upper), 1, n) - angles,
            np.tile(limited.upper - limited.lower, n),
        )
        return pairs

    def _periodicity(self, s: _Step, x: ca.MX) -> ca.MX:
        """Eq. 10 for passive arms: the arms at T, swapped, are the arms at 0 (empty otherwise)."""
        arms = list(self.arms)
        if not arms:
            return ca.MX(0, 1)
        arm_0 = x[self.layout.slice("arm_0")]
        s_end, sd_end = s.qpos[arms, -1], s.qvel[arms, -1]
        return ca.vertcat(s_end[1] - arm_0[0], s_end[0] - arm_0[1], sd_end[1] - arm_0[2], sd_end[0] - arm_0[3])


def transcribe(problem: GaitProblem, *, free_split: bool = False, linear_solver: str = "symbolicqr") -> Transcription:
    """The :class:`Transcription` of a problem; with ``free_split``, r2x of each double-support sample
    a variable (:class:`ProblemTranscriber`). ``linear_solver``: CasADi's solver of eq. 5's KKT system,
    ``symbolicqr`` (it expands into the SX graph of the virtual machine) or ``qr`` (it generates C)."""
    return ProblemTranscriber(problem, free_split=free_split, linear_solver=linear_solver).transcribe()
