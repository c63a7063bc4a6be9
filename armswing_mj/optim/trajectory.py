"""From gait variables to the sampled motion of one step (docs/spec.md section 2).

Double support [0, Tds]: root_pitch, hip_1, knee_1, ankle_1, hip_2 (and
active shoulders) are cubic in time between the state at 0 and the state just
before the impact; knee_2 and ankle_2 close the loop to toe_2, the base keeps
heel_1 at x = 0; velocities and accelerations satisfy the differentiated loop
closure. The toe impact maps the velocities (eq. 5). Single support [Tds, T]:
every joint is cubic between the post-impact state and the state at T, foot 1
stays flat. The state at 0 is the state at T with legs and arms swapped and
shifted back by d.

Samples: ``n_ds`` uniform points on [0, Tds] and ``n_ss`` on [Tds, T], both
ends included, so the impact instant appears twice (last DS, first SS sample).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from armswing_mj.optim.passive_arms import rk4
from armswing_mj.optim.variables import GaitLayout
from armswing_mj.robot.biped import Biped
from armswing_mj.robot.cubic import hermite
from armswing_mj.robot.dynamics import Impact, impact_map


def swap_legs(biped: Biped, qpos: np.ndarray, qvel: np.ndarray, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """Relabel legs and arms (1 <-> 2) and move the base by ``shift`` in x; (N, nq), (N, nv)."""
    perm = biped.joint_swap
    q = np.array(np.atleast_2d(qpos)[:, perm])
    v = np.array(np.atleast_2d(qvel)[:, perm])
    q[:, biped.kin.root_x] += shift
    return q, v


@dataclasses.dataclass(frozen=True)
class StepMotion:
    """Sampled motion of one step.

    t (N,) s; phase (N,) 0 = double, 1 = single support; qpos (N, nq), qvel,
    qacc (N, nv); n_ds: DS sample count; impact: the toe impact (pre-impact
    velocity = qvel[n_ds - 1], post = qvel[n_ds]); reach: (4 + n_ds,) loop
    closure margins in m (>= 0 when every loop closes: state at T, at Tds, DS
    samples); step_length d (m), step_time T (s), ds_time Tds (s); stiffness:
    shoulder spring (N m/rad); arm_periodicity: (4,) eq. 10 residual of passive
    arms, swapped arm angles (rad) and rates (rad/s) at T minus those at 0
    (empty for other modes).
    """

    t: np.ndarray
    phase: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    n_ds: int
    impact: Impact
    reach: np.ndarray
    step_length: float
    step_time: float
    ds_time: float
    stiffness: float
    arm_periodicity: np.ndarray


class StepBuilder:
    """Builds :class:`StepMotion` from a variable vector for one mode and speed.

    Passive arms are integrated (eq. 9, :mod:`armswing_mj.optim.passive_arms`) by RK4 with
    ``arm_substeps`` steps per sample interval.
    """

    def __init__(self, biped: Biped, layout: GaitLayout, speed: float, *, n_ds: int = 11, n_ss: int = 31,
                 arm_substeps: int = 4):
        if layout.arms.mode != biped.mode:
            raise ValueError(f"layout mode {layout.mode!r} does not match the model's {biped.mode!r}")
        if n_ds < 3 or n_ss < 3 or n_ds % 2 == 0 or n_ss % 2 == 0:
            raise ValueError(f"sample counts must be odd and >= 3 (Simpson's rule); got n_ds={n_ds}, n_ss={n_ss}")
        self.biped, self.layout, self.speed = biped, layout, float(speed)
        self.n_ds, self.n_ss, self.arm_substeps = n_ds, n_ss, arm_substeps
        kin = biped.kin
        self.free = biped.dofs(layout.joints_free)
        self.ds_interp = np.array([kin.root_pitch] + list(self.free), dtype=int)
        self.arms = biped.passive_arms
        self.ss_interp = np.array([i for i in biped.joints if i not in set(self.arms)], dtype=int)
        if self.arms.size:
            self.pendulum = biped.arm
            self.shoulder_body = biped.model.body("arm_1").id

    def stiffness(self, x: np.ndarray) -> float:
        """Shoulder stiffness of a variable vector (the variable if free, else the model's)."""
        return float(x[self.layout.slice("stiffness")][0]) if self.layout.arms.free else self.layout.arms.stiffness

    def _boundary(self, x: np.ndarray, group_q: str, group_v: str, site_2: str, target_x: float, flat_velocity: bool):
        """State with foot 1 flat at heel x = 0 and foot-2 ``site_2`` at (target_x, 0)."""
        b, kin, lay = self.biped, self.biped.kin, self.layout
        q = np.zeros((1, b.nq))
        q[0, self.free] = x[lay.slice(group_q)]
        q = kin.place_single_support(q)
        q, margin = kin.close_leg_2(q, site_2, target_x)
        v = np.zeros((1, b.nv))
        vv = x[lay.slice(group_v)]
        if flat_velocity:
            v[0, self.free] = vv
        else:
            v[0, self.ds_interp] = vv
        frames = kin.frames(q)
        rows, _ = kin.constraint_rows(frames, None, flat_foot_1=flat_velocity, site_2=site_2)
        v = kin.complete(rows, v, kin.dependent_dofs(flat_foot_1=flat_velocity, site_2=site_2))
        return q, v, margin

    def _phase_motion(self, t, t0, t1, start, end, idx, *, double: bool, toe_2_x: float = 0.0):
        """qpos, qvel, qacc (len(t), n) of one phase: the ``idx`` coordinates cubic between the
        ``start`` and ``end`` (qpos, qvel) pairs, the others from the phase's contacts."""
        b, kin = self.biped, self.biped.kin
        p, v, a = hermite(t, t0, t1, start[0][idx], start[1][idx], end[0][idx], end[1][idx])
        qpos = np.zeros((len(t), b.nq))
        qvel = np.zeros((len(t), b.nv))
        qacc = np.zeros((len(t), b.nv))
        qpos[:, idx], qvel[:, idx], qacc[:, idx] = p, v, a
        margin = np.zeros(0)
        if double:
            qpos = kin.place_on_site(qpos, "heel_1", 0.0)
            qpos, margin = kin.close_leg_2(qpos, "toe_2", toe_2_x)
            qpos = kin.place_on_site(qpos, "heel_1", 0.0)
            flat, site_2 = False, "toe_2"
        else:
            qpos = kin.place_single_support(qpos)
            flat, site_2 = True, None
        dep = kin.dependent_dofs(flat_foot_1=flat, site_2=site_2)
        frames = kin.frames(qpos)
        rows, _ = kin.constraint_rows(frames, None, flat_foot_1=flat, site_2=site_2)
        qvel = kin.complete(rows, qvel, dep)
        _, bias = kin.constraint_rows(frames, qvel, flat_foot_1=flat, site_2=site_2)
        qacc = kin.complete(rows, qacc, dep, rhs=-bias)
        return qpos, qvel, qacc, margin

    def _swing_arms(self, motion, s0, sd0, h, stiffness):
        """Integrate passive arms over a phase sampled at steps and midpoints; fill their entries
        of the motion at the step points (every second row). Returns the step-point motion."""
        qpos, qvel, qacc = motion
        kin, pitch = self.biped.kin, self.biped.kin.root_pitch
        frames = kin.frames(qpos)
        offset = np.zeros(2)
        shoulder = np.einsum("nij,nj->ni", kin.jacobian(frames, self.shoulder_body, offset), qacc) \
            + kin.jacdot_qvel(frames, qvel, self.shoulder_body, offset)
        s, sd = rk4(self.pendulum, h, qpos[:, pitch], qacc[:, pitch], shoulder, s0, sd0, stiffness)
        qpos, qvel, qacc, shoulder = qpos[::2].copy(), qvel[::2].copy(), qacc[::2].copy(), shoulder[::2]
        qpos[:, self.arms], qvel[:, self.arms] = s, sd
        qacc[:, self.arms] = self.pendulum.acceleration(s, qpos[:, pitch], qacc[:, pitch], shoulder, stiffness)
        return qpos, qvel, qacc

    def build(self, x: np.ndarray) -> StepMotion:
        b, lay = self.biped, self.layout
        x = lay.check(x)
        d = float(x[lay.slice("step_length")][0])
        ratio = float(x[lay.slice("ds_ratio")][0])
        k = self.stiffness(x)
        step_time = d / self.speed
        ds_time = ratio * step_time
        toe_2_x = -(d - b.sole_length)
        q_end, v_end, m_end = self._boundary(x, "q_end", "v_end", "heel_2", d, flat_velocity=True)
        q_ds, v_minus, m_ds = self._boundary(x, "q_ds", "v_ds", "toe_2", toe_2_x, flat_velocity=False)
        q_0, v_0 = swap_legs(b, q_end, v_end, -d)
        passive = self.arms.size > 0
        sub = self.arm_substeps
        # double support; passive arms need the motion at RK4 steps and midpoints
        t_ds = np.linspace(0.0, ds_time, self.n_ds)
        t_eval = np.linspace(0.0, ds_time, (self.n_ds - 1) * 2 * sub + 1) if passive else t_ds
        ds = self._phase_motion(t_eval, 0.0, ds_time, (q_0[0], v_0[0]), (q_ds[0], v_minus[0]), self.ds_interp,
                                double=True, toe_2_x=toe_2_x)
        m_loop = ds[3][::2 * sub] if passive else ds[3]
        ds = ds[:3]
        periodicity = np.zeros(0)
        if passive:
            arm_0 = x[lay.slice("arm_0")]
            ds = self._swing_arms(ds, arm_0[:2], arm_0[2:], ds_time / ((self.n_ds - 1) * sub), k)
            q_ds[0, self.arms], v_minus[0, self.arms] = ds[0][-1, self.arms], ds[1][-1, self.arms]
            ds = tuple(a[::sub] for a in ds)
        impact = impact_map(b, q_ds[0], v_minus[0])
        # single support
        t_ss = np.linspace(ds_time, step_time, self.n_ss)
        t_eval = np.linspace(ds_time, step_time, (self.n_ss - 1) * 2 * sub + 1) if passive else t_ss
        ss = self._phase_motion(t_eval, ds_time, step_time, (q_ds[0], impact.qvel_plus), (q_end[0], v_end[0]),
                                self.ss_interp, double=False)[:3]
        if passive:
            ss = self._swing_arms(ss, q_ds[0, self.arms], impact.qvel_plus[self.arms],
                                  (step_time - ds_time) / ((self.n_ss - 1) * sub), k)
            ss = tuple(a[::sub] for a in ss)
            s_end, sd_end = ss[0][-1, self.arms], ss[1][-1, self.arms]
            arm_0 = x[lay.slice("arm_0")]
            periodicity = np.concatenate([s_end[::-1] - arm_0[:2], sd_end[::-1] - arm_0[2:]])
        return StepMotion(
            t=np.concatenate([t_ds, t_ss]),
            phase=np.concatenate([np.zeros(self.n_ds, int), np.ones(self.n_ss, int)]),
            qpos=np.concatenate([ds[0], ss[0]]), qvel=np.concatenate([ds[1], ss[1]]), qacc=np.concatenate([ds[2], ss[2]]),
            n_ds=self.n_ds, impact=impact, reach=np.concatenate([m_end, m_ds, m_loop]),
            step_length=d, step_time=step_time, ds_time=ds_time, stiffness=k, arm_periodicity=periodicity)
