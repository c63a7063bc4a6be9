"""The walkability controller: task-space inverse dynamics with the gait's contacts, one small QP per
control period.

At each control period the controller chooses the joint accelerations qdd (nv,) and the forces
f = (fx, fz) of the phase's supporting points (heel 1 and toe 2 in double support, heel 1 and toe 1
of the flat stance foot in single support; the gait's labels, legs swapped every step) that

    minimise   sum_j w_j (qdd_j - qdd_des_j)^2 + w_tau |tau - tau_gait|^2 + w_f |f - f_gait|^2
    subject to M qdd + h = S tau + J^T f              (the equations of motion, eq. 1)
               J qdd + Jdot qd = -c J qd               (the supporting points stay put)
               |fx| <= mu fz, fz >= 0                  (friction cones of the floor; a foot never pulls)
               CoP of the stance foot >= COP_MARGIN inside the sole
               |tau| <= the MJCF's torque limits

with qdd_des = qdd_ref + kp (q_ref - q) + kd (qd_ref - qd) on the actuated joints and the torso's
pitch (weight 1) and on the root's position (weight 0.1), the reference at the phase clock's time
(:class:`armswing_mj.walk.control.PhaseClock`), anchored on the floor where the front heel landed
(:meth:`WholeBodyController.anchor`): the clock resets the reference in time at each event, the
anchor in space at each landing. The torques follow from the actuated rows of the
equations of motion. Passive shoulders have no task: their motion is the dynamics'. tau_gait and
f_gait are the gait's torques and ground reactions at the clock's time (in single support the
stance foot's force split between heel and toe by its centre of pressure): where the gait is
tracked, they are the QP's answer, so the feedback is what the tracking adds.

Why not the joint PD of :mod:`armswing_mj.walk.control`? The paper's optima sit on their
constraints (the centre of pressure millimetres from the sole's end, the take-off toe at the
friction limit); a joint PD's stance-ankle feedback tips such a foot over. Under the QP a correction
is only what the contacts can carry, so the verdict follows the gait, not the gains.

The one correction of the reference, of bounded authority (:data:`SWING_LIFT`): the paper's swing
heel skims the floor at 1-2 mm for the last third of single support, and one millimetre of
tracking error in MuJoCo's stiff contact is a scuff that kicks the light foot. The swing foot's
reference is raised by up to :data:`SWING_LIFT` (its hip, knee and ankle moved so that the foot
translates straight up), ramped in over the first :data:`LIFT_RISE` of single support and out over
its last :data:`LIFT_FADE`. The tracking checks measure against the unraised reference.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import io
import os
import sys

import mujoco
import numpy as np

from armswing_mj.robot.dynamics import centre_of_pressure
from armswing_mj.robot.gaitfile import Gait, grf_columns
from armswing_mj.robot.phases import CONTACTS, WALK
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.control import PhaseClock, step_labels
from armswing_mj.walk.reference import Reference, ReferenceSample

#: The largest lift of the swing foot's reference, m (the bounded correction).
SWING_LIFT = 0.005
#: Fractions of single support over which the lift ramps in (at its start) and out (at its end).
LIFT_RISE, LIFT_FADE = 0.1, 0.2
#: A landed heel anchors the reference (:meth:`WholeBodyController.anchor`) once its contact point is
#: this close to the floor, m.
ANCHOR_HEIGHT = 0.0005
#: In single support the QP keeps the stance foot's centre of pressure this far inside its sole, m.
COP_MARGIN = 0.005
#: The contact points of the QP, by gait label, and each phase's support (double, single: the points the gait's
#: structure pins); the others carry no force.
POINTS = CONTACTS
SUPPORT = tuple(set(spec.pinned) for spec in WALK.phases)


@dataclasses.dataclass(frozen=True)
class WholeBodyGains:
    """The controller's parameters.

    omega: tracking bandwidth, rad/s (kp = omega^2 scale, kd = 2 zeta omega scale); zeta: damping
    ratio; scale: every feedback gain times this (the replay's ``--gain-scale``); root_weights: task
    weights of the root's x, z and pitch (the joints' are 1); torque_weight: of |tau - tau_gait|^2,
    1/(N m)^2 against 1/(rad/s^2)^2; force_weight: of |f - f_gait|^2, 1/N^2; contact_damping: c, 1/s;
    friction: mu of the QP's cones, or None for the MuJoCo model's (the largest of its geoms', as MuJoCo
    combines them): the controller may use the floor's friction; the replay's friction check says
    whether the walk needed more than the gait's mu.
    """

    omega: float = 25.0
    zeta: float = 1.0
    scale: float = 1.0
    root_weights: tuple[float, float, float] = (0.1, 0.1, 1.0)
    torque_weight: float = 1e-4
    force_weight: float = 1e-4
    contact_damping: float = 50.0
    friction: float | None = None

    def scaled(self, factor: float) -> WholeBodyGains:
        """These gains with every feedback gain times ``factor``."""
        return dataclasses.replace(self, scale=self.scale * factor)

    @property
    def kp(self) -> float:
        return self.scale * self.omega**2

    @property
    def kd(self) -> float:
        return self.scale * 2 * self.zeta * self.omega


@contextlib.contextmanager
def _quiet_stdout():
    """Silence stdout, Python's (where CasADi sends its plugins' messages) and the C library's, its
    buffer flushed into the void: qpOASES prints a licence banner."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null, contextlib.redirect_stdout(io.StringIO()):
            os.dup2(null.fileno(), 1)
            yield
            libc.fflush(None)
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _interp(x: float, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """``np.interp(x, xp, row)`` of every row of fp (k, len(xp)) at one x, (k,): numpy's arithmetic
    (the ends held, a sample's own value at its time), one search for all rows."""
    j = int(np.searchsorted(xp, x, side="right")) - 1
    if j < 0:
        return fp[:, 0]
    if j >= len(xp) - 1:
        return fp[:, -1]
    if xp[j] == x:
        return fp[:, j]
    slope = (fp[:, j + 1] - fp[:, j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[:, j]


class WholeBodyController:
    """The QP controller of one gait on one MuJoCo model; call it with the data (after
    ``mj_step1``: mass matrix, bias forces and positions of the current state) and the phase clock.

    Returns tau (nu,) N m in actuator order and the (unraised) reference sample at the clock's time.
    ``failures`` counts control periods whose QP did not solve (their torques are the gait's plus the
    last solved correction); ``periods`` counts all.
    """

    def __init__(self, gait: Gait, model: mujoco.MjModel, gains: WholeBodyGains | None = None):
        self.gait, self.model = gait, model
        self.gains = gains if gains is not None else WholeBodyGains()
        self.physics = physics = Physics(model)
        physics.check_gait(gait)
        self.reference = Reference(gait)
        nv, nu = model.nv, model.nu
        self.actuated = physics.actuated
        self.unactuated = np.setdiff1d(np.arange(nv), self.actuated)
        self.weights = np.ones(nv)
        self.weights[[physics.dof(j) for j in ("root_x", "root_z", "root_pitch")]] = self.gains.root_weights
        self.weights[physics.arm_dofs[np.isin(physics.arm_dofs, self.unactuated)]] = 0.0
        self.limit = physics.torque_limit
        g = self.gains
        self.mu = g.friction if g.friction is not None else float(np.max(model.geom_friction[:, 0]))
        self.nx = nv + 2 * len(POINTS)
        self._build_qp(len(self.unactuated) + 5 * len(POINTS) + 2 + nu)
        self._force_rows = self._constant_force_rows()
        self._scratch = mujoco.MjData(model)
        self._jacobians = np.zeros((6, nv))  # translation and rotation of a point, by mj_jacBody / mj_jacSite
        self._jac, self._jac_rot = self._jacobians[:3], self._jacobians[3:]
        self._jac_dot = np.zeros((3, nv))
        self._mass = np.zeros((nv, nv))
        self._last_fb = np.zeros(nu)
        self.failures = self.periods = 0
        # the reference's anchor on the floor: its root x moved by where the front heel landed
        self._root_x = physics.qpos_index("root_x")
        self._scratch.qpos[:] = gait.qpos[0]
        mujoco.mj_kinematics(model, self._scratch)
        self._heel_start = float(self._scratch.site_xpos[model.site("heel_1").id][0])
        self._anchored_step, self.offset = 0, 0.0
        # the gait's (fx_1, fz_1, my_1, fx_2, fz_2) samples of each phase, and their times
        self._grf = [
            (gait.t[sel], gait.grf[sel][:, grf_columns("fx_1", "fz_1", "my_1", "fx_2", "fz_2")].T.copy())
            for sel in (slice(0, gait.n_ds), slice(gait.n_ds, len(gait.t)))
        ]
        # the swing foot of each leg: its body, and the dofs and qpos entries of its hip, knee and ankle
        self._swing = {}
        for leg in "12":
            joints = [f"{j}_{leg}" for j in ("hip", "knee", "ankle")]
            cols = [physics.dof(j) for j in joints]
            # the foot's (x, z, pitch) rows of self._jacobians at these dofs, as one gather
            gather = (np.array([0, 2, 4])[:, None] * nv + np.array(cols)[None, :]).ravel()
            self._swing[leg] = (model.body(f"foot_{leg}").id, gather, [physics.qpos_index(j) for j in joints])
        # the site of each contact point in even and odd steps (odd steps swap the legs)
        self._sites = [{p: model.site(step_labels(step)[p]).id for p in POINTS} for step in (0, 1)]

    def _build_qp(self, rows: int) -> None:
        """qpOASES on the dense QP of ``rows`` constraint rows over x = (qdd, the points' forces), called
        through a buffer bound to its own arrays."""
        import casadi

        with _quiet_stdout():
            qp = casadi.conic(
                "wholebody",
                "qpoases",
                {"h": casadi.Sparsity.dense(self.nx, self.nx), "a": casadi.Sparsity.dense(rows, self.nx)},
                {"printLevel": "none", "error_on_fail": False},
            )
            # called through a buffer bound to these arrays (no conversion per period): the dense
            # matrices column-major, so H and A are written transposed; the bounds on x are none
            # and the starts zero, the defaults of a call by keywords
            self._qp_buffer, self._qp_run = qp.buffer()
        self._qp_in = {
            "h": np.zeros((self.nx, self.nx)),
            "g": np.zeros(self.nx),
            "a": np.zeros((self.nx, rows)),
            "lba": np.zeros(rows),
            "uba": np.zeros(rows),
            "lbx": np.full(self.nx, -np.inf),
            "ubx": np.full(self.nx, np.inf),
            "x0": np.zeros(self.nx),
            "lam_x0": np.zeros(self.nx),
            "lam_a0": np.zeros(rows),
        }
        self._qp_x = np.zeros(self.nx)
        for name, array in self._qp_in.items():
            self._qp_buffer.set_arg(qp.index_in(name), memoryview(array))
        self._qp_buffer.set_res(qp.index_out("x"), memoryview(self._qp_x))

    def _constant_force_rows(self) -> np.ndarray:
        """The QP's rows on the forces alone, the same every period: each point's friction cone, and the
        stance foot's centre of pressure at least COP_MARGIN inside its sole (each end carries r of its load)."""
        nv = self.model.nv
        cones = np.zeros((3 * len(POINTS), self.nx))
        for i in range(len(POINTS)):
            fx, fz = nv + 2 * i, nv + 2 * i + 1
            cones[3 * i, [fx, fz]] = 1.0, -self.mu
            cones[3 * i + 1, [fx, fz]] = -1.0, -self.mu
            cones[3 * i + 2, fz] = 1.0
        cop = np.zeros((2, self.nx))
        r = COP_MARGIN / self.physics.sole_length
        heel, toe = nv + 1, nv + 3  # fz of heel_1 and toe_1
        cop[0, [heel, toe]] = 1.0 - r, -r
        cop[1, [heel, toe]] = -r, 1.0 - r
        return np.vstack([cones, cop])

    def anchor(self, data: mujoco.MjData, step: int) -> float:
        """The reference's shift along the floor in step ``step``, m: where the front heel (label heel_1)
        landed against where the gait puts it (its place at t = 0 plus ``step`` step lengths), taken once
        the heel is down (within :data:`ANCHOR_HEIGHT` of the floor) and kept for the step. The gait is
        a motion relative to its stance foot; a landing some millimetres off the gait's stride is where
        the next step starts, not an error to pull the body back from."""
        if step != self._anchored_step:
            site = self.model.site(step_labels(step)["heel_1"]).id
            if data.site_xpos[site][2] <= ANCHOR_HEIGHT:
                self.offset = float(data.site_xpos[site][0]) - (self._heel_start + step * self.gait.step_length)
                self._anchored_step = step
        return self.offset

    def targets(self, clock: PhaseClock, offset: float = 0.0) -> tuple[np.ndarray, ReferenceSample]:
        """The reference at the clock's time (one sample), its root moved by ``offset`` m along the
        floor (:meth:`anchor`), and its configuration with the swing foot raised (:data:`SWING_LIFT`), (nq,)."""
        ref = self.reference.sample(np.array([clock.time]))
        ref.qpos[0, self._root_x] += offset
        q = ref.qpos[0]
        if ref.phase[0] == 1:
            q = self._lifted(q, clock.step, clock.local)
        return q, ref

    def gait_forces(self, local: float) -> np.ndarray:
        """The gait's forces (fx, fz) on the points of :data:`POINTS` at time ``local`` of a step, (8,) N:
        in double support on heel 1 and toe 2, in single support on heel 1 and toe 1 (the stance
        foot's force split by its centre of pressure); zero elsewhere."""
        g = self.gait
        times, columns = self._grf[int(local >= g.ds_time)]
        fx1, fz1, my1, fx2, fz2 = _interp(local, times, columns)
        out = np.zeros(2 * len(POINTS))
        if local < g.ds_time:
            out[0:2], out[6:8] = (fx1, fz1), (fx2, fz2)
        else:
            toe = float(np.clip(centre_of_pressure(fz1, my1) / self.physics.sole_length, 0, 1)) if fz1 > 0 else 0.5
            out[0:2], out[2:4] = (1 - toe) * np.array([fx1, fz1]), toe * np.array([fx1, fz1])
        return out

    def _lifted(self, q: np.ndarray, step: int, local: float) -> np.ndarray:
        g = self.gait
        s = (local - g.ds_time) / (g.step_time - g.ds_time)
        weight = min(1.0, s / LIFT_RISE, (1.0 - s) / LIFT_FADE)
        if weight <= 0:
            return q
        m, d = self.model, self._scratch
        body, gather, rows = self._swing[step_labels(step)["heel_2"][-1]]  # the swing leg in this step
        q = q.copy()
        target = None
        for _ in range(3):  # Newton on the foot's (x, z, pitch): the foot translates up, to 1e-9 m
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            pitch = 2 * np.arctan2(d.xquat[body, 2], d.xquat[body, 0])  # rotation about +y
            pose = np.array([d.xpos[body, 0], d.xpos[body, 2], pitch])
            if target is None:
                target = pose + [0.0, SWING_LIFT * weight, 0.0]
            mujoco.mj_jacBody(m, d, self._jac, self._jac_rot, body)
            jac = self._jacobians.take(gather).reshape(3, 3)
            q[rows] += np.linalg.solve(jac, target - pose)
        return q

    def __call__(self, data: mujoco.MjData, clock: PhaseClock) -> tuple[np.ndarray, ReferenceSample]:
        m, gains = self.model, self.gains
        q_ref, ref = self.targets(clock, self.anchor(data, clock.step))
        tau_gait = ref.tau[0]
        qdd_des = ref.qacc[0] + gains.kp * (q_ref - data.qpos) + gains.kd * (ref.qvel[0] - data.qvel)
        mujoco.mj_fullM(m, data, self._mass)
        bias = data.qfrc_bias - data.qfrc_passive
        sites = self._sites[clock.step % 2]
        single = clock.local >= self.gait.ds_time
        support = SUPPORT[int(single)]
        nv, nf = m.nv, 2 * len(POINTS)
        inf = np.inf
        jc, rhs = np.zeros((nf, nv)), np.zeros(nf)
        c_lower, c_upper = np.full(nf, -inf), np.full(nf, inf)
        f_lower, f_upper = np.zeros(3 * len(POINTS)), np.zeros(3 * len(POINTS))
        for i, point in enumerate(POINTS):
            f_lower[3 * i : 3 * i + 3] = -inf, -inf, 0.0  # mu fz -+ fx >= 0, fz >= 0
            f_upper[3 * i : 3 * i + 3] = (0.0, 0.0, inf) if point in support else (0.0, 0.0, 0.0)  # else no force
            if point not in support:
                continue
            site = sites[point]
            mujoco.mj_jacSite(m, data, self._jac, None, site)
            mujoco.mj_jacDot(m, data, self._jac_dot, None, data.site_xpos[site], m.site_bodyid[site])
            jc[2 * i : 2 * i + 2] = self._jac[[0, 2]]
            rhs[2 * i : 2 * i + 2] = -self._jac_dot[[0, 2]] @ data.qvel - gains.contact_damping * (
                self._jac[[0, 2]] @ data.qvel
            )
            c_lower[2 * i + 1] = c_upper[2 * i + 1] = rhs[2 * i + 1]
            # two supporting points of one rigid foot: the toe's x follows from the heel's and the foot's pitch
            if not (point.startswith("toe") and "heel" + point[3:] in support):
                c_lower[2 * i] = c_upper[2 * i] = rhs[2 * i]
        contact = np.concatenate([jc, np.zeros((nf, nf))], axis=1)
        # tau = M_a qdd + h_a - J_a^T f, linear in x = (qdd, f)
        torque = np.concatenate([self._mass[self.actuated], -jc[:, self.actuated].T], axis=1)
        torque0 = bias[self.actuated]
        hessian = np.diag(np.concatenate([self.weights, np.zeros(nf)])) + gains.torque_weight * torque.T @ torque
        hessian[nv:, nv:] += gains.force_weight * np.eye(nf)
        gradient = -np.concatenate(
            [self.weights * qdd_des, gains.force_weight * self.gait_forces(clock.local)]
        ) + gains.torque_weight * torque.T @ (torque0 - tau_gait)
        floating = np.concatenate([self._mass[self.unactuated], -jc[:, self.unactuated].T], axis=1)
        qp = self._qp_in
        qp["h"][:] = hessian.T
        qp["g"][:] = gradient
        qp["a"][:] = np.vstack([floating, contact, self._force_rows, torque]).T
        qp["lba"][:] = np.concatenate(
            [-bias[self.unactuated], c_lower, f_lower, [0.0 if single else -inf] * 2, -self.limit - torque0]
        )
        qp["uba"][:] = np.concatenate([-bias[self.unactuated], c_upper, f_upper, [inf, inf], self.limit - torque0])
        with _quiet_stdout() if self.periods == 0 else contextlib.nullcontext():
            self._qp_run()
        self.periods += 1
        if self._qp_buffer.stats()["success"]:
            tau = torque @ self._qp_x + torque0
            self._last_fb = tau - tau_gait
        else:
            self.failures += 1
            tau = tau_gait + self._last_fb
        return np.clip(tau, -self.limit, self.limit), ref
