"""The named read-out of a compiled biped model: what every consumer asks of the model, by name.

After dm_control's ``Physics``: the compiled :class:`mujoco.MjModel` is the one source of the
robot's numbers (geometry, masses, inertias, gravity, actuator limits: Table 1 lives in the MJCF);
this class turns names into indices and states into named quantities, so that no consumer slices
``qpos`` or ``sensordata`` with integers of its own (docs/spec.md sections 1 and 6).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, cast

import mujoco
import numpy as np

from armswing_mj.robot.arms import ARM_JOINTS, ArmConfig, as_arms
from armswing_mj.robot.model import load_model
from armswing_mj.robot.phases import CONTACTS

if TYPE_CHECKING:
    from armswing_mj.robot.gaitfile import Gait

ROOT_JOINTS = ("root_x", "root_z", "root_pitch")


def swap_permutation(names: tuple[str, ...] | list[str]) -> np.ndarray:
    """Index permutation that exchanges the ``_1`` and ``_2`` names (legs and arms) of a list of
    joint or actuator names: the relabelling of every other step."""
    names = list(names)
    return np.array(
        [
            names.index(n[:-1] + ("2" if n.endswith("1") else "1")) if n.endswith(("_1", "_2")) else i
            for i, n in enumerate(names)
        ],
        dtype=int,
    )


def resonance_phase(order: int) -> str:
    """The arms' phase at the resonance of order j (eq. 23, the stride 2T lasting j natural periods):
    ``opposite`` for odd j, ``in phase`` for even j."""
    return "opposite" if order % 2 else "in phase"


@dataclasses.dataclass(frozen=True)
class ArmPendulum:
    """One arm as a pendulum about its shoulder, read from the model: mass (kg), CoM distance
    below the shoulder (m), inertia about the shoulder Is (kg m^2), gravity (m/s^2)."""

    mass: float
    com: float
    inertia: float
    gravity: float

    def period(self, stiffness: float = 0.0) -> float:
        """Small-oscillation period about a fixed shoulder, s (eq. 22): To = 2 pi sqrt(Is / (m g l + k))."""
        return 2.0 * math.pi * math.sqrt(self.inertia / (self.mass * self.gravity * self.com + stiffness))

    def resonance_k(self, step_time: float, order: int) -> float:
        """k_j = Is (pi j / T)^2 - m g l (eq. 23 with eq. 22), N m/rad: the stiffness at which the stride 2T
        lasts j = ``order`` natural periods (negative where gravity alone is too stiff)."""
        return self.inertia * (math.pi * order / step_time) ** 2 - self.mass * self.gravity * self.com

    def resonance_stiffness(self, step_time: float, k_max: float) -> list[float]:
        """:meth:`resonance_k` for j = 1, 2, ... up to ``k_max``."""
        out, j = [], 1
        while (k := self.resonance_k(step_time, j)) <= k_max:
            out.append(k)
            j += 1
        return out

    def acceleration(
        self, s: np.ndarray, pitch: np.ndarray, pitch_acc: np.ndarray, shoulder_acc: np.ndarray, stiffness: float
    ) -> np.ndarray:
        """s'' of eq. 9 for arms at relative angles s (..., 2), torso pitch and its acceleration (...,) or
        (..., 1), shoulder acceleration (..., 2) = (a_x, a_z):
        Is phi'' = -m l [(g + a_z) sin(phi) - a_x cos(phi)] - k s, phi = pitch + s."""
        phi = np.asarray(pitch)[..., None] + s
        ax, az = shoulder_acc[..., 0:1], shoulder_acc[..., 1:2]
        phi_dd = (
            -self.mass * self.com * ((self.gravity + az) * np.sin(phi) - ax * np.cos(phi)) - stiffness * s
        ) / self.inertia
        return cast(np.ndarray, phi_dd - np.asarray(pitch_acc)[..., None])


class Physics:
    """Names of a compiled biped model and the quantities read from it.

    Attributes:
      model: the :class:`mujoco.MjModel`.
      joint_names: (njnt,) in qpos order (qpos and qvel share addresses: hinges and slides);
      actuator_names: (nu,); actuated: (nu,) dof of each actuator; arm_dofs: the shoulder dofs
        (empty for bound arms); joint_swap, actuator_swap: the legs' relabelling.
    """

    def __init__(self, model: mujoco.MjModel):
        m = self.model = model
        self.joint_names = tuple(m.joint(j).name for j in range(m.njnt))
        self._qpos_adr = {name: int(m.jnt_qposadr[j]) for j, name in enumerate(self.joint_names)}
        self.actuator_names = tuple(m.actuator(a).name for a in range(m.nu))
        self.actuated = np.array([m.jnt_dofadr[m.actuator_trnid[a, 0]] for a in range(m.nu)], dtype=int)
        self.arm_dofs = np.array([self.dof(n) for n in ARM_JOINTS if n in self.joint_names], dtype=int)
        self.joint_swap = swap_permutation(self.joint_names)
        self.actuator_swap = swap_permutation(self.actuator_names)
        self._contact_geoms = [m.geom(name).id for name in CONTACTS]
        self._floor = m.geom("floor").id

    @classmethod
    def of(cls, arms: ArmConfig | str) -> Physics:
        """The read-out of an arm configuration's model (shared, do not edit its model)."""
        return _physics(as_arms(arms).fixed())

    def check_gait(self, gait: Gait) -> None:
        """ValueError unless a gait's joint and actuator names are this model's, in its order."""
        for key, names in (("joint_names", self.joint_names), ("actuator_names", self.actuator_names)):
            got = getattr(gait.meta, key)
            if tuple(got) != names:
                raise ValueError(f"gait {key} must be {list(names)} for {gait.arms}; got {list(got)}")

    def touching(self, data: mujoco.MjData) -> np.ndarray:
        """(4,) 1.0 where the contact geoms of :data:`CONTACTS` (heel_1, toe_1, heel_2, toe_2) touch the
        floor in ``data``'s current contacts, else 0.0."""
        flags = np.zeros(len(CONTACTS))
        floor, geoms = self._floor, self._contact_geoms
        for a, b in zip(data.contact.geom1.tolist(), data.contact.geom2.tolist()):
            if floor in (a, b):
                other = b if a == floor else a
                if other in geoms:
                    flags[geoms.index(other)] = 1.0
        return flags

    def on_floor(self, data: mujoco.MjData, tolerance: float = 1e-5) -> np.ndarray:
        """(4,) 1.0 where the contact geoms of :data:`CONTACTS` lie within ``tolerance`` (m) of the floor, by
        ``mj_geomDistance`` at ``data``'s positions: the feet a placed state (a reset onto a gait) stands on,
        which MuJoCo's contacts list only once a step has pressed them in (a geom resting at +1 um is none)."""
        return np.array(
            [
                float(mujoco.mj_geomDistance(self.model, data, geom, self._floor, 1.0, None) <= tolerance)
                for geom in self._contact_geoms
            ]
        )

    # indices by name
    def qpos_index(self, joint: str) -> int:
        """qpos address of a joint."""
        try:
            return self._qpos_adr[joint]  # a dict: read-outs run in the env's step loop
        except KeyError:
            raise ValueError(f"no joint {joint!r} in the model; joints are {', '.join(self.joint_names)}") from None

    def dof(self, joint: str) -> int:
        """qvel address of a joint."""
        try:
            return int(self.model.joint(joint).dofadr[0])
        except KeyError:
            raise ValueError(f"no joint {joint!r} in the model; joints are {', '.join(self.joint_names)}") from None

    def actuator_index(self, actuator: str) -> int:
        """Column of an actuator in ctrl (and in a gait's tau)."""
        try:
            return self.actuator_names.index(actuator)
        except ValueError:
            raise ValueError(
                f"no actuator {actuator!r} in the model; actuators are {', '.join(self.actuator_names)}"
            ) from None

    def dofs(self, joints: Iterable[str]) -> np.ndarray:
        """qvel addresses of joints, (len(joints),)."""
        return np.array([self.dof(j) for j in joints], dtype=int)

    @functools.cached_property
    def joints(self) -> np.ndarray:
        """The dofs of the internal joints (everything but the root), in qpos order."""
        return self.dofs([j for j in self.joint_names if j not in ROOT_JOINTS])

    # the robot's numbers, from the model
    @functools.cached_property
    def gravity(self) -> float:
        """m/s^2."""
        return float(-self.model.opt.gravity[2])

    @functools.cached_property
    def total_mass(self) -> float:
        """kg."""
        return float(self.model.body_subtreemass[0])

    @property
    def weight(self) -> float:
        """m g, N."""
        return self.total_mass * self.gravity

    @functools.cached_property
    def sole_length(self) -> float:
        """Lp: heel to toe along the sole, m."""
        m = self.model
        return float(m.site("toe_1").pos[0] - m.site("heel_1").pos[0])

    @functools.cached_property
    def hip_offset(self) -> float:
        """Height of the hip (torso frame) above the floor at root_z = 0, m."""
        return float(self.model.body("torso").pos[2])

    @functools.cached_property
    def torque_limit(self) -> np.ndarray:
        """|Gamma| bound of each actuator, (nu,) N m: the MJCF's ``ctrlrange``."""
        return cast(np.ndarray, self.model.actuator_ctrlrange[:, 1].copy())

    @functools.cached_property
    def arm(self) -> ArmPendulum:
        """Arm 1 as a pendulum about its shoulder (both arms are alike). The bound model has the
        arm's body too, welded to the torso, so the pendulum is defined for every mode."""
        m = self.model
        b = m.body("arm_1").id
        l_com = float(-m.body_ipos[b][2])
        mass = float(m.body_mass[b])
        return ArmPendulum(mass, l_com, float(m.body_inertia[b][1]) + mass * l_com**2, self.gravity)

    # read-outs of states
    def joint(self, qpos: np.ndarray, joint: str) -> np.ndarray:
        """The coordinate of one joint in a batch of states (N, nq) -> (N,)."""
        return np.asarray(qpos)[..., self.qpos_index(joint)]

    def hip_height(self, qpos: np.ndarray) -> np.ndarray:
        """Height of the hip above the floor, m, for qpos (..., nq)."""
        return cast(np.ndarray, self.joint(qpos, "root_z") + self.hip_offset)

    def torso_pitch(self, qpos: np.ndarray) -> np.ndarray:
        """root_pitch, rad (positive: leaning forward), for qpos (..., nq)."""
        return self.joint(qpos, "root_pitch")

    def foot_pitch(self, qpos: np.ndarray, foot: int) -> np.ndarray:
        """Pitch of foot ``foot`` (1 or 2), rad (0 flat; positive: toe down, heel up), for qpos (..., nq): the
        planar chain's angles from the torso to the foot summed."""
        return cast(
            np.ndarray, sum(self.joint(qpos, j) for j in ("root_pitch", f"hip_{foot}", f"knee_{foot}", f"ankle_{foot}"))
        )

    def rollout_states(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(time (N,), qpos (N, nq), qvel (N, nv)) of ``mujoco.rollout`` states (N, size) of the
        full-physics layout, the offsets of each field from ``mj_stateSize``."""
        m, bits = self.model, mujoco.mjtState
        start = {}
        offset = 0
        for field in (bits.mjSTATE_TIME, bits.mjSTATE_QPOS, bits.mjSTATE_QVEL):
            start[field] = offset
            offset += mujoco.mj_stateSize(m, field)
        q0, v0 = start[bits.mjSTATE_QPOS], start[bits.mjSTATE_QVEL]
        return state[:, start[bits.mjSTATE_TIME]], state[:, q0 : q0 + m.nq], state[:, v0 : v0 + m.nv]

    def sensor(self, sensordata: np.ndarray, name: str) -> np.ndarray:
        """The readings of one sensor in a batch of sensordata (N, nsensordata) -> (N, dim)."""
        s = self.model.sensor(name)
        return np.asarray(sensordata)[:, s.adr[0] : s.adr[0] + s.dim[0]]

    def arm_coordinates(self, qpos: np.ndarray) -> np.ndarray:
        """The shoulder angles (or rates, given qvel), (..., 2); (..., 0) for bound arms."""
        return np.asarray(qpos)[..., self.arm_dofs]


@functools.lru_cache(maxsize=32)
def _physics(arms: ArmConfig) -> Physics:
    return Physics(load_model(arms))
