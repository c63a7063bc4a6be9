"""Robot geometry, inertia and gait limits: every physical number in one place.

The MJCF model (``models/biped2d.xml``) holds the same geometry and inertia
(tests pin the two to each other); :class:`BipedGeometry` exists so that code
that needs a dimension (the sole length, the ankle height) names it instead of
repeating a literal. :class:`GaitLimits` holds what the paper leaves open: the
friction coefficient, torque, velocity and joint limits of the optimiser.
"""

from __future__ import annotations

import dataclasses
import math

ARM_MODES = ("bound", "active", "passive")

LEG_JOINTS = ("hip_1", "knee_1", "ankle_1", "hip_2", "knee_2", "ankle_2")
ARM_JOINTS = ("shoulder_1", "shoulder_2")
ROOT_JOINTS = ("root_x", "root_z", "root_pitch")


@dataclasses.dataclass(frozen=True)
class LinkInertia:
    """One link of Table 1: mass (kg), CoM offset from its proximal joint (m,
    x forward and z up in the link frame), inertia about y at the CoM (kg m^2)."""

    mass: float
    com_x: float
    com_z: float
    inertia_y: float


@dataclasses.dataclass(frozen=True)
class BipedGeometry:
    """Table 1 of the paper (docs/spec.md section 1). Lengths in m."""

    femur_length: float = 0.392
    tibia_length: float = 0.392
    trunk_length: float = 0.5428  # hip to shoulder
    arm_length: float = 0.586
    sole_length: float = 0.207  # Lp
    ankle_height: float = 0.06425  # hp, ankle above the sole
    heel_back: float = 0.072  # lp, heel behind the ankle
    gravity: float = 9.81  # m/s^2

    torso: LinkInertia = LinkInertia(24.97, 0.0, 0.2013, 0.6848)
    femur: LinkInertia = LinkInertia(5.025, 0.0, -0.1685, 0.0664)
    tibia: LinkInertia = LinkInertia(2.188, 0.0, -0.1685, 0.0276)
    foot: LinkInertia = LinkInertia(0.678, 0.0135, -0.03212, 0.00175)
    arm: LinkInertia = LinkInertia(2.15, 0.0, -0.2418, 0.0578)

    @property
    def toe_front(self) -> float:
        """ld = Lp - lp, toe in front of the ankle (m)."""
        return self.sole_length - self.heel_back

    @property
    def total_mass(self) -> float:
        """kg; 45.052 for Table 1."""
        return self.torso.mass + 2 * (self.femur.mass + self.tibia.mass + self.foot.mass + self.arm.mass)

    def arm_period(self, stiffness: float = 0.0) -> float:
        """Small-oscillation period of an arm about a fixed shoulder (s), eq. 22:
        To = 2 pi sqrt(Is / (m g l + k)), Is = I + m l^2, k in N m/rad."""
        a = self.arm
        l_com = -a.com_z
        inertia_shoulder = a.inertia_y + a.mass * l_com**2
        return 2.0 * math.pi * math.sqrt(inertia_shoulder / (a.mass * self.gravity * l_com + stiffness))


@dataclasses.dataclass(frozen=True)
class Bound:
    """A closed interval [lower, upper] with its unit."""

    lower: float
    upper: float
    unit: str

    def __post_init__(self) -> None:
        if not self.lower <= self.upper:
            raise ValueError(f"Bound needs lower <= upper, got [{self.lower}, {self.upper}]")


@dataclasses.dataclass(frozen=True)
class GaitLimits:
    """Limits of the optimal gait (docs/spec.md section 4; the paper gives no numbers).

    Attributes (default; admissible values):
      mu: Coulomb friction coefficient of the optimiser, dimensionless (0.7; > 0).
        MuJoCo's contact friction is 1.0 (models/biped2d.xml), a margin for replay.
      leg_torque_max: |Gamma| of hips, knees, ankles, N m (150; equals the XML ctrlrange).
      shoulder_torque_max: |Gamma| of shoulders, N m (60; equals the XML ctrlrange).
      joint_speed_max: |qd| of every actuated or arm joint, rad/s (10).
      hip, knee, ankle, shoulder, pitch: joint ranges, rad. The knee is never
        hyperextended (knee >= 0); arms swing at most 60 deg (paper Fig. 4);
        the torso pitch (root_pitch) stays within +-0.5 rad of upright.
      clearance: peak of the lowest admissible height of the swing heel and toe in
        single support, m: the bound is clearance * 4 s (1 - s), s = (t - Tds) / Tss,
        zero at lift-off and landing. The paper asks height > 0: its variant
        takes 0.001 (a numerical epsilon); the ``margins`` variant 0.02, since an
        optimum that grazes the floor makes a contact in MuJoCo.
      zmp_margin: the ZMP stays this far inside each end of the sole in single
        support and at the impact, m (paper 0: inside; ``margins`` 0.02, since
        an optimum puts it on the edge, where the least disturbance tips the foot).
      normal_force_min: smallest normal force of a contact in double support, as a
        fraction of the weight (paper 0: fz >= 0; ``margins`` 0.05).
      The defaults are the paper's problem (``PROBLEMS["paper"]``).
      stiffness: range of a free shoulder stiffness, N m/rad ([0, 250]).
      step_length, ds_ratio: bounds of the optimisation variables d (m) and Tds/T.
    """

    mu: float = 0.7
    leg_torque_max: float = 150.0
    shoulder_torque_max: float = 60.0
    joint_speed_max: float = 10.0
    hip: Bound = Bound(-1.6, 1.2, "rad")
    knee: Bound = Bound(0.0, 2.4, "rad")
    ankle: Bound = Bound(-0.9, 0.9, "rad")
    shoulder: Bound = Bound(-math.radians(60.0), math.radians(60.0), "rad")
    pitch: Bound = Bound(-0.5, 0.5, "rad")
    clearance: float = 0.001
    zmp_margin: float = 0.0
    normal_force_min: float = 0.0
    stiffness: Bound = Bound(0.0, 250.0, "N m/rad")
    step_length: Bound = Bound(0.15, 1.2, "m")
    ds_ratio: Bound = Bound(0.02, 0.6, "1")

    def __post_init__(self) -> None:
        for name in ("mu", "leg_torque_max", "shoulder_torque_max", "joint_speed_max"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"GaitLimits.{name} must be a positive finite number, got {value!r}")

    def joint_range(self, joint: str) -> Bound:
        """The range of a joint by its MJCF name (``hip_1``, ``root_pitch``, ...)."""
        kind = joint.rsplit("_", 1)[0]
        if kind == "root":
            return self.pitch
        if kind not in ("hip", "knee", "ankle", "shoulder"):
            raise ValueError(f"no range for joint {joint!r}: expected a hip, knee, ankle, shoulder or root_pitch joint")
        return getattr(self, kind)

    def torque_max(self, joint: str) -> float:
        """|Gamma| limit of a joint's actuator, N m."""
        return self.shoulder_torque_max if joint.startswith("shoulder") else self.leg_torque_max


GEOMETRY = BipedGeometry()
DEFAULT_LIMITS = GaitLimits()

#: Problem variants: the margins each one sets on top of the other limits. ``paper`` is the
#: paper's problem (Sect. 3, eq. 12-18; swing clearance > 0 with a 1 mm epsilon); ``margins`` adds
#: the project's robustness margins that a MuJoCo replay needs (swing clearance profile 2 cm,
#: ZMP 2 cm inside the sole, 5% of the weight on each double-support contact).
PROBLEMS = {
    "paper": {"clearance": 0.001, "zmp_margin": 0.0, "normal_force_min": 0.0},
    "margins": {"clearance": 0.02, "zmp_margin": 0.02, "normal_force_min": 0.05},
}


def check_problem(name: object) -> str:
    """Return ``name`` if it is a problem variant, else raise ValueError."""
    if name not in PROBLEMS:
        raise ValueError(f"problem variant must be one of {', '.join(PROBLEMS)}; got {name!r}")
    return name  # type: ignore[return-value]


def problem_limits(name: str, limits: GaitLimits = DEFAULT_LIMITS) -> GaitLimits:
    """``limits`` with the margins of problem variant ``name``."""
    return dataclasses.replace(limits, **PROBLEMS[check_problem(name)])


def problem_of(limits: GaitLimits) -> str:
    """The name of the variant whose margins ``limits`` have, or "custom"."""
    for name, margins in PROBLEMS.items():
        if all(getattr(limits, k) == v for k, v in margins.items()):
            return name
    return "custom"
