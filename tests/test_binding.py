"""The limits an optimum touches (armswing_mj.study.binding), judged by the rows of its own problem."""

import dataclasses
import math
import pathlib

import numpy as np

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.study.binding import BOUNDS, binding, census, kinds

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCAN = ROOT / "docs" / "passive_paper" / "gaits" / "passive_k_opposite_1.0_k7.5.npz"  # limited_arms, at 60 deg


def test_a_passive_shoulder_binds_only_where_its_problem_limits_it():
    """The same samples, arms at +-60 deg of the torso and 10 rad/s: under ``limited_arms`` the shoulder range
    binds; relabelled ``paper`` (passive shoulders free, eq. 17-18 on the actuated joints) neither the shoulder
    range nor a shoulder's rate does, whatever the arms do."""
    gait = load_gait(SCAN)
    names = list(gait.meta.joint_names)
    arms = [names.index("shoulder_1"), names.index("shoulder_2")]
    assert math.degrees(np.abs(gait.qpos[:, arms]).max()) > 60 - 0.1
    assert "shoulder range" in binding(gait)
    free = dataclasses.replace(gait, meta=dataclasses.replace(gait.meta, problem="paper"))
    assert "shoulder range" not in binding(free)
    legs = [i for i, n in enumerate(names) if not n.startswith(("root", "shoulder"))]
    slow_legs = gait.qvel.copy()
    slow_legs[:, legs] *= 0.5  # every leg joint well inside 10 rad/s, the arms at 20 rad/s
    slow_legs[:, arms] = 20.0
    assert not any(label.startswith("joint rate") for label in binding(dataclasses.replace(free, qvel=slow_legs)))
    assert any(label.startswith("joint rate") for label in binding(dataclasses.replace(gait, qvel=slow_legs)))


def test_an_active_arm_binds_on_its_angle_from_the_vertical_in_the_paper_s_problem():
    """``paper``: the active arm's 60 deg is on root_pitch + shoulder; the same samples with the torso pitched by
    the arm's margin to 60 deg bind it there, the shoulder joint's own angle unchanged."""
    gait = load_gait(ROOT / "gaits" / "paper" / "active_1.0.npz")
    names = list(gait.meta.joint_names)
    pitch, arm = names.index("root_pitch"), names.index("shoulder_1")
    vertical = gait.qpos[:, pitch] + gait.qpos[:, arm]
    i = int(np.argmax(np.abs(vertical)))
    assert "shoulder range" not in binding(gait) and abs(vertical[i]) < math.radians(60) - 1e-3
    tilted = gait.qpos.copy()
    tilted[:, pitch] += np.sign(vertical[i]) * (math.radians(60) - abs(vertical[i]))
    assert "shoulder range" in binding(dataclasses.replace(gait, qpos=tilted))


def test_the_census_counts_each_optimum_once_per_kind():
    binds, total = census([ROOT / "gaits"])
    assert sum(total.values()) == len(list((ROOT / "gaits").rglob("*.npz")))
    assert set(binds) == {kind for kind, _, _ in BOUNDS}
    for kind, counts in binds.items():
        for problem, n in counts.items():
            assert 0 <= n <= total[problem], (kind, problem)
    assert kinds(["hip torque 150", "knee torque 150", "joint rate 10"]) == ["leg torque", "joint rate"]
