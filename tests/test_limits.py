"""The joint limits of eq. 17-18 as the paper states them, in each problem variant.

The paper limits "i = 1, ..., n where n = 6 or 8 depending on if the arms are actuated": the actuated
joints. Its active arms keep |q6| <= 60 deg, q6 the arm's angle from the vertical (root_pitch + shoulder
here). ``margins`` and ``limited_arms`` hold every shoulder, passive ones too, within +-60 deg of the
torso and 10 rad/s. The rows are written here from the paper's text, not from the code's rule, and
held against the transcription's at a step."""

import math

import numpy as np
import pytest

from armswing_mj.optim.evaluation import evaluate
from armswing_mj.optim.guess import initial_guess
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.robot.params import DEFAULT_LIMITS, parse_limit, problem_limits, problem_of

LEGS = ("hip_1", "knee_1", "ankle_1", "hip_2", "knee_2", "ankle_2")
RANGES = {
    "root_pitch": (-0.5, 0.5),
    "hip": (-1.6, 1.2),
    "knee": (0.0, 2.4),
    "ankle": (-0.9, 0.9),
    "shoulder": (-math.radians(60), math.radians(60)),
}


def _expected(problem: str, mode: str, names: list[str], qpos: np.ndarray, qvel: np.ndarray):
    """(range rows, rate rows) of eq. 17-18 at the samples, as the transcription orders them: every sample's
    lower rows, then every sample's upper rows."""
    free_arms = problem == "paper" and mode == "passive"
    limited = ["root_pitch", *LEGS] + ([] if free_arms else ["shoulder_1", "shoulder_2"])
    angles, lower, upper = [], [], []
    for name in limited:
        angle = qpos[:, names.index(name)]
        if name.startswith("shoulder") and problem == "paper":  # the arm's angle from the vertical
            angle = angle + qpos[:, names.index("root_pitch")]
        lo, hi = RANGES[name if name == "root_pitch" else name.rsplit("_", 1)[0]]
        angles.append(angle)
        lower.append(lo)
        upper.append(hi)
    a = np.array(angles).T  # (samples, rows)
    ranges = np.concatenate([(a - lower).ravel(), (upper - a).ravel()])
    rates = qvel[:, [names.index(n) for n in limited if n != "root_pitch"]]
    speed = np.concatenate([((10 - rates) / 10).ravel(), ((10 + rates) / 10).ravel()])
    return ranges, speed


@pytest.mark.parametrize("problem", ["paper", "margins", "limited_arms"])
@pytest.mark.parametrize("mode", ["active", "passive"])
def test_the_range_and_rate_rows_are_eq_17_18_of_the_problem(problem, mode):
    gp = GaitProblem(mode, 1.0, limits=problem_limits(problem))
    x = initial_guess(gp.biped, gp.layout, 1.0)
    ev = evaluate(gp, x)
    names = list(gp.biped.joint_names)
    ranges, speed = _expected(problem, mode, names, ev.motion.qpos, ev.motion.qvel)
    groups = dict(ev.groups)
    assert ev.constraints[groups["range"]] == pytest.approx(ranges, abs=1e-12)
    assert ev.constraints[groups["speed"]] == pytest.approx(speed, abs=1e-12)


def test_the_passive_arms_start_where_the_problem_lets_them():
    """The passive arms' state at t = 0 (variables): within +-60 deg and 10 rad/s where the shoulders are
    limited; a half-turn and no rate limit where the paper leaves them free."""
    for problem, angle, rate in (("paper", math.pi, 1000.0), ("margins", math.radians(60), 10.0)):
        layout = GaitProblem("passive", 1.0, limits=problem_limits(problem)).layout
        lo, hi = layout.bounds()
        arm = layout.slice("arm_0")
        assert hi[arm] == pytest.approx([angle, angle, rate, rate]) and lo[arm] == pytest.approx(-hi[arm])


def test_the_arm_limits_name_their_variant_and_refuse_other_values():
    assert [problem_of(problem_limits(v)) for v in ("paper", "margins", "limited_arms")] == [
        "paper",
        "margins",
        "limited_arms",
    ]
    assert problem_of(DEFAULT_LIMITS.replaced({"arm_angle": "torso"})) == "custom"
    assert parse_limit("passive_shoulder_limits=yes") == ("passive_shoulder_limits", "yes")
    assert DEFAULT_LIMITS.replaced({"passive_shoulder_limits": "yes"}).passive_shoulder_limits is True
    with pytest.raises(ValueError, match="arm_angle must be one of vertical, torso"):
        parse_limit("arm_angle=absolute")
    with pytest.raises(ValueError, match="passive_shoulder_limits must be yes or no"):
        DEFAULT_LIMITS.replaced({"passive_shoulder_limits": 1})
