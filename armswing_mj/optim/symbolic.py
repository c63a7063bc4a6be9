"""The model's planar kinematics and inverse dynamics as CasADi SX functions, read from the compiled MuJoCo
model (docs/spec.md section 2): frames and sites of a configuration, the pitch rows, the knee-2 loop, the
shoulder accelerations, and the Newton-Euler projection that is ``qfrc_inverse`` (the transcription's
building blocks, :mod:`armswing_mj.optim.transcription`)."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, cast

import casadi as ca
import numpy as np

from armswing_mj.optim.problem import GaitProblem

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
