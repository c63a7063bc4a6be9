"""From gait variables to the sampled motion of one step (SPEC section 2).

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

from armswing_mj.biped import Biped
from armswing_mj.dynamics import Impact, impact_map
from optim.variables import GaitLayout


def hermite(t: np.ndarray, t0: float, t1: float, p0, v0, p1, v1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic with value and slope p0, v0 at t0 and p1, v1 at t1 (eq. 7).

    t (N,), p/v (k,): returns position, velocity, acceleration, (N, k) each.
    """
    h = t1 - t0
    s = ((t - t0) / h)[:, None]
    p0, v0, p1, v1 = (np.asarray(a, float)[None] for a in (p0, v0, p1, v1))
    pos = (2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * h * v0 + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * h * v1
    vel = ((6 * s**2 - 6 * s) * p0 + (-6 * s**2 + 6 * s) * p1) / h + (3 * s**2 - 4 * s + 1) * v0 + (3 * s**2 - 2 * s) * v1
    acc = ((12 * s - 6) * p0 + (-12 * s + 6) * p1) / h**2 + ((6 * s - 4) * v0 + (6 * s - 2) * v1) / h
    return pos, vel, acc


def swap_legs(biped: Biped, qpos: np.ndarray, qvel: np.ndarray, shift: float) -> tuple[np.ndarray, np.ndarray]:
    """Relabel legs and arms (1 <-> 2) and move the base by ``shift`` in x; (N, nq), (N, nv)."""
    perm = np.arange(biped.nq)
    names = biped.joint_names
    for j, name in enumerate(names):
        if name.endswith(("_1", "_2")):
            perm[j] = names.index(name[:-1] + ("2" if name.endswith("1") else "1"))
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
    samples); step_length d (m), step_time T (s), ds_time Tds (s).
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


class StepBuilder:
    """Builds :class:`StepMotion` from a variable vector for one mode and speed."""

    def __init__(self, biped: Biped, layout: GaitLayout, speed: float, *, n_ds: int = 11, n_ss: int = 31):
        if layout.mode != biped.mode:
            raise ValueError(f"layout mode {layout.mode!r} does not match the model's {biped.mode!r}")
        if layout.mode == "passive":
            raise NotImplementedError("passive arms (eq. 9 integration) are not implemented yet: see issue 4")
        if n_ds < 3 or n_ss < 3 or n_ds % 2 == 0 or n_ss % 2 == 0:
            raise ValueError(f"sample counts must be odd and >= 3 (Simpson's rule); got n_ds={n_ds}, n_ss={n_ss}")
        self.biped, self.layout, self.speed = biped, layout, float(speed)
        self.n_ds, self.n_ss = n_ds, n_ss
        kin = biped.kin
        self.free = np.array([biped.index(j) for j in layout.joints_free], dtype=int)
        self.ds_interp = np.array([kin.root_pitch] + list(self.free), dtype=int)
        self.ss_interp = np.array([biped.index(j) for j in biped.joint_names if not j.startswith("root")], dtype=int)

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

    def build(self, x: np.ndarray) -> StepMotion:
        b, kin, lay = self.biped, self.biped.kin, self.layout
        x = lay.check(x)
        d = float(x[lay.slice("step_length")][0])
        ratio = float(x[lay.slice("ds_ratio")][0])
        step_time = d / self.speed
        ds_time = ratio * step_time
        toe_2_x = -(d - b.geometry.sole_length)
        q_end, v_end, m_end = self._boundary(x, "q_end", "v_end", "heel_2", d, flat_velocity=True)
        q_ds, v_minus, m_ds = self._boundary(x, "q_ds", "v_ds", "toe_2", toe_2_x, flat_velocity=False)
        impact = impact_map(b, q_ds[0], v_minus[0])
        q_0, v_0 = swap_legs(b, q_end, v_end, -d)

        # double support
        t_ds = np.linspace(0.0, ds_time, self.n_ds)
        idx = self.ds_interp
        p, v, a = hermite(t_ds, 0.0, ds_time, q_0[0, idx], v_0[0, idx], q_ds[0, idx], v_minus[0, idx])
        qpos = np.zeros((self.n_ds, b.nq))
        qpos[:, idx] = p
        qpos = kin.place_on_site(qpos, "heel_1", 0.0)
        qpos, m_loop = kin.close_leg_2(qpos, "toe_2", toe_2_x)
        qpos = kin.place_on_site(qpos, "heel_1", 0.0)
        qvel = np.zeros((self.n_ds, b.nv))
        qacc = np.zeros((self.n_ds, b.nv))
        qvel[:, idx] = v
        qacc[:, idx] = a
        dep = kin.dependent_dofs(flat_foot_1=False, site_2="toe_2")
        frames = kin.frames(qpos)
        rows, _ = kin.constraint_rows(frames, None, flat_foot_1=False, site_2="toe_2")
        qvel = kin.complete(rows, qvel, dep)
        _, bias = kin.constraint_rows(frames, qvel, flat_foot_1=False, site_2="toe_2")
        qacc = kin.complete(rows, qacc, dep, rhs=-bias)
        ds = (qpos, qvel, qacc)

        # single support
        t_ss = np.linspace(ds_time, step_time, self.n_ss)
        idx = self.ss_interp
        p, v, a = hermite(t_ss, ds_time, step_time, q_ds[0, idx], impact.qvel_plus[idx], q_end[0, idx], v_end[0, idx])
        qpos = np.zeros((self.n_ss, b.nq))
        qpos[:, idx] = p
        qpos = kin.place_single_support(qpos)
        qvel = np.zeros((self.n_ss, b.nv))
        qacc = np.zeros((self.n_ss, b.nv))
        qvel[:, idx] = v
        qacc[:, idx] = a
        dep = kin.dependent_dofs(flat_foot_1=True, site_2=None)
        frames = kin.frames(qpos)
        rows, _ = kin.constraint_rows(frames, None, flat_foot_1=True, site_2=None)
        qvel = kin.complete(rows, qvel, dep)
        _, bias = kin.constraint_rows(frames, qvel, flat_foot_1=True, site_2=None)
        qacc = kin.complete(rows, qacc, dep, rhs=-bias)

        return StepMotion(
            t=np.concatenate([t_ds, t_ss]),
            phase=np.concatenate([np.zeros(self.n_ds, int), np.ones(self.n_ss, int)]),
            qpos=np.concatenate([ds[0], qpos]), qvel=np.concatenate([ds[1], qvel]), qacc=np.concatenate([ds[2], qacc]),
            n_ds=self.n_ds, impact=impact, reach=np.concatenate([m_end, m_ds, m_loop]),
            step_length=d, step_time=step_time, ds_time=ds_time)
