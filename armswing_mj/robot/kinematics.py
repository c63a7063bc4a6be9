"""Planar kinematics of the biped, vectorised over samples.

The sagittal-plane tree is read from the compiled :class:`mujoco.MjModel`
(body offsets, joint types and axes), so there is one source of geometry: the
MJCF. Points are 2-vectors (x, z) in m; angles are pitch about +y in rad. Every
function takes a batch: ``qpos`` of shape (N, nq), ``qvel`` (N, nv), and
returns arrays with a leading N. The tests check all of it against
``mj_kinematics`` and ``mj_jacSite``.

Rotation about +y by theta maps (x, z) to (x cos + z sin, -x sin + z cos); its
derivative is S R with S(x, z) = (z, -x).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np


def rotate(theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R_y(theta) v for theta (N,) and v (2,) or (N, 2); returns (N, 2)."""
    return _rotate_cs(np.cos(theta), np.sin(theta), v)


def _rotate_cs(c: np.ndarray, s: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R_y v given cos and sin of the angle, (N,) each; v (2,) or (N, 2)."""
    out = np.empty((c.shape[0], 2))
    vx, vz = (v[0], v[1]) if v.ndim == 1 else (v[:, 0], v[:, 1])
    out[:, 0] = c * vx + s * vz
    out[:, 1] = c * vz - s * vx
    return out


def perp(v: np.ndarray) -> np.ndarray:
    """S v = (z, -x): d/dtheta of R_y(theta) v at theta = 0; (..., 2) -> (..., 2)."""
    out = np.empty_like(v)
    out[..., 0] = v[..., 1]
    out[..., 1] = -v[..., 0]
    return out


@dataclasses.dataclass(frozen=True)
class _Joint:
    hinge: bool
    axis: np.ndarray  # slide: (x, z) unit axis in the body frame; hinge: (sign,)
    qposadr: int
    dofadr: int


@dataclasses.dataclass(frozen=True)
class Frames:
    """Body frames of a batch: ``pos`` (N, nbody, 2) in m, ``angle`` (N, nbody) in rad,
    and its ``cos``, ``sin`` (N, nbody)."""

    pos: np.ndarray
    angle: np.ndarray
    cos: np.ndarray
    sin: np.ndarray

    def rotate(self, body: int, v: np.ndarray) -> np.ndarray:
        """R_y(angle of body) v for v (2,) or (N, 2); (N, 2)."""
        return _rotate_cs(self.cos[:, body], self.sin[:, body], v)


class PlanarKinematics:
    """Planar forward kinematics, Jacobians and Jdot qd for a MuJoCo model whose
    joints are hinges about y and slides in the x-z plane, at body origins."""

    def __init__(self, model: mujoco.MjModel):
        self.nq, self.nv, self.nbody = model.nq, model.nv, model.nbody
        self.parent = model.body_parentid.copy()
        self.offset = model.body_pos[:, [0, 2]].copy()
        self.joints: list[list[_Joint]] = []
        for b in range(self.nbody):
            if b and not np.allclose(model.body_quat[b], [1, 0, 0, 0]):
                raise ValueError(f"planar kinematics expects unrotated bodies; body {model.body(b).name!r} is rotated")
            joints = []
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                axis = model.jnt_axis[j]
                jtype = model.jnt_type[j]
                if jtype == mujoco.mjtJoint.mjJNT_HINGE:
                    if not (np.allclose(axis[[0, 2]], 0) and np.allclose(model.jnt_pos[j], 0)):
                        raise ValueError(f"joint {model.joint(j).name!r}: expected a hinge about y at the body origin")
                    joints.append(_Joint(True, np.array([np.sign(axis[1])]), model.jnt_qposadr[j], model.jnt_dofadr[j]))
                elif jtype == mujoco.mjtJoint.mjJNT_SLIDE:
                    if abs(axis[1]) > 1e-12 or any(jt.hinge for jt in joints):
                        raise ValueError(f"joint {model.joint(j).name!r}: expected a slide in the x-z plane, "
                                         "before any hinge of its body")
                    joints.append(_Joint(False, axis[[0, 2]].copy(), model.jnt_qposadr[j], model.jnt_dofadr[j]))
                else:
                    raise ValueError(f"joint {model.joint(j).name!r}: planar kinematics takes hinge and slide joints only")
            self.joints.append(joints)
        # Dofs acting on each body: (dof, hinge?, body whose origin is the joint, slide axis, angle-before body).
        self.chain: list[list[tuple[int, bool, int, np.ndarray]]] = [[] for _ in range(self.nbody)]
        for b in range(1, self.nbody):
            own = [(jt.dofadr, jt.hinge, b, jt.axis) for jt in self.joints[b]]
            self.chain[b] = self.chain[self.parent[b]] + own
        self.pitch_jacobian = np.zeros((self.nbody, self.nv))
        for b in range(self.nbody):
            for dof, hinge, _, axis in self.chain[b]:
                if hinge:
                    self.pitch_jacobian[b, dof] = axis[0]

    def frames(self, qpos: np.ndarray) -> Frames:
        """Body origins and pitches for qpos (N, nq). Body pitches are sums of hinge
        angles; slides act in the parent's frame (they precede the body's hinges)."""
        qpos = np.atleast_2d(qpos)
        n = qpos.shape[0]
        angle = qpos @ self.pitch_jacobian.T  # hinges and slides: qpos and qvel share addresses
        c, s = np.cos(angle), np.sin(angle)
        pos = np.zeros((n, self.nbody, 2))
        for b in range(1, self.nbody):
            p = self.parent[b]
            ox, oz = self.offset[b]
            x = pos[:, p, 0] + c[:, p] * ox + s[:, p] * oz
            z = pos[:, p, 1] + c[:, p] * oz - s[:, p] * ox
            for jt in self.joints[b]:
                if not jt.hinge:
                    q = qpos[:, jt.qposadr]
                    ax, az = jt.axis
                    x = x + q * (c[:, p] * ax + s[:, p] * az)
                    z = z + q * (c[:, p] * az - s[:, p] * ax)
            pos[:, b, 0] = x
            pos[:, b, 1] = z
        return Frames(pos, angle, c, s)

    def point(self, frames: Frames, body: int, offset: np.ndarray) -> np.ndarray:
        """World (x, z) of a point fixed in ``body`` at ``offset`` (x, z) in its frame; (N, 2)."""
        return frames.pos[:, body] + frames.rotate(body, np.asarray(offset, float))

    def jacobian(self, frames: Frames, body: int, offset: np.ndarray) -> np.ndarray:
        """Translational Jacobian of a body point, (N, 2, nv): d(x, z)/d qvel."""
        p = self.point(frames, body, offset)
        jac = np.zeros((p.shape[0], 2, self.nv))
        for dof, hinge, jbody, axis in self.chain[body]:
            if hinge:
                jac[:, :, dof] = axis[0] * perp(p - frames.pos[:, jbody])
            else:
                jac[:, :, dof] = frames.rotate(self.parent[jbody], axis)
        return jac

    def velocity(self, frames: Frames, qvel: np.ndarray, body: int, offset: np.ndarray) -> np.ndarray:
        """World velocity (N, 2) of a body point."""
        return np.einsum("nij,nj->ni", self.jacobian(frames, body, offset), np.atleast_2d(qvel))

    def jacdot_qvel(self, frames: Frames, qvel: np.ndarray, body: int, offset: np.ndarray) -> np.ndarray:
        """Jdot qd of a body point (N, 2), so that its acceleration is J qacc + Jdot qd.

        Hinge columns are S(p - o_j): their rate is S(v_p - v_oj); slide columns
        R(theta) a rotate at the rate of the frame they are expressed in.
        """
        qvel = np.atleast_2d(qvel)
        v_p = self.velocity(frames, qvel, body, offset)
        out = np.zeros_like(v_p)
        for dof, hinge, jbody, axis in self.chain[body]:
            if hinge:
                v_o = self.velocity(frames, qvel, jbody, np.zeros(2))
                out += (axis[0] * qvel[:, dof])[:, None] * perp(v_p - v_o)
            else:
                pb = self.parent[jbody]
                omega = qvel @ self.pitch_jacobian[pb]
                out += (omega * qvel[:, dof])[:, None] * perp(frames.rotate(pb, axis))
        return out


@dataclasses.dataclass(frozen=True)
class ContactPoint:
    """A sole point (site) of a foot: body id and (x, z) offset in the foot frame."""

    body: int
    offset: np.ndarray


class BipedKinematics(PlanarKinematics):
    """:class:`PlanarKinematics` with the biped's names: heel and toe sites, feet,
    and the placement of the base from ground contacts."""

    def __init__(self, model: mujoco.MjModel):
        super().__init__(model)
        self.model = model
        self.sites = {}
        for name in ("heel_1", "toe_1", "heel_2", "toe_2"):
            sid = model.site(name).id
            self.sites[name] = ContactPoint(int(model.site_bodyid[sid]), model.site_pos[sid][[0, 2]].copy())
        self.foot = {1: model.body("foot_1").id, 2: model.body("foot_2").id}
        self.root_x = model.joint("root_x").qposadr[0]
        self.root_z = model.joint("root_z").qposadr[0]
        self.root_pitch = model.joint("root_pitch").qposadr[0]
        self.knee_2 = model.joint("knee_2").qposadr[0]
        self.ankle_2 = model.joint("ankle_2").qposadr[0]

    def site(self, frames: Frames, name: str) -> np.ndarray:
        """World (x, z) of a contact site (N, 2)."""
        c = self.sites[name]
        return self.point(frames, c.body, c.offset)

    def site_jacobian(self, frames: Frames, name: str) -> np.ndarray:
        """(N, 2, nv) Jacobian of a contact site."""
        c = self.sites[name]
        return self.jacobian(frames, c.body, c.offset)

    def site_velocity(self, frames: Frames, qvel: np.ndarray, name: str) -> np.ndarray:
        c = self.sites[name]
        return self.velocity(frames, qvel, c.body, c.offset)

    def site_jacdot_qvel(self, frames: Frames, qvel: np.ndarray, name: str) -> np.ndarray:
        c = self.sites[name]
        return self.jacdot_qvel(frames, qvel, c.body, c.offset)

    def foot_pitch(self, qpos: np.ndarray, foot: int) -> np.ndarray:
        """World pitch of foot 1 or 2 (N,): 0 = flat, < 0 toe up."""
        return np.atleast_2d(qpos) @ self._pitch_rows(foot)

    def _pitch_rows(self, foot: int) -> np.ndarray:
        # qpos and qvel coincide for hinges and slides (nq == nv).
        return self.pitch_jacobian[self.foot[foot]]

    def foot_jacobian(self, frames: Frames, foot: int) -> np.ndarray:
        """(N, 3, nv) Jacobian of foot i: heel (x, z) and the foot's pitch (J1 of docs/spec.md section 2)."""
        jac = np.empty((frames.pos.shape[0], 3, self.nv))
        jac[:, :2] = self.site_jacobian(frames, f"heel_{foot}")
        jac[:, 2] = self.pitch_jacobian[self.foot[foot]]
        return jac

    def close_leg_2(self, qpos: np.ndarray, site: str, target_x: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Loop closure: set knee_2 and ankle_2 so that ``site`` (heel_2 or toe_2) is
        at (target_x, 0), everything else of qpos (base included) kept.

        Closed-form two-link solution (tibia, ankle-to-site); of its two
        branches the one with foot 2 closer to flat. Returns (qpos (N, nq),
        reach margin (N,) in m, negative where the target is out of reach).
        """
        qpos = np.array(np.atleast_2d(qpos), dtype=float)
        frames = self.frames(qpos)
        tibia, foot = self.parent[self.foot[2]], self.foot[2]
        femur = self.parent[tibia]
        shank = self.offset[foot]  # knee -> ankle, tibia frame
        sole = self.sites[site].offset  # ankle -> site, foot frame
        target = np.stack([np.broadcast_to(np.asarray(target_x, float), qpos.shape[:1]), np.zeros(len(qpos))], -1)
        u = target - frames.pos[:, tibia]
        best = None
        for elbow in (1.0, -1.0):
            phi1, phi2, margin = two_link(u, float(np.linalg.norm(shank)), float(np.linalg.norm(sole)), elbow)
            shank_angle = phi1 - direction(shank)
            foot_angle = phi2 - direction(sole)
            foot_angle = (foot_angle + np.pi) % (2 * np.pi) - np.pi
            if best is None:
                best = (shank_angle, foot_angle, margin)
            else:
                take = np.abs(foot_angle) < np.abs(best[1])
                best = tuple(np.where(take, new, old) for new, old in zip((shank_angle, foot_angle, margin), best))
        shank_angle, foot_angle, margin = best
        qpos[:, self.knee_2] = shank_angle - frames.angle[:, femur]
        qpos[:, self.ankle_2] = foot_angle - shank_angle
        return qpos, margin

    def constraint_rows(self, frames: Frames, qvel: np.ndarray | None, *, flat_foot_1: bool,
                        site_2: str | None) -> tuple[np.ndarray, np.ndarray | None]:
        """Velocity constraints A qvel = 0 of a contact situation and their bias Adot qvel.

        Rows: heel_1 fixed (2); foot 1 not rotating (1, if ``flat_foot_1``);
        ``site_2`` of foot 2 fixed (2, if given). Returns A (N, m, nv) and, when
        qvel is given, Adot qvel (N, m), so that accelerations obey A qacc = -Adot qvel.
        """
        n = frames.pos.shape[0]
        rows = [self.site_jacobian(frames, "heel_1")]
        bias = [self.site_jacdot_qvel(frames, qvel, "heel_1")] if qvel is not None else None
        if flat_foot_1:
            rows.append(np.broadcast_to(self.pitch_jacobian[self.foot[1]], (n, 1, self.nv)))
            if bias is not None:
                bias.append(np.zeros((n, 1)))
        if site_2 is not None:
            rows.append(self.site_jacobian(frames, site_2))
            if bias is not None:
                bias.append(self.site_jacdot_qvel(frames, qvel, site_2))
        return np.concatenate(rows, axis=1), (np.concatenate(bias, axis=1) if bias is not None else None)

    def dependent_dofs(self, *, flat_foot_1: bool, site_2: str | None) -> np.ndarray:
        """The dofs that :meth:`complete` solves for: the base translation, the
        root pitch with a flat foot 1, knee_2 and ankle_2 with a fixed foot-2 site."""
        dofs = [self.root_x, self.root_z]
        if flat_foot_1:
            dofs.append(self.root_pitch)
        if site_2 is not None:
            dofs += [self.knee_2, self.ankle_2]
        return np.array(dofs, dtype=int)

    def complete(self, rows: np.ndarray, values: np.ndarray, dependent: np.ndarray, rhs: np.ndarray | None = None) -> np.ndarray:
        """Solve rows @ v = rhs for the ``dependent`` entries of v, the others taken
        from ``values`` (N, nv). rhs (N, m) defaults to 0. Returns a copy of values."""
        values = np.array(np.atleast_2d(values), dtype=float)
        independent = np.setdiff1d(np.arange(self.nv), dependent)
        b = -np.einsum("nmi,ni->nm", rows[:, :, independent], values[:, independent])
        if rhs is not None:
            b = b + rhs
        a = rows[:, :, dependent]
        try:
            values[:, dependent] = np.linalg.solve(a, b[..., None])[..., 0]
        except np.linalg.LinAlgError:
            # a singular loop (a leg stretched straight): damped least squares keeps the
            # result finite, and the reach margin reports the violation
            at = np.transpose(a, (0, 2, 1))
            damped = at @ a + 1e-12 * np.eye(a.shape[2])
            values[:, dependent] = np.linalg.solve(damped, (at @ b[..., None]))[..., 0]
        return values

    def place_on_site(self, qpos: np.ndarray, site: str, target_x: np.ndarray | float = 0.0) -> np.ndarray:
        """Shift root_x, root_z so that ``site`` is at (target_x, 0); returns a copy (N, nq)."""
        qpos = np.array(np.atleast_2d(qpos), dtype=float)
        where = self.site(self.frames(qpos), site)
        qpos[:, self.root_x] += np.asarray(target_x) - where[:, 0]
        qpos[:, self.root_z] -= where[:, 1]
        return qpos

    def place_single_support(self, qpos: np.ndarray, heel_x: np.ndarray | float = 0.0) -> np.ndarray:
        """Base of a single-support posture: foot 1 flat with its heel at (heel_x, 0).

        The joint angles of qpos are kept; root_pitch, root_x and root_z are set.
        """
        qpos = np.array(np.atleast_2d(qpos), dtype=float)
        qpos[:, self.root_pitch] = 0.0
        qpos[:, self.root_pitch] = -self.foot_pitch(qpos, 1)
        return self.place_on_site(qpos, "heel_1", heel_x)

    def place_double_support(self, qpos: np.ndarray, heel_x: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Base of a double-support posture: heel 1 at (heel_x, 0) and toe 2 on the floor behind it.

        The joint angles are kept; root_pitch turns the body about heel 1 until
        toe 2 touches. Returns (qpos (N, nq), distance heel 1 - toe 2 (N,) in m).
        """
        qpos = np.array(np.atleast_2d(qpos), dtype=float)
        frames = self.frames(qpos)
        chord = self.site(frames, "heel_1") - self.site(frames, "toe_2")
        # turn by beta about y so that the chord becomes horizontal: -x sin b + z cos b = 0
        beta = np.arctan2(chord[:, 1], chord[:, 0])
        qpos[:, self.root_pitch] += beta
        distance = np.hypot(chord[:, 0], chord[:, 1])
        return self.place_on_site(qpos, "heel_1", heel_x), distance



def direction(v: np.ndarray) -> np.ndarray:
    """Angle phi with v = |v| R_y(phi) (1, 0), for v (..., 2)."""
    return np.arctan2(-v[..., 1], v[..., 0])


#: |cos| of the largest knee angle of :func:`two_link`: just short of a straight chain, where
#: arccos has no derivative (out of reach the chain stays 1.4e-6 rad from straight)
STRAIGHT = 1.0 - 1e-12


def two_link(u: np.ndarray, a: float, b: float, elbow: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planar two-link inverse kinematics: link lengths a, b; target u (N, 2) from the base.

    Returns the directions (phi1, phi2) of the links, (N,) each, on the branch
    ``elbow`` = +1 or -1 (phi1 = direction(u) + elbow * delta), and the reach
    margin (a + b) - |u| in m (negative: out of reach; the solution is then
    clamped to the straight chain). Link i points along R_y(phi_i) (1, 0).
    """
    r = np.linalg.norm(u, axis=-1)
    cos_delta = np.clip((a * a + r * r - b * b) / (2 * a * np.maximum(r, 1e-12)), -STRAIGHT, STRAIGHT)
    phi1 = direction(u) + elbow * np.arccos(cos_delta)
    first = a * np.stack([np.cos(phi1), -np.sin(phi1)], axis=-1)
    phi2 = direction(u - first)
    margin = np.minimum((a + b) - r, r - abs(a - b))
    return phi1, phi2, margin
