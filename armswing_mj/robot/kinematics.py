"""Planar kinematics of the biped: the tree, and positions vectorised over samples.

The sagittal-plane tree is read from the compiled :class:`mujoco.MjModel`
(body offsets, joint types and axes), so there is one source of geometry: the
MJCF; the optimiser's transcription (:mod:`armswing_mj.optim.transcription`) builds its
symbolic kinematics on it. Points are 2-vectors (x, z) in m; angles are pitch about +y in rad.
:meth:`PlanarKinematics.frames` takes a batch ``qpos`` (N, nq) and returns arrays with a leading N.
The tests check it against ``mj_kinematics``.

Rotation about +y by theta maps (x, z) to (x cos + z sin, -x sin + z cos).
"""

from __future__ import annotations

import dataclasses
from typing import cast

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
    """Planar forward kinematics of a MuJoCo model whose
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
                        raise ValueError(
                            f"joint {model.joint(j).name!r}: expected a slide in the x-z plane, "
                            "before any hinge of its body"
                        )
                    joints.append(_Joint(False, axis[[0, 2]].copy(), model.jnt_qposadr[j], model.jnt_dofadr[j]))
                else:
                    raise ValueError(
                        f"joint {model.joint(j).name!r}: planar kinematics takes hinge and slide joints only"
                    )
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
        return cast(np.ndarray, frames.pos[:, body] + frames.rotate(body, np.asarray(offset, float)))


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

    def dependent_dofs(self, *, flat_foot_1: bool, site_2: str | None) -> np.ndarray:
        """The dofs a contact situation's velocity constraints fix, given the others: the base translation,
        the root pitch with a flat foot 1, knee_2 and ankle_2 with a fixed foot-2 site."""
        dofs = [self.root_x, self.root_z]
        if flat_foot_1:
            dofs.append(self.root_pitch)
        if site_2 is not None:
            dofs += [self.knee_2, self.ankle_2]
        return np.array(dofs, dtype=int)


def direction(v: np.ndarray) -> np.ndarray:
    """Angle phi with v = |v| R_y(phi) (1, 0), for v (..., 2)."""
    return cast(np.ndarray, np.arctan2(-v[..., 1], v[..., 0]))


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
