"""The laws an optimal step obeys, evaluated with MuJoCo from its samples alone (docs/spec.md sections 2-4).

One judge for the solver's verdict (:func:`armswing_mj.optim.solver.solve`) and for the committed
gait files (``tests/test_gaits.py``): nothing here reads the optimiser's formulation. Every
read-out is MuJoCo's: ``mj_inverse`` (eq. 1), ``site_xpos`` and ``mj_jacSite`` (the contacts),
``mj_jacBody`` (the flat foot), ``mj_fullM`` (the toe impact, eq. 5).

Equalities (each a worst residual against a tolerance, in its unit):

================  ====================================================================  ==========
law               what holds                                                            tolerance
================  ====================================================================  ==========
contact_ds        heel_1 at (0, 0), toe_2 at (-(d - Lp), 0), both still, DS samples        1e-6 m, m/s
contact_ss        heel_1 at (0, 0), toe_1 at (Lp, 0), both still, foot 1 flat, SS          1e-6 m, m/s
contact_toe       toe_1 at (Lp, 0) and still, toe support (heel-off); with eq_1 and no      1e-6 m, m/s
                  moment in grf, the ZMP at the toe
landing           heel_2 at (d, 0) and still at T                                           1e-6 m, m/s
periodicity       the state at T with legs and arms swapped, moved back by d, is the        1e-6 rad, 1e-5 rad/s
                  state at 0 (eq. 10 for passive arms, by construction otherwise)
impact            the post-impact velocity and impulse solve eq. 5's KKT system             1e-8 (m/s, N s)
eq_1              mj_inverse(q, qd, qdd) = B tau + J_c^T grf, relative to |mj_inverse|      1e-8
================  ====================================================================  ==========

Inequalities, scaled as the optimiser's rows (forces by m g, moments by m g Lp, impulses by
m g T, torques by the largest limit, rates by their limit, heights in cm; :data:`HEIGHT_SCALE`),
feasible where >= 0: ``friction_ds`` (with the least normal force), ``friction_ss``, ``zmp_ss`` (with
the ZMP margin), ``impulse``, ``takeoff``, ``clearance``, ``torque``, ``speed``, ``range``; with toe
support ``friction_toe`` and ``heel_rise`` (heel_1 at or above the floor after heel-off).
"""

from __future__ import annotations

import dataclasses
from typing import Protocol, cast

import mujoco
import numpy as np
import scipy.integrate

from armswing_mj.robot.dynamics import friction_cone_rows, zmp_rows
from armswing_mj.robot.params import HEIGHT_SCALE, GaitLimits
from armswing_mj.robot.phases import CONTACTS, GaitStructure, Hold, Phase, floor_spot
from armswing_mj.robot.physics import swap_permutation

#: Tolerances of the equality laws: (position or first, rate or second), in the units of the table above.
TOLERANCES: dict[str, float | tuple[float, float]] = {
    "contact_ds": 1e-6,
    "contact_ss": 1e-6,
    "contact_toe": 1e-6,
    "landing": 1e-6,
    "periodicity": (1e-6, 1e-5),
    "impact": 1e-8,
    "eq_1": 1e-8,
}


class Step(Protocol):
    """What the laws read of a step: a gait file's :class:`armswing_mj.robot.gaitfile.Gait` or the
    optimiser's :class:`armswing_mj.optim.evaluation.Motion`. t (N,) s; phase (N,) 0 = DS, 1 = SS;
    qpos (N, nq); qvel, qacc (N, nv); tau (N, nu) N m; grf (N, 6) as the gait file; impulse (3,) N s;
    step_length d (m); step_time T, ds_time Tds (s); n_ds the double-support samples; structure its phases
    and their contacts (:class:`armswing_mj.robot.phases.GaitStructure`), which the contact laws read."""

    @property
    def t(self) -> np.ndarray: ...

    @property
    def phase(self) -> np.ndarray: ...

    @property
    def qpos(self) -> np.ndarray: ...

    @property
    def qvel(self) -> np.ndarray: ...

    @property
    def qacc(self) -> np.ndarray: ...

    @property
    def tau(self) -> np.ndarray: ...

    @property
    def grf(self) -> np.ndarray: ...

    @property
    def impulse(self) -> np.ndarray: ...

    @property
    def step_length(self) -> float: ...

    @property
    def step_time(self) -> float: ...

    @property
    def ds_time(self) -> float: ...

    @property
    def n_ds(self) -> int: ...

    @property
    def structure(self) -> GaitStructure: ...


@dataclasses.dataclass(frozen=True)
class LawReport:
    """residuals: worst residual of each equality law; violations: largest scaled violation,
    max(0, -row), of each inequality group; criterion: C recomputed from tau and t (Simpson's rule
    on each phase, N^2 m s)."""

    residuals: dict[str, float]
    violations: dict[str, float]
    criterion: float

    def failed(self) -> dict[str, float]:
        """The equality laws over their tolerance (the rate tolerance for periodicity's rates)."""
        out = {}
        for name, value in self.residuals.items():
            key = name.removesuffix("_rate")
            tol = TOLERANCES[key]
            tol = (tol[1] if name.endswith("_rate") else tol[0]) if isinstance(tol, tuple) else tol
            if not value <= tol:
                out[name] = value
        return out

    @property
    def violation(self) -> float:
        """Largest scaled violation of the inequalities."""
        return max(self.violations.values(), default=0.0)

    def summary(self) -> dict[str, dict[str, float]]:
        """JSON-ready: the residuals and violations."""
        return {"residuals": dict(self.residuals), "violations": dict(self.violations)}


class Judge:
    """MuJoCo read-outs of a model (contacts and constraints off) for :func:`check`.

    Args:
      model: the model of the step's arm configuration, with its shoulder spring set (this switches its
        contacts and constraints off: pass a copy that is the judge's alone, or one already so).
      limits: the limits the step must keep (mu, clearance, ZMP margin, least double-support force,
        joint ranges and rates). torque_max: (nu,) N m.
    """

    def __init__(self, model: mujoco.MjModel, limits: GaitLimits, torque_max: np.ndarray):
        self.model = model
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        self.data = mujoco.MjData(model)
        self.limits, self.torque_max = limits, np.asarray(torque_max, float)
        names = [model.joint(j).name for j in range(model.njnt)]
        self.names = names
        self.swap = swap_permutation(names)
        self.root_x = names.index("root_x")
        self.sites = {n: model.site(n).id for n in CONTACTS}
        self.foot_1 = model.body("foot_1").id
        self.B = np.zeros((model.nv, model.nu))
        for a in range(model.nu):
            self.B[model.jnt_dofadr[model.actuator_trnid[a, 0]], a] = model.actuator_gear[a, 0]
        heel, toe = (model.site_pos[self.sites[n]] for n in ("heel_1", "toe_1"))
        self.sole_length = float(np.linalg.norm(toe - heel))
        self.weight = float(-model.opt.gravity[2] * model.body_subtreemass[0])
        actuated = {int(model.actuator_trnid[a, 0]) for a in range(model.nu)}
        passive = {n for j, n in enumerate(names) if n.startswith("shoulder") and j not in actuated}
        self.joint_limits = limits.joint_limits(names, passive)

    def _at(self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> mujoco.MjData:
        d = self.data
        d.qpos[:], d.qvel[:], d.qacc[:] = qpos, qvel, qacc
        mujoco.mj_inverse(self.model, d)
        return d

    def _site(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (2,), Jacobian (2, nv)) of a site at the present data."""
        jac = np.zeros((3, self.model.nv))
        sid = self.sites[name]
        mujoco.mj_jacSite(self.model, self.data, jac, None, sid)
        return self.data.site_xpos[sid][[0, 2]].copy(), jac[[0, 2]]

    def _foot_1(self) -> tuple[float, np.ndarray]:
        """(pitch (rad), rotation row (nv,)) of foot 1 at the present data."""
        jac = np.zeros((3, self.model.nv))
        mujoco.mj_jacBody(self.model, self.data, None, jac, self.foot_1)
        mat = self.data.xmat[self.foot_1].reshape(3, 3)
        return float(np.arctan2(mat[0, 2], mat[0, 0])), jac[1]

    def _flat_row(self, foot: int) -> np.ndarray:
        """The rotation row (nv,) of a foot held flat: foot 1's (no gait structure holds the rear foot flat)."""
        if foot != 1:
            raise ValueError(f"only foot 1 can be held flat; got foot {foot}")
        return self._foot_1()[1]

    def check(self, s: Step) -> LawReport:
        """Every law of the module at the samples of the step ``s``."""
        lp, d_len, n = self.sole_length, s.step_length, len(s.t)
        contact = {f"contact_{spec.phase.short}": 0.0 for spec in s.structure.phases}
        eq_1, z = 0.0, {name: np.zeros(n) for name in ("heel_2", "toe_2", "toe_1", "heel_1")}
        for i in range(n):
            d = self._at(s.qpos[i], s.qvel[i], s.qacc[i])
            sites = {name: self._site(name) for name in self.sites}
            for name, heights in z.items():
                heights[i] = sites[name][0][1]
            spec = s.structure.spec(Phase(s.phase[i]))
            targets = {name: (floor_spot(name, d_len, lp), 0.0) for name in spec.pinned}
            rhs = self.B @ s.tau[i] + self._reactions(spec.holds, sites, s.grf[i])
            extra = abs(self._foot_1()[0]) if spec.holds[0] is Hold.FLAT else 0.0
            worst = max(
                max(np.abs(sites[k][0] - t).max(), np.abs(sites[k][1] @ s.qvel[i]).max()) for k, t in targets.items()
            )
            key = f"contact_{Phase(s.phase[i]).short}"
            contact[key] = float(max(contact[key], worst, extra))
            lhs = d.qfrc_inverse
            eq_1 = max(eq_1, float(np.linalg.norm(lhs - rhs) / max(float(np.linalg.norm(lhs)), 1e-12)))
        self._at(s.qpos[-1], s.qvel[-1], s.qacc[-1])
        touching = s.structure.phases[-1].point  # lands without impact at T
        at, jac = self._site(touching)
        landing = max(np.abs(at - (floor_spot(touching, d_len, lp), 0.0)).max(), np.abs(jac @ s.qvel[-1]).max())
        q_end, v_end = s.qpos[-1][self.swap].copy(), s.qvel[-1][self.swap]
        q_end[self.root_x] -= d_len
        impact, takeoff = self._impact(s)
        residuals = {
            **contact,
            "landing": float(landing),
            "periodicity": float(np.abs(q_end - s.qpos[0]).max()),
            "periodicity_rate": float(np.abs(v_end - s.qvel[0]).max()),
            "impact": impact,
            "eq_1": eq_1,
        }
        rows = self._rows(s, z, takeoff)
        power = np.sum(s.tau**2, axis=1)
        phases = [spec.phase for spec in s.structure.phases]
        criterion = sum(float(scipy.integrate.simpson(power[s.phase == p], x=s.t[s.phase == p])) for p in phases)
        violations = {k: float(max(0.0, -r.min())) if r.size else 0.0 for k, r in rows.items()}
        return LawReport(residuals=residuals, violations=violations, criterion=criterion / d_len)

    def _reactions(
        self, holds: tuple[Hold, Hold], sites: dict[str, tuple[np.ndarray, np.ndarray]], grf: np.ndarray
    ) -> np.ndarray:
        """J_c^T grf (nv,) of the contacts ``holds`` at the present data: each foot's force (fx, fz) at its
        pivot and, held flat, its moment my (the gait file's columns, foot 1's then foot 2's)."""
        out = np.zeros(self.model.nv)
        for foot, hold in enumerate(holds, start=1):
            pivot, cols = hold.pivot(foot), grf[3 * (foot - 1) : 3 * foot]
            if pivot is not None:
                out += sites[pivot][1].T @ cols[:2]
            if hold is Hold.FLAT:
                out += self._flat_row(foot) * cols[2]
        return out

    def _constraint_rows(self, holds: tuple[Hold, Hold]) -> np.ndarray:
        """The velocity constraint rows (m, nv) of the contacts ``holds`` at the present data: each foot's
        pivot still, foot 1 not rotating if flat."""
        rows = []
        for foot, hold in enumerate(holds, start=1):
            pivot = hold.pivot(foot)
            if pivot is not None:
                rows.append(self._site(pivot)[1])
            if hold is Hold.FLAT:
                rows.append(self._flat_row(foot)[None, :])
        return np.vstack(rows)

    def _impact(self, s: Step) -> tuple[float, np.ndarray]:
        """(worst residual of eq. 5's solution, the vertical velocities just after the impact of the points
        off the floor then: the rear foot's)."""
        m, n_ds, nv = self.model, s.n_ds, self.model.nv
        after = s.structure.following(s.structure.spec(Phase.DOUBLE))
        self._at(s.qpos[n_ds - 1], s.qvel[n_ds - 1], s.qacc[n_ds - 1])
        big_d = np.zeros((nv, nv))
        mujoco.mj_fullM(m, self.data, big_d)
        j1 = self._constraint_rows(after.holds)
        k = j1.shape[0]
        kkt = np.block([[big_d, -j1.T], [j1, np.zeros((k, k))]])
        sol = np.linalg.solve(kkt, np.concatenate([big_d @ s.qvel[n_ds - 1], np.zeros(k)]))
        residual = max(
            np.abs(sol[:nv] - s.qvel[n_ds]).max(),
            np.abs(sol[nv:] - s.impulse).max(),
            np.abs(s.qpos[n_ds] - s.qpos[n_ds - 1]).max(),
        )
        takeoff = np.array([self._site(name)[1][1] @ s.qvel[n_ds] for name in after.off])
        return float(residual), takeoff

    def _rows(self, s: Step, z: dict[str, np.ndarray], takeoff: np.ndarray) -> dict[str, np.ndarray]:
        """The inequality rows, scaled as the optimiser's."""
        lim, lp, w = self.limits, self.sole_length, self.weight
        ds, ss, n_ds = s.phase == Phase.DOUBLE, s.phase == Phase.SINGLE, s.n_ds
        toe, swing = s.phase == Phase.TOE, s.phase != Phase.DOUBLE
        mu, fz_min = lim.mu, lim.normal_force_min * w

        def cone(fx: np.ndarray, fz: np.ndarray, least: float = 0.0) -> np.ndarray:
            return cast(np.ndarray, np.concatenate(friction_cone_rows(fx, fz, mu, least)) / w)

        def zmp_inside(fz: np.ndarray, my: np.ndarray) -> np.ndarray:
            return np.concatenate(zmp_rows(fz, my, lp, lim.zmp_margin))

        g, imp, mom = s.grf, np.asarray(s.impulse, float), w * s.step_time
        frac = (s.t[swing] - s.ds_time) / (s.step_time - s.ds_time)
        clear = lim.clearance * 4 * frac * (1 - frac)
        tmax, vmax = self.torque_max, lim.joint_speed_max
        limited = self.joint_limits
        q, qd = s.qpos @ limited.angles.T, s.qvel[:, list(limited.rates)]
        lower, upper = limited.lower, limited.upper
        toe_rows = {}
        if toe.any():  # heel-off: the toe's force in its cone (weighted by the toe support's share of single
            # support, as the optimiser's rows: a toe support of no duration bears nothing), the heel at or
            # above the floor after heel-off
            share = (s.step_time - s.t[toe][0]) / (s.step_time - s.ds_time)
            toe_rows = {
                "friction_toe": share * cone(g[toe, 0], g[toe, 1]),
                "heel_rise": z["heel_1"][toe][1:] / HEIGHT_SCALE,
            }
        return toe_rows | {
            "friction_ds": np.concatenate([cone(g[ds, 0], g[ds, 1], fz_min), cone(g[ds, 3], g[ds, 4], fz_min)]),
            "friction_ss": cone(g[ss, 0], g[ss, 1]),
            "zmp_ss": zmp_inside(g[ss, 1], g[ss, 2]) / (w * lp),
            "impulse": np.concatenate([cone(imp[:1], imp[1:2]) * w / mom, zmp_inside(imp[1:2], imp[2:3]) / (mom * lp)]),
            "takeoff": takeoff,
            "clearance": np.concatenate(
                [
                    z["heel_2"][n_ds:-1] - clear[:-1],
                    z["toe_2"][n_ds + 1 :] - clear[1:],
                    z["toe_1"][: n_ds - 1],
                    z["heel_2"][1:n_ds],
                ]
            )
            / HEIGHT_SCALE,
            "torque": (tmax - np.abs(s.tau)).ravel() / tmax.max(),
            "speed": (vmax - np.abs(qd)).ravel() / vmax,
            "range": np.concatenate([(q - lower).ravel(), (upper - q).ravel()]),
        }
