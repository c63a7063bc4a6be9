"""A multi-step reference from one gait file: legs and arms swapped every step, shifted by d.

Within a phase the file's samples are joined by cubic Hermite pieces (values
and derivatives from qpos/qvel, and qvel/qacc), so the reference is as smooth
as the optimiser's polynomials; torques are interpolated linearly. Step k
covers [k T, (k + 1) T); odd steps swap the labels 1 <-> 2.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from armswing_mj.robot.cubic import cubic_position, cubic_velocity, cubic_weights
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.phases import Phase
from armswing_mj.robot.physics import Physics


@dataclasses.dataclass(frozen=True)
class ReferenceSample:
    """Reference at times t (M,): qpos (M, nq), qvel (M, nv), qacc (M, nv; None if not asked for), tau (M, nu),
    phase (M,), step (M,)."""

    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray | None
    tau: np.ndarray
    phase: np.ndarray
    step: np.ndarray

    def rows(self, index) -> ReferenceSample:
        """The sample at the times ``index`` selects (a slice or an index array of its rows)."""
        return ReferenceSample(
            *(None if (v := getattr(self, f.name)) is None else v[index] for f in dataclasses.fields(self))
        )


class Reference:
    """The periodic multi-step reference of a gait."""

    def __init__(self, gait: Gait):
        self.gait = gait
        self.physics = Physics.of(gait.arms)
        self.physics.check_gait(gait)
        self.joint_swap, self.actuator_swap = self.physics.joint_swap, self.physics.actuator_swap
        self.root_x = self.physics.qpos_index("root_x")
        self.n_ds = gait.n_ds
        # the samples as they are, then with the labels swapped (odd steps): rows i and i + len(t)
        self._qpos, self._qvel, self._qacc = (
            np.concatenate([a, a[:, self.joint_swap]]) for a in (gait.qpos, gait.qvel, gait.qacc)
        )
        self._tau = np.concatenate([gait.tau, gait.tau[:, self.actuator_swap]])

    def sample(self, t: np.ndarray, *, accelerations: bool = True) -> ReferenceSample:
        """The reference at times t (M,) s from the gait's start; its qacc only if ``accelerations``."""
        g = self.gait
        t = np.atleast_1d(np.asarray(t, float))
        if t.size == 1:
            return self._sample_one(float(t[0]), accelerations)
        step = np.floor(t / g.step_time + 1e-12).astype(int)
        local = np.clip(t - step * g.step_time, 0.0, g.step_time)
        qpos = np.empty((t.size, g.qpos.shape[1]))
        qvel = np.empty((t.size, g.qvel.shape[1]))
        qacc = np.empty_like(qvel) if accelerations else None
        tau = np.empty((t.size, g.tau.shape[1]))
        phase = (local >= g.ds_time).astype(int)
        swapped = (step % 2 == 1) * len(g.t)  # odd steps read the swapped rows
        for ph, idx in ((0, np.arange(self.n_ds)), (1, np.arange(self.n_ds, len(g.t)))):
            sel = phase == ph
            if not sel.any():
                continue
            ts = g.t[idx]
            k = np.clip(np.searchsorted(ts, local[sel], side="right") - 1, 0, len(ts) - 2)
            h = ts[k + 1] - ts[k]
            s = ((local[sel] - ts[k]) / h)[:, None]
            i0, i1 = idx[k] + swapped[sel], idx[k + 1] + swapped[sel]
            h = h[:, None]
            v0, v1 = self._qvel[i0], self._qvel[i1]
            qpos[sel] = cubic_position(s, h, self._qpos[i0], v0, self._qpos[i1], v1)
            ends = (v0, self._qacc[i0], v1, self._qacc[i1])
            qvel[sel] = cubic_position(s, h, *ends)
            if accelerations:
                qacc[sel] = cubic_velocity(s, h, *ends)
            tau[sel] = (1 - s) * self._tau[i0] + s * self._tau[i1]
        qpos[:, self.root_x] += step * g.step_length
        return ReferenceSample(qpos, qvel, qacc, tau, phase, step)

    def _sample_one(self, t: float, accelerations: bool) -> ReferenceSample:
        """:meth:`sample` at one time (a controller's every period), the same cubic without its
        masks: one interval's cubic on (nq,) rows by :func:`~armswing_mj.robot.cubic.cubic_weights`,
        equal to a few units in the last place (numpy's array kernels order the operations by the
        CPU's vector width; tests/test_replay.py states the tolerance)."""
        g = self.gait
        step = int(np.floor(t / g.step_time + 1e-12))
        local = min(max(t - step * g.step_time, 0.0), g.step_time)
        phase = int(local >= g.ds_time)
        first, last = (0, self.n_ds) if phase == Phase.DOUBLE else (self.n_ds, len(g.t))
        ts = g.t[first:last]
        k = min(max(int(np.searchsorted(ts, local, side="right")) - 1, 0), len(ts) - 2)
        h = ts[k + 1] - ts[k]
        s = (local - ts[k]) / h
        a = first + k + (len(g.t) if step % 2 else 0)
        b = a + 1
        (p0, p1, p2, p3), (d0, d1, d2, d3) = cubic_weights(s, h)
        v0, v1, a0, a1 = self._qvel[a], self._qvel[b], self._qacc[a], self._qacc[b]
        qpos = p0 * self._qpos[a] + p1 * v0 + p2 * self._qpos[b] + p3 * v1
        qvel = p0 * v0 + p1 * a0 + p2 * v1 + p3 * a1
        qacc = ((d0 * v0 + d2 * v1) / h + d1 * a0 + d3 * a1)[None] if accelerations else None
        tau = (1 - s) * self._tau[a] + s * self._tau[b]
        qpos[self.root_x] += step * g.step_length
        return ReferenceSample(qpos[None], qvel[None], qacc, tau[None], np.array([phase]), np.array([step]))
