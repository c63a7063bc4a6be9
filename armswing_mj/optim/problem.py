"""The optimal-gait problem of one mode and speed: what fixes it, and its rows (docs/spec.md section 4).

The problem is written once, as the CasADi transcription (:mod:`armswing_mj.optim.transcription`);
:func:`armswing_mj.optim.evaluation.evaluate` evaluates it at a variable vector, and MuJoCo judges the
result (:mod:`armswing_mj.robot.laws`).

Every constraint is written g >= 0 and scaled to order one: forces by the
weight m g, moments by m g Lp, torques by their limit, rates by their limit,
heights in cm. The groups (each a row block) are:

============  ==================================================================
group         law, on which samples
============  ==================================================================
reach         loop closure possible (two-link reach margin), boundaries + DS
friction_ds   fz >= fz_min, mu fz -+ fx >= 0 at heel_1 and toe_2, DS samples
friction_ss   fz >= 0, mu fz -+ fx >= 0 for foot 1's wrench, SS samples
zmp_ss        -lp + e <= ZMP - ankle <= ld - e, e the ZMP margin (as -my - e fz >= 0,
              (Lp - e) fz + my >= 0), SS
impulse       friction and ZMP (with its margin) of the impact impulse
takeoff       vertical velocity of heel_2 and toe_2 just after impact >= 0
clearance     swing heel_2, toe_2 height >= clearance * 4 s (1 - s) in SS, s the SS
              time fraction (not where they touch: toe_2 at Tds, heel_2 at T);
              no penetration in DS: toe_1 and heel_2 >= 0
torque        |tau_i| <= limit, all samples
speed         |qd_j| <= limit for every non-root joint, all samples
range         joint and torso-pitch ranges, all samples
============  ==================================================================

The criterion C = (1/d) int_0^T tau^T tau dt (N^2 m s) is integrated with
Simpson's rule on each phase's uniform samples (the tau of the file).

Samples: ``n_ds`` uniform points on [0, Tds] and ``n_ss`` on [Tds, T], both
ends included, so the impact instant appears twice (last DS, first SS sample).
"""

from __future__ import annotations

from typing import cast

from armswing_mj.optim.variables import GaitLayout
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.biped import Biped
from armswing_mj.robot.params import ARM_SUBSTEPS, DEFAULT_LIMITS, DEFAULT_SAMPLES, TOE_SAMPLES, GaitLimits, check_speed
from armswing_mj.robot.phases import WALK, GaitStructure


class GaitProblem:
    """The optimal gait for an arm configuration and a speed: model, variables, samples, limits.

    Args:
      arms: the :class:`ArmConfig` (a mode name: its arms without a spring); a free stiffness is a
        variable, its ``stiffness`` the start value.
      speed: V in m/s.
      n_ds, n_ss: samples of double and single support (odd, >= 3: Simpson's rule).
      limits: the gait limits (used when no ``biped`` is given).
      arm_substeps: RK4 steps of passive arms (eq. 9) per sample interval, and of the foot's rotation in
        toe support.
      structure: the gait's phases and their contacts (:mod:`armswing_mj.robot.phases`): ``WALK``, the
        paper's step, or ``HEEL_OFF`` (bound and active arms).
      n_toe: samples of toe support (odd, >= 3), with ``HEEL_OFF``.

    Attributes: biped, layout (:class:`GaitLayout`), speed, weight (N); structure; n_toe (0 without a toe
    support); free: the dofs of the layout's
    free joints; arms: the passive-arm dofs (integrated); joint_limits: the joint range and rate rows of eq. 17-18
    (:meth:`GaitLimits.joint_limits`: passive shoulders unlimited in the paper's problem).
    """

    def __init__(
        self,
        arms: ArmConfig | str,
        speed: float,
        *,
        n_ds: int = DEFAULT_SAMPLES[0],
        n_ss: int = DEFAULT_SAMPLES[1],
        limits: GaitLimits = DEFAULT_LIMITS,
        biped: Biped | None = None,
        arm_substeps: int = ARM_SUBSTEPS,
        structure: GaitStructure = WALK,
        n_toe: int = TOE_SAMPLES,
    ):
        self.speed = check_speed(speed)
        toe = structure.toe_support
        n_toe = n_toe if toe else 0
        if min(n_ds, n_ss) < 3 or n_ds % 2 == 0 or n_ss % 2 == 0 or (toe and (n_toe < 3 or n_toe % 2 == 0)):
            raise ValueError(
                f"sample counts must be odd and >= 3 (Simpson's rule); got n_ds={n_ds}, n_ss={n_ss}"
                + (f", n_toe={n_toe}" if toe else "")
            )
        self.biped = b = biped if biped is not None else Biped(arms, limits=limits)
        structure.check_arms(b.mode)
        self.structure, self.n_toe = structure, n_toe
        self.layout = GaitLayout(b.arm_config, limits=b.limits, structure=structure)
        if cast(ArmConfig, self.layout.arms).mode != b.mode:
            raise ValueError(f"layout mode {self.layout.mode!r} does not match the model's {b.mode!r}")
        self.n_ds, self.n_ss, self.arm_substeps = n_ds, n_ss, arm_substeps
        self.weight = b.weight
        self.free = b.dofs(self.layout.joints_free)
        self.arms = b.passive_arms
        self.joint_limits = b.limits.joint_limits(b.joint_names, {b.joint_names[i] for i in self.arms})

    @property
    def size(self) -> int:
        return self.layout.size
