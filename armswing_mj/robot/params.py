"""What the paper leaves open: the limits and margins of the optimal gait, and the problem variants.

The robot's own numbers (Table 1, gravity, the actuators' torque limits) are the MJCF's, read
through :class:`armswing_mj.robot.physics.Physics`. Each open parameter is declared here once, with
its unit, default and admissible values (docs/spec.md section 4).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Sequence
from typing import Any, cast

import numpy as np


def check_number(
    value: object, *, name: str, unit: str, minimum: float = 0.0, strict: bool = False, alternative: str = ""
) -> float:
    """``value`` as a finite float above ``minimum`` (``> minimum`` if ``strict``, else ``>=``), in ``unit``;
    otherwise ValueError saying what was expected (``alternative``: another admissible word) and what came."""
    bound = f"{'>' if strict else '>='} {minimum:g}"
    try:
        if isinstance(value, bool):
            raise TypeError
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number {bound} in {unit}{alternative}; got {value!r}") from None
    if not (math.isfinite(v) and (v > minimum if strict else v >= minimum)):
        raise ValueError(f"{name} must be a finite number {bound} in {unit}; got {value!r}")
    return v


#: Samples of double and single support of a step (n_ds, n_ss; odd, for Simpson's rule) unless a
#: solve asks for others: a long double support whose front foot loads fast needs more
#: (docs/resonance_held_T/: 21 in double support).
DEFAULT_SAMPLES = (11, 31)
#: Samples of toe support (heel-off, :data:`armswing_mj.robot.phases.HEEL_OFF`; odd): 11 leave the bound 2 m/s optimum's
#: toe support inconsistent in MuJoCo (relative defect 0.0103, the torques' spline between samples), 21 resolve it (0.00098).
TOE_SAMPLES = 21
#: The largest sample count of a phase a solve takes (its cost grows with the samples; 21 + 31 solve in minutes).
MAX_SAMPLES = 101
SAMPLES_RULE = (
    f"[n_ds, n_ss]: odd sample counts 3-{MAX_SAMPLES} of double and single support "
    f"(default [{DEFAULT_SAMPLES[0]}, {DEFAULT_SAMPLES[1]}])"
)


def check_samples(value: object) -> tuple[int, int]:
    """(n_ds, n_ss) of a solve: two odd integers in [3, MAX_SAMPLES] (Simpson's rule); ValueError otherwise."""
    if not (
        isinstance(value, list | tuple)
        and len(value) == 2
        and all(isinstance(n, int) and not isinstance(n, bool) and 3 <= n <= MAX_SAMPLES and n % 2 for n in value)
    ):
        raise ValueError(f"samples must be {SAMPLES_RULE}, got {value!r}")
    return value[0], value[1]


#: Iteration cap of one solve: SLSQP crawls for several hundred iterations on some passive-arm
#: optima of the paper's problem before it meets its tolerance (on 21 samples of double support,
#: over a thousand: docs/resonance_held_T/).
MAX_ITERATIONS = 1000
#: Starts of a cold point's multi-start: the seeded guesses (three for arm modes, one for bound arms), then
#: Sobol starts (armswing_mj/optim/pipeline.py).
DEFAULT_STARTS = 8
#: Heights and loop-reach margins enter the gait's constraint rows in this unit, m (1 cm): order one.
HEIGHT_SCALE = 0.01
#: Scale of the passive-arm periodicity residuals (eq. 10) in the constraint rows: the two arm angles
#: in rad, their rates in units of 10 rad/s.
PERIODICITY_SCALE = (1.0, 1.0, 0.1, 0.1)
#: RK4 steps of the passive arms (eq. 9) per sample interval of the gait.
ARM_SUBSTEPS = 4


#: The highest walking speed asked of the optimiser, m/s: a Froude number V^2 / (g l) of 1 with l the
#: standing hip height (0.848 m; tests/test_model.py holds it against the MJCF). Above it gravity cannot
#: keep the body on a stance leg that vaults over the foot (the inverted pendulum's bound): no walking gait,
#: so a solve there only burns minutes before failing.
MAX_WALKING_SPEED = 2.88


def check_speed(speed: object) -> float:
    """Walking speed V as a float in m/s, finite, > 0 and at most :data:`MAX_WALKING_SPEED`, else ValueError."""
    v = check_number(speed, name="speed", unit="m/s", strict=True)
    if v > MAX_WALKING_SPEED:
        raise ValueError(
            f"speed must be at most {MAX_WALKING_SPEED} m/s (Froude number 1: no walking gait above); got {speed!r}"
        )
    return v


@dataclasses.dataclass(frozen=True)
class Bound:
    """A closed interval [lower, upper] with its unit."""

    lower: float
    upper: float
    unit: str

    def __post_init__(self) -> None:
        if not self.lower <= self.upper:
            raise ValueError(f"Bound needs lower <= upper, got [{self.lower}, {self.upper}]")


#: What :attr:`GaitLimits.arm_angle` may be: the arm's angle from the vertical, or the shoulder joint's.
ARM_ANGLES = ("vertical", "torso")


@dataclasses.dataclass(frozen=True)
class GaitLimits:
    """Limits of the optimal gait (docs/spec.md section 4; the paper gives no numbers).

    Attributes (default; admissible values):
      mu: Coulomb friction coefficient of the optimiser, dimensionless (0.7; > 0).
        MuJoCo's contact friction is 1.0 (models/biped2d.xml), a margin for replay.
        The torque limits are the MJCF's ``ctrlrange`` (150 N m legs, 60 N m shoulders).
      joint_speed_max: |qd| of every actuated or arm joint, rad/s (10; :data:`NO_RATE_LIMIT` stands for none).
      leg_torque_max: |Gamma| of the hip, knee and ankle motors, N m (None: the MJCF's ``ctrlrange``, 150);
        set only to ask what a stronger motor would change (a sensitivity study).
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
      passive_shoulder_limits: whether unactuated shoulders keep the shoulder range and the joint
        rate limit too (paper False: eq. 17-18 run over the actuated joints, "n = 6 or 8 depending on if
        the arms are actuated"; ``margins`` True, as before issue 32).
      arm_angle: the angle the shoulder range bounds: ``"vertical"`` the arm's angle from the vertical,
        root_pitch + shoulder (the paper's q6: "the oscillations of arms with respect to the vertical
        axis", Sect. 4.3 on Fig. 16, with |q6| <= 60 deg in Fig. 4); ``"torso"`` the shoulder joint's,
        relative to the torso (``margins``). The rate limit is the joint's (the motor's) either way.
    """

    mu: float = 0.7
    joint_speed_max: float = 10.0
    leg_torque_max: float | None = None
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
    passive_shoulder_limits: bool = False
    arm_angle: str = "vertical"

    def __post_init__(self) -> None:
        if self.arm_angle not in ARM_ANGLES:
            raise ValueError(f"GaitLimits.arm_angle must be one of {', '.join(ARM_ANGLES)}, got {self.arm_angle!r}")
        for name in ("mu", "joint_speed_max", "leg_torque_max"):
            value = getattr(self, name)
            if value is None and name == "leg_torque_max":
                continue
            if isinstance(value, bool) or not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"GaitLimits.{name} must be a positive finite number, got {value!r}")

    def replaced(self, overrides: dict[str, Any]) -> GaitLimits:
        """These limits with ``overrides`` (the keys of :data:`OPEN_LIMITS`: numbers, ranges as [lower,
        upper], ``"none"`` for no joint rate limit); ValueError naming the key for another key or value."""
        changes: dict[str, Any] = {}
        for key, value in overrides.items():
            if key not in OPEN_LIMITS:
                raise ValueError(f"unknown limit {key!r}; the limits are {', '.join(OPEN_LIMITS)}")
            if key == "joint_speed_max" and value == "none":
                value = NO_RATE_LIMIT
            current = getattr(self, key)
            if key == "passive_shoulder_limits":
                value = {"yes": True, "no": False}.get(value, value) if isinstance(value, str) else value
                if not isinstance(value, bool):
                    raise ValueError(f"limit {key} must be yes or no, got {value!r}")
            elif key == "arm_angle":
                if value not in ARM_ANGLES:
                    raise ValueError(f"limit {key} must be one of {', '.join(ARM_ANGLES)}, got {value!r}")
            elif isinstance(current, Bound):
                if not (
                    isinstance(value, list | tuple)
                    and len(value) == 2
                    and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
                    and all(math.isfinite(v) for v in value)
                    and value[0] <= value[1]
                ):
                    raise ValueError(f"limit {key} must be [lower, upper] in {current.unit}, got {value!r}")
                value = Bound(float(value[0]), float(value[1]), current.unit)
            elif key in _MARGINS:
                value = check_number(value, name=f"limit {key}", unit=OPEN_LIMITS[key])
            changes[key] = value
        return dataclasses.replace(self, **changes)

    def joint_range(self, joint: str) -> Bound:
        """The range of a joint by its MJCF name (``hip_1``, ``root_pitch``, ...)."""
        kind = joint.rsplit("_", 1)[0]
        if kind == "root":
            return self.pitch
        if kind not in ("hip", "knee", "ankle", "shoulder"):
            raise ValueError(f"no range for joint {joint!r}: expected a hip, knee, ankle, shoulder or root_pitch joint")
        return cast(Bound, getattr(self, kind))

    def joint_limits(self, names: Sequence[str], passive: Collection[str] = ()) -> JointLimits:
        """The joint range and rate rows (eq. 17-18) of a model whose joints (one dof each, in qpos
        order) are ``names``, ``passive`` the unactuated ones: every joint but the root's position has
        a range (root_pitch the torso's, :attr:`pitch`), every joint but the root's a rate limit;
        passive shoulders neither unless :attr:`passive_shoulder_limits`; a shoulder's range on the
        arm's angle from the vertical if :attr:`arm_angle` says so."""
        index = {n: i for i, n in enumerate(names)}
        rows, lower, upper, labels, rates = [], [], [], [], []
        for i, name in enumerate(names):
            if name in ("root_x", "root_z"):
                continue
            if name in passive and not self.passive_shoulder_limits:
                continue
            row = np.zeros(len(names))
            row[i] = 1.0
            if name.startswith("shoulder") and self.arm_angle == "vertical":
                row[index["root_pitch"]] = 1.0
            bound = self.joint_range(name)
            rows.append(row)
            lower.append(bound.lower)
            upper.append(bound.upper)
            labels.append(name)
            if name != "root_pitch":
                rates.append(i)
        return JointLimits(
            np.array(rows).reshape(-1, len(names)), np.array(lower), np.array(upper), tuple(labels), tuple(rates)
        )


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """The joint range and rate rows of a model (:meth:`GaitLimits.joint_limits`).

    Attributes:
      angles: (r, nq) the angle each range row bounds, a row of qpos (a joint's, or root_pitch +
        shoulder for an arm's angle from the vertical). lower, upper: (r,) its bounds, rad.
      names: (r,) the joint of each range row. rates: the qvel indices with a rate limit.
    """

    angles: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    names: tuple[str, ...]
    rates: tuple[int, ...]


DEFAULT_LIMITS = GaitLimits()
#: A joint rate limit that no walking gait reaches, rad/s: what "no rate limit" means to the optimiser
#: (its constraints are scaled by the limit, so it stays finite).
NO_RATE_LIMIT = 1000.0
#: Every limit a solve may set (``--limit KEY=VALUE``, ``limits=`` of :func:`armswing_mj.api.optimize`, a
#: study chain's ``"limits"``), with its unit: set on top of the problem variant's margins (a margin set so
#: makes the problem ``custom``). The defaults are :data:`DEFAULT_LIMITS`' (the paper's problem).
OPEN_LIMITS = {
    "mu": "friction coefficient (1)",
    "joint_speed_max": "rad/s, or 'none'",
    "leg_torque_max": "N m (hip, knee, ankle)",
    "clearance": "m, peak of the swing foot's height floor",
    "zmp_margin": "m, inside each end of the sole",
    "normal_force_min": "fraction of the weight, each DS contact",
    "hip": "[lower, upper] rad",
    "knee": "[lower, upper] rad",
    "ankle": "[lower, upper] rad",
    "shoulder": "[lower, upper] rad",
    "pitch": "[lower, upper] rad (root_pitch)",
    "step_length": "[lower, upper] m",
    "ds_ratio": "[lower, upper] of T",
    "passive_shoulder_limits": "yes or no: unactuated shoulders in the shoulder range and the rate limit too",
    "arm_angle": "vertical (the arm's from the vertical) or torso (the shoulder joint's): what the shoulder range bounds",
}
#: The limits the problem variants set (their margins).
_MARGINS = ("clearance", "zmp_margin", "normal_force_min")


def parse_limit(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` of the command line as (key, value): a number, ``none`` (joint_speed_max), or a range
    ``LOWER:UPPER``; ValueError naming what was expected (the value checked by :meth:`GaitLimits.replaced`)."""
    key, sep, raw = str(text).partition("=")
    key = key.strip()
    if not sep or key not in OPEN_LIMITS:
        raise ValueError(f"expected KEY=VALUE with KEY one of {', '.join(OPEN_LIMITS)}; got {text!r}")
    try:
        if key in ("passive_shoulder_limits", "arm_angle"):
            value: Any = raw.strip()
        elif isinstance(getattr(DEFAULT_LIMITS, key), Bound):
            lower, upper = raw.split(":")
            value = [float(lower), float(upper)]
        else:
            value = "none" if raw.strip() == "none" and key == "joint_speed_max" else float(raw)
    except ValueError:
        raise ValueError(f"limit {key} must be {OPEN_LIMITS[key]}; got {raw!r}") from None
    DEFAULT_LIMITS.replaced({key: value})  # the value's own rules (a positive mu, lower <= upper, ...)
    return key, value


#: Problem variants: the margins and arm limits each one sets on top of the other limits. ``paper``
#: is the paper's problem (Sect. 3, eq. 12-18; swing clearance > 0 with a 1 mm epsilon; the range
#: and rate limits on the actuated joints only, the arms' range on their angle from the vertical);
#: ``margins`` adds the project's robustness margins that a MuJoCo replay needs (swing clearance
#: profile 2 cm, ZMP 2 cm inside the sole, 5% of the weight on each double-support contact) and keeps
#: every shoulder within +-60 deg of the torso and 10 rad/s. ``limited_arms`` is the paper's problem
#: with the arms limited as ``margins`` limits them (this project's ``paper`` before issue 32: the
#: folders solved so say so in their configurations), to measure what the arm limits do.
PROBLEMS: dict[str, dict[str, Any]] = {
    "paper": {
        "clearance": 0.001,
        "zmp_margin": 0.0,
        "normal_force_min": 0.0,
        "passive_shoulder_limits": False,
        "arm_angle": "vertical",
    },
    "margins": {
        "clearance": 0.02,
        "zmp_margin": 0.02,
        "normal_force_min": 0.05,
        "passive_shoulder_limits": True,
        "arm_angle": "torso",
    },
    "limited_arms": {
        "clearance": 0.001,
        "zmp_margin": 0.0,
        "normal_force_min": 0.0,
        "passive_shoulder_limits": True,
        "arm_angle": "torso",
    },
}


def check_problem(name: object) -> str:
    """Return ``name`` if it is a problem variant, else raise ValueError."""
    if name not in PROBLEMS:
        raise ValueError(f"problem variant must be one of {', '.join(PROBLEMS)}; got {name!r}")
    return name


def problem_limits(name: str, limits: GaitLimits = DEFAULT_LIMITS) -> GaitLimits:
    """``limits`` with the margins of problem variant ``name``."""
    return dataclasses.replace(limits, **PROBLEMS[check_problem(name)])


def solve_limits(problem: str, overrides: dict[str, Any] | None = None) -> GaitLimits:
    """The limits of a solve: problem variant ``problem``'s, then ``overrides`` (:data:`OPEN_LIMITS`) on top."""
    return problem_limits(problem).replaced(overrides or {})


def limits_record(limits: GaitLimits) -> dict[str, Any]:
    """The limits of :data:`OPEN_LIMITS` as JSON values (ranges [lower, upper]; leg_torque_max None: the
    MJCF's): what a gait file's ``meta.limits`` records."""
    out = {}
    for key in OPEN_LIMITS:
        value = getattr(limits, key)
        out[key] = [value.lower, value.upper] if isinstance(value, Bound) else value
    return out


def limits_tag(limits: GaitLimits) -> str:
    """The file-name tag of a solve's limits: "" for the paper's problem, "_margins" for the margins
    variant, else "_PROBLEM-HASH" (problem_of, and the first 8 hex digits of the SHA-256 of
    :func:`limits_record`), so that optima of two problems never share a file name."""
    import hashlib
    import json

    for name in PROBLEMS:
        if limits == problem_limits(name):
            return "" if name == "paper" else f"_{name}"
    digest = hashlib.sha256(json.dumps(limits_record(limits), sort_keys=True).encode()).hexdigest()[:8]
    return f"_{problem_of(limits)}-{digest}"


def problem_of(limits: GaitLimits) -> str:
    """The name of the variant whose margins ``limits`` have, or "custom"."""
    for name, margins in PROBLEMS.items():
        if all(getattr(limits, k) == v for k, v in margins.items()):
            return name
    return "custom"
