"""Optimisation variables of a cyclic gait (paper Table 2, docs/spec.md section 2).

One step at speed V is fixed by, for active arms (27 variables):

==================  =========================================  =====  =======
group               entries                                    count  unit
==================  =========================================  =====  =======
``q_ds``            hip_1 knee_1 ankle_1 hip_2 shoulder_1 _2   6      rad
``v_ds``            root_pitch hip_1 knee_1 ankle_1 hip_2 sh.  7      rad/s
``q_end``           hip_1 knee_1 ankle_1 hip_2 shoulder_1 _2   6      rad
``v_end``           hip_1 knee_1 ankle_1 hip_2 shoulder_1 _2   6      rad/s
``step_length``     d                                          1      m
``ds_ratio``        Tds / T                                    1      1
==================  =========================================  =====  =======

``q_ds`` and ``v_ds`` are the configuration and the velocities just before the
toe impact at t = Tds, ``q_end`` and ``v_end`` the state at t = T. The other
coordinates follow from the contacts: with foot 1 flat, root_pitch =
-(hip_1 + knee_1 + ankle_1); knee_2 and ankle_2 close the loop to toe_2 (at
Tds) or heel_2 (at T); the base translation puts heel_1 at x = 0. This is an
independent set of the size of Table 2 (the paper's own choice of angles is
not legible in the text; ours is documented here). Bound arms drop the
shoulders (19 variables). Passive arms drop them too and add the arm state at
t = 0 (4 variables, closed by the periodicity equalities of eq. 10); a free
shoulder stiffness adds ``stiffness`` (N m/rad). Heel-off (a structure with toe
support) adds ``toe_share`` (toe support's share of T - Tds) and the swing leg's
knee_2 and ankle_2 at T, angle and rate (``q_end_leg_2``, ``v_end_leg_2``), closed
by the landing equalities.
"""

from __future__ import annotations

import dataclasses
import math
from typing import cast

import numpy as np

from armswing_mj.robot.arms import ARM_JOINTS, ArmConfig, as_arms
from armswing_mj.robot.params import DEFAULT_LIMITS, NO_RATE_LIMIT, Bound, GaitLimits
from armswing_mj.robot.phases import WALK, GaitStructure

LEG_FREE = ("hip_1", "knee_1", "ankle_1", "hip_2")
LEG_2 = ("knee_2", "ankle_2")
#: The toe support's share of single support (heel-off): from none (the flat-foot walk) to all of it.
TOE_SHARE = Bound(0.0, 1.0, "1")
#: The bounds of a passive arm's starting angle where no range limits it (the paper's problem): a
#: half-turn either way, which a hanging arm never reaches.
FREE_ARM = Bound(-math.pi, math.pi, "rad")


@dataclasses.dataclass(frozen=True)
class GaitLayout:
    """Names, slices and bounds of the variable vector of one arm mode.

    Attributes:
      arms: the :class:`ArmConfig` (a mode name stands for its arms without a spring); a free
        stiffness is a variable.
      names: (n,) variable names ``group.joint`` or ``step_length``...
      lower, upper: (n,) bounds from :class:`GaitLimits`.
    """

    arms: ArmConfig | str = "active"
    limits: GaitLimits = DEFAULT_LIMITS
    structure: GaitStructure = WALK

    def __post_init__(self) -> None:
        object.__setattr__(self, "arms", as_arms(self.arms))

    @property
    def mode(self) -> str:
        return cast(ArmConfig, self.arms).mode

    @property
    def toe_support(self) -> bool:
        """The structure has a toe support (heel-off): foot 1's rotation about its toe integrated, the swing
        leg's state at T variables with the landing as equalities."""
        return self.structure.toe_support

    @property
    def joints_free(self) -> tuple[str, ...]:
        """Joints whose angle at Tds and T and rate at T are variables (active arms follow cubic
        polynomials too; passive arms follow eq. 9)."""
        return LEG_FREE + (ARM_JOINTS if cast(ArmConfig, self.arms).actuated_shoulders else ())

    @property
    def groups(self) -> tuple[tuple[str, tuple[str, ...]], ...]:
        groups = [
            ("q_ds", self.joints_free),
            ("v_ds", ("root_pitch",) + self.joints_free),
            ("q_end", self.joints_free),
            ("v_end", self.joints_free),
            ("step_length", ("",)),
            *((duration, ("",)) for duration in self.structure.durations),
        ]
        if self.toe_support:  # the swing leg at T: its closure to heel_2 needs the foot's rotation at T
            groups += [("q_end_leg_2", LEG_2), ("v_end_leg_2", LEG_2)]
        if cast(ArmConfig, self.arms).swinging_freely:
            groups.append(("arm_0", ("shoulder_1", "shoulder_2", "shoulder_1_rate", "shoulder_2_rate")))
        if cast(ArmConfig, self.arms).free:
            groups.append(("stiffness", ("",)))
        return tuple(groups)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"{g}.{j}" if j else g for g, joints in self.groups for j in joints)

    @property
    def size(self) -> int:
        return len(self.names)

    def slice(self, group: str) -> slice:
        start = 0
        for g, joints in self.groups:
            if g == group:
                return slice(start, start + len(joints))
            start += len(joints)
        raise ValueError(
            f"no variable group {group!r} in the {self.mode} layout; groups are {', '.join(g for g, _ in self.groups)}"
        )

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), (n,) each, in the variables' units."""
        lim = self.limits
        lo, hi = [], []
        for g, joints in self.groups:
            for j in joints:
                if g in ("q_ds", "q_end", "q_end_leg_2"):
                    b = lim.joint_range(j)
                    if j.startswith("shoulder") and lim.arm_angle == "vertical":  # the rows bound pitch + shoulder
                        b = Bound(b.lower + lim.pitch.lower, b.upper + lim.pitch.upper, b.unit)
                    lo.append(b.lower)
                    hi.append(b.upper)
                elif g in ("v_ds", "v_end", "v_end_leg_2"):
                    lo.append(-lim.joint_speed_max)
                    hi.append(lim.joint_speed_max)
                elif g == "step_length":
                    lo.append(lim.step_length.lower)
                    hi.append(lim.step_length.upper)
                elif g == "ds_ratio":
                    lo.append(lim.ds_ratio.lower)
                    hi.append(lim.ds_ratio.upper)
                elif g == "toe_share":
                    lo.append(TOE_SHARE.lower)
                    hi.append(TOE_SHARE.upper)
                elif g == "arm_0":  # passive arms: limited as the actuated joints only in some problems
                    if j.endswith("rate"):
                        top = lim.joint_speed_max if lim.passive_shoulder_limits else NO_RATE_LIMIT
                        lo.append(-top)
                        hi.append(top)
                    else:
                        rng = lim.shoulder if lim.passive_shoulder_limits else FREE_ARM
                        lo.append(rng.lower)
                        hi.append(rng.upper)
                elif g == "stiffness":
                    lo.append(lim.stiffness.lower)
                    hi.append(lim.stiffness.upper)
        return np.array(lo), np.array(hi)

    def check(self, x: np.ndarray) -> np.ndarray:
        """x as a finite float array (n,), else ValueError."""
        a = np.asarray(x, dtype=float)
        if a.shape != (self.size,):
            raise ValueError(f"gait variables of the {self.mode} layout must have shape ({self.size},); got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(
                f"gait variables must be finite; got non-finite entries at {np.flatnonzero(~np.isfinite(a)).tolist()}"
            )
        return a
