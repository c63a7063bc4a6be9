"""A multi-step reference from one gait file: legs and arms swapped every step, shifted by d.

Within a phase the file's samples are joined by cubic Hermite pieces (values
and derivatives from qpos/qvel, and qvel/qacc), so the reference is as smooth
as the optimiser's polynomials; torques are interpolated linearly. Step k
covers [k T, (k + 1) T); odd steps swap the labels 1 <-> 2.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from armswing_mj.robot.cubic import cubic
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.physics import Physics


@dataclasses.dataclass(frozen=True)
class ReferenceSample:
    """Reference at times t (M,): qpos (M, nq), qvel (M, nv), qacc (M, nv), tau (M, nu), phase (M,), step (M,)."""

    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    tau: np.ndarray
    phase: np.ndarray
    step: np.ndarray

    def rows(self, index) -> ReferenceSample:
        """The sample at the times ``index`` selects (a slice or an index array of its rows)."""
        return ReferenceSample(*(getattr(self, f.name)[index] for f in dataclasses.fields(self)))


class Reference:
    """The periodic multi-step reference of a gait."""

    def __init__(self, gait: Gait):
        self.gait = gait
        self.physics = Physics.of(gait.arms)
        self.physics.check_gait(gait)
        self.joint_swap, self.actuator_swap = self.physics.joint_swap, self.physics.actuator_swap
        self.root_x = self.physics.qpos_index("root_x")
        self.n_ds = gait.n_ds

    def sample(self, t: np.ndarray) -> ReferenceSample:
        g = self.gait
        t = np.atleast_1d(np.asarray(t, float))
        step = np.floor(t / g.step_time + 1e-12).astype(int)
        local = np.clip(t - step * g.step_time, 0.0, g.step_time)
        qpos = np.empty((t.size, g.qpos.shape[1]))
        qvel = np.empty((t.size, g.qvel.shape[1]))
        qacc = np.empty_like(qvel)
        tau = np.empty((t.size, g.tau.shape[1]))
        phase = (local >= g.ds_time).astype(int)
        for ph, idx in ((0, np.arange(self.n_ds)), (1, np.arange(self.n_ds, len(g.t)))):
            sel = phase == ph
            if not sel.any():
                continue
            ts = g.t[idx]
            k = np.clip(np.searchsorted(ts, local[sel], side="right") - 1, 0, len(ts) - 2)
            h = ts[k + 1] - ts[k]
            s = ((local[sel] - ts[k]) / h)[:, None]
            i0, i1 = idx[k], idx[k + 1]
            h = h[:, None]
            qpos[sel] = cubic(s, h, g.qpos[i0], g.qvel[i0], g.qpos[i1], g.qvel[i1])[0]
            qvel[sel], qacc[sel] = cubic(s, h, g.qvel[i0], g.qacc[i0], g.qvel[i1], g.qacc[i1])[:2]
            tau[sel] = (1 - s) * g.tau[i0] + s * g.tau[i1]
        odd = step % 2 == 1
        qpos[odd] = qpos[odd][:, self.joint_swap]
        qvel[odd] = qvel[odd][:, self.joint_swap]
        qacc[odd] = qacc[odd][:, self.joint_swap]
        tau[odd] = tau[odd][:, self.actuator_swap]
        qpos[:, self.root_x] += step * g.step_length
        return ReferenceSample(qpos, qvel, qacc, tau, phase, step)
