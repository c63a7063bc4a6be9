"""The arm configuration: an arm mode and a shoulder spring, fixed or free (docs/spec.md section 1).

One validated value, parsed once at each edge (command line, env, study configuration, gait file)
and passed on whole; every rule about the arms is here, so no other module tests a mode's name.

======== ===================================== =================== ==========================
mode     shoulders                             spring k (N m/rad)  free k (optimised)
======== ===================================== =================== ==========================
bound    no joint: the arms welded to the torso none               no
active   joints with motors (cubic trajectories) k >= 0             yes, within GaitLimits
passive  joints without motors (eq. 9)          k >= 0             yes, within GaitLimits
======== ===================================== =================== ==========================
"""

from __future__ import annotations

import dataclasses

from armswing_mj.robot.params import check_number

ARM_MODES = ("bound", "active", "passive")
#: The shoulder joints of the MJCF, present in active and passive arms.
ARM_JOINTS = ("shoulder_1", "shoulder_2")
#: The word that stands for a free stiffness wherever a stiffness is written as text.
FREE = "free"


def _stiffness(value: object) -> float:
    return check_number(value, name="shoulder stiffness", unit="N m/rad", alternative=f", or {FREE!r}")


@dataclasses.dataclass(frozen=True)
class ArmConfig:
    """Arm mode and shoulder spring.

    Attributes:
      mode: ``bound``, ``active`` or ``passive``.
      stiffness: the linear shoulder spring k, N m/rad, spring reference 0 (the arm along the
        torso); for a free stiffness its start value. 0 for bound arms.
      free: k is an optimisation variable (active and passive arms only).
    """

    mode: str = "active"
    stiffness: float = 0.0
    free: bool = False

    def __post_init__(self) -> None:
        if self.mode not in ARM_MODES:
            raise ValueError(f"arm mode must be one of {', '.join(ARM_MODES)}; got {self.mode!r}")
        object.__setattr__(self, "stiffness", _stiffness(self.stiffness))
        if not isinstance(self.free, bool):
            raise ValueError(f"free must be True or False, got {self.free!r}")
        if self.mode == "bound" and (self.stiffness or self.free):
            spring = FREE if self.free else self.stiffness
            raise ValueError(f"bound arms have no shoulder joint to carry a spring; got stiffness {spring}")

    @classmethod
    def parse(cls, mode: object, stiffness: object = 0.0) -> ArmConfig:
        """From a mode and a stiffness as written by a user: a number (N m/rad) or ``"free"``."""
        if isinstance(mode, ArmConfig):
            return mode
        if stiffness == FREE:
            return cls(mode, 0.0, True)  # type: ignore[arg-type]
        return cls(mode, stiffness)  # type: ignore[arg-type]

    @property
    def has_shoulders(self) -> bool:
        """The model has shoulder joints (active and passive arms)."""
        return self.mode != "bound"

    @property
    def actuated_shoulders(self) -> bool:
        """The shoulders have motors and follow the optimiser's cubic trajectories (active arms)."""
        return self.mode == "active"

    @property
    def swinging_freely(self) -> bool:
        """The arms obey eq. 9, without motor (passive arms)."""
        return self.mode == "passive"

    @property
    def stiffness_text(self) -> str:
        """The stiffness as a user writes it: ``"free"`` or the number."""
        return FREE if self.free else f"{self.stiffness:g}"

    def fixed(self, stiffness: float | None = None) -> ArmConfig:
        """The same arms with k fixed (at ``stiffness``, default its present value)."""
        return ArmConfig(self.mode, self.stiffness if stiffness is None else stiffness, False)

    def __str__(self) -> str:
        if not self.has_shoulders:
            return "bound arms"
        return f"{self.mode} arms, k = {'free' if self.free else f'{self.stiffness:g} N m/rad'}"


def as_arms(arms: ArmConfig | str) -> ArmConfig:
    """An :class:`ArmConfig`, or a mode name standing for its arms without a spring."""
    return arms if isinstance(arms, ArmConfig) else ArmConfig(arms)
