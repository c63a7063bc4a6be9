"""The starts of a multi-start (:mod:`armswing_mj.optim.pipeline`): the default guess with the arms seeded on
each branch (:func:`arm_seed`), the seeded Sobol starts about those seeds (:func:`guess_starts`), and the
starts from other optima, as they are and with their arms on the other branch (:func:`warm_starts`)."""

from __future__ import annotations

import dataclasses
from typing import cast

import numpy as np
import scipy.stats

from armswing_mj.optim.evaluation import evaluate
from armswing_mj.optim.guess import initial_guess
from armswing_mj.optim.passive_arms import arm_swing
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait
from armswing_mj.robot.physics import Physics

#: Half-widths of the box about the default guess that the Sobol starts fill, by variable group
#: (rad, rad/s, relative to the guess's step length, 1, rad); the other variables stay at the guess.
START_BOX = {"q": 0.1, "v": 1.0, "step_length": 0.1, "ds_ratio": 0.06, "arm_angle": 0.4}


#: Range of the arm amplitude (rad) of the Sobol starts about a swinging seed (:func:`arm_seed`).
START_AMPLITUDE = (0.2, 1.0)


#: Arm amplitude of the branch seeds, rad.
ARM_SEED_AMPLITUDE = 0.5


def warm_start(gait: Gait, problem: GaitProblem) -> np.ndarray:
    """Variables of a neighbouring solution, for ``problem``: every variable the gait has by name,
    the arms' from the default guess where it has none (a bound-arm optimum starts passive arms
    hanging still) and its k for a free stiffness.

    The joint rates are scaled by the ratio of the speeds (a gait at speed V sweeps the same
    angles in a time proportional to 1/V).
    """
    names, recorded = list(gait.meta.variable_names or []), gait.meta.variables
    if not names or recorded is None:
        raise ValueError("warm start needs a gait file with its optimisation variables (meta.variable_names)")
    lay = problem.layout
    assert isinstance(lay.arms, ArmConfig)  # GaitLayout makes it one
    values = dict(zip(names, recorded))
    values.setdefault("stiffness", gait.stiffness)
    missing = [n for n in lay.names if "shoulder" not in n and n != "stiffness" and n not in values]
    if missing:
        raise ValueError(
            f"warm start needs a gait with every leg and timing variable of the {lay.mode} layout; "
            f"a {gait.mode} gait lacks {', '.join(missing)}"
        )
    guess = initial_guess(problem.biped, lay, problem.speed)
    x = np.array([values.get(n, g) for n, g in zip(lay.names, guess)], float)
    if lay.arms.swinging_freely and "arm_0.shoulder_1" not in values:
        x[lay.slice("arm_0")] = 0.0
    ratio = problem.speed / float(gait.meta.speed)
    for group in ("v_ds", "v_end"):
        x[lay.slice(group)] *= ratio
    if lay.arms.swinging_freely:
        x[lay.slice("arm_0")][2:] *= ratio
    lo, hi = lay.bounds()
    return cast(np.ndarray, np.clip(x, lo, hi))


def warm_starts(
    problem: GaitProblem, gait: Gait, label: str | None = None, branch: str | None = None, reseed: bool = True
) -> list[Start]:
    """A neighbouring optimum as starts: as it is and, for arm modes, with its arms re-seeded on
    the other branch (:func:`arm_seed`; both branches if its arms are still), at its amplitude.
    With ``branch``, only the starts on that branch; without ``reseed``, the gait as it is only (or,
    off ``branch``, re-seeded on it).
    Branches of a chain can cross: the opposite-phase optimum may be the lower one at one
    speed and the in-phase one at the next."""
    label = label or f"warm {gait.meta.speed:g} m/s, k {gait.stiffness:g}"
    x = warm_start(gait, problem)
    starts = [Start(label, x, False)]
    if cast(ArmConfig, problem.layout.arms).has_shoulders:
        amplitude, phase = ARM_SEED_AMPLITUDE, "still"
        if gait.arms.has_shoulders:
            degrees, phase = arm_swing(Physics.of(gait.arms).arm_coordinates(gait.qpos))
            amplitude = np.radians(degrees) if degrees > 5.0 else ARM_SEED_AMPLITUDE
        for other in ("opposite", "in phase"):
            if other != phase and branch in (None, other) and (reseed or branch is not None):
                starts.append(Start(f"{label}, arms {other}", arm_seed(problem, x, other, amplitude), False))
        if branch is not None and phase != branch:
            starts = starts[1:]  # the gait as it is lies on the other branch
    return starts


@dataclasses.dataclass(frozen=True)
class Start:
    """One start of a multi-start: a label, the variables, whether a failed solve is tried again by
    continuation of the margins, and the arms of a guess start (``opposite``, ``in phase``, ``still``;
    empty for bound arms and for starts from other optima)."""

    label: str
    x0: np.ndarray
    continuation: bool
    arms: str = ""


def arm_seed(problem: GaitProblem, x: np.ndarray, branch: str, amplitude: float = ARM_SEED_AMPLITUDE) -> np.ndarray:
    """``x`` with the arms swinging on a branch: ``opposite`` (s2 = -s1 = a cos(pi t / T), period 2T)
    or ``in phase`` (s1 = s2 = a cos(2 pi t / T), period T); both repeat after the leg swap (eq. 10).

    In the plane both arms get the same forcing, so a start with still or equal arms stays on the
    in-phase branch: the opposite branch must be seeded. Active arms take the angles at Tds and T
    and the rates at Tds and T; passive arms their state at 0.
    """
    lay = problem.layout
    assert isinstance(lay.arms, ArmConfig)  # GaitLayout makes it one
    x = x.copy()
    d, ratio = x[lay.slice("step_length")][0], x[lay.slice("ds_ratio")][0]
    step_time = d / problem.speed
    omega = np.pi / step_time if branch == "opposite" else 2 * np.pi / step_time
    sign = np.array([-1.0, 1.0]) if branch == "opposite" else np.ones(2)
    if branch not in ("opposite", "in phase"):
        raise ValueError(f"arm branch must be 'opposite' or 'in phase'; got {branch!r}")

    def state(t: float) -> tuple[np.ndarray, np.ndarray]:
        return sign * amplitude * np.cos(omega * t), -sign * amplitude * omega * np.sin(omega * t)

    if lay.arms.actuated_shoulders:
        for group_q, group_v, t in (("q_ds", "v_ds", ratio * step_time), ("q_end", "v_end", step_time)):
            angle, rate = state(t)
            names_q = [n.split(".")[1] for n in lay.names[lay.slice(group_q)]]
            names_v = [n.split(".")[1] for n in lay.names[lay.slice(group_v)]]
            for arm in range(2):
                x[lay.slice(group_q).start + names_q.index(f"shoulder_{arm + 1}")] = angle[arm]
                x[lay.slice(group_v).start + names_v.index(f"shoulder_{arm + 1}")] = rate[arm]
    elif lay.arms.swinging_freely:
        angle, rate = state(0.0)
        x[lay.slice("arm_0")] = np.concatenate([angle, rate])
    lo, hi = lay.bounds()
    return cast(np.ndarray, np.clip(x, lo, hi))


def guess_starts(problem: GaitProblem, count: int, *, seed: int = 0, branch: str | None = None) -> list[Start]:
    """The first ``count`` starts of: for arm modes, the default guess with the arms seeded in
    opposite phase, then in phase (:func:`arm_seed`), then still (with ``branch``, only the seed on
    it, and still arms for the in-phase branch, s1 = s2); for bound arms the guess; then
    quasi-random starts about those seeds in turn: the points of a scrambled Sobol sequence
    (``seed`` its scrambling) in the box :data:`START_BOX` about the seed, its arms re-seeded at an
    amplitude of :data:`START_AMPLITUDE` (one more dimension of the sequence) on a swinging seed's
    branch, clipped to the bounds, in the sequence's order, each kept only when every loop of the step closes at least as well as the guess's (a leg out of
    reach gives no motion). The same call gives the same starts on any machine: the sequence is
    integer arithmetic on a seeded PCG64 scrambling, and the filter could differ only for a point whose
    loops close to within rounding."""
    lay = problem.layout
    assert isinstance(lay.arms, ArmConfig)  # GaitLayout makes it one
    x0 = initial_guess(problem.biped, lay, problem.speed)
    if lay.arms.free:
        x0[lay.slice("stiffness")] = lay.arms.stiffness
    lo, hi = lay.bounds()
    half = np.zeros(lay.size)
    for group, scale in (("q_ds", "q"), ("q_end", "q"), ("v_ds", "v"), ("v_end", "v"), ("ds_ratio", "ds_ratio")):
        half[lay.slice(group)] = START_BOX[scale]
    half[lay.slice("step_length")] = START_BOX["step_length"] * x0[lay.slice("step_length")]
    if lay.arms.swinging_freely:
        half[lay.slice("arm_0")][:2] = START_BOX["arm_angle"]
    starts = []
    if lay.arms.has_shoulders:
        starts += [
            Start(f"guess, arms {b}", arm_seed(problem, x0, b), True, b)
            for b in ("opposite", "in phase")
            if branch in (None, b)
        ]
    if branch in (None, "in phase"):
        still = "still" if lay.arms.has_shoulders else ""
        starts.append(Start("guess" + (f", arms {still}" if still else ""), x0, True, still))
    centres = [s.arms for s in starts]
    reach = min(0.0, float(evaluate(problem, x0).motion.reach.min()))  # no worse than the guess's own loops
    sobol = scipy.stats.qmc.Sobol(lay.size + 1, scramble=True, seed=np.random.default_rng([seed, 2029]))
    drawn = 0
    while len(starts) < count:
        if drawn >= _DRAWS * count:
            raise RuntimeError(
                f"{count - len(starts)} of {count} starts missing: no closed loops in {drawn} Sobol "
                f"points about the guess (seed {seed})"
            )
        block = sobol.random(max(drawn, _BLOCK))  # the sequence in powers of two: its balance holds
        for u in block:
            drawn += 1
            arms = centres[(len(starts) - len(centres)) % len(centres)]
            amplitude = START_AMPLITUDE[0] + (START_AMPLITUDE[1] - START_AMPLITUDE[0]) * u[-1]
            centre = arm_seed(problem, x0, arms, amplitude) if arms in ("opposite", "in phase") else x0
            x = np.clip(centre + half * (2 * u[:-1] - 1), lo, hi)
            if evaluate(problem, x).motion.reach.min() >= reach:
                starts.append(Start(f"sobol {drawn}" + (f", arms {arms}" if arms else ""), x, True, arms))
                if len(starts) == count:
                    break
    return starts[:count]


#: Sobol points drawn at a time (a power of two; each further block doubles the sequence).
_BLOCK = 16


#: Sobol points per start before giving up on closing the loops.
_DRAWS = 50
