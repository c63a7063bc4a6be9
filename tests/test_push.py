"""Push robustness (beyond the paper): the push is the impulse it says, the bisection is monotone on its
grid, the study's findings come from its table, and the env's random pushes follow the seed."""

import pathlib

import gymnasium
import mujoco
import numpy as np
import pytest

from armswing_mj.cli import main
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.model import load_model
from armswing_mj.robot.physics import Physics
from armswing_mj.study.push import findings, read_push_table, write_push_table
from armswing_mj.walk.env import CONTROL_ENV_ID as ENV_ID
from armswing_mj.walk.push import MAX_IMPULSE, PUSH_DURATION, Push, _wrench, robustness, walk_pushed
from armswing_mj.walk.reference import Reference

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"


@pytest.mark.parametrize("direction", ["forward", "backward"])
def test_the_push_delivers_its_impulse_to_the_centre_of_mass(direction):
    """Newton: with gravity off and the biped in the air, the CoM velocity changes by J / M along x, and
    the push's moment arm puts the force at the whole body's CoM height (no spin of the whole body)."""
    gait = load_gait(GAITS / "active_1.0.npz")
    model = load_model(gait.arms)
    model.opt.gravity[:] = 0.0
    # RK4 conserves momentum to round-off in generalised coordinates; the model's semi-implicit
    # implicitfast, to about 3e-4 of the push over its 100 steps
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    push = Push("mid single support", direction, 12.0)
    wrench = _wrench(model, Reference(gait), push, push.start(gait), model.body("torso").id)
    assert wrench[0] * PUSH_DURATION == pytest.approx(12.0 * (1 if direction == "forward" else -1))
    data = mujoco.MjData(model)
    data.qpos[:] = Reference(gait).sample(np.array([push.start(gait)])).qpos[0]
    data.qpos[Physics(model).qpos_index("root_z")] += 2.0  # far above the floor: no contact
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    mass = Physics(model).total_mass
    momentum, angular = mass * data.subtree_linvel[0].copy(), data.subtree_angmom[0].copy()
    data.xfrc_applied[model.body("torso").id] = wrench
    for _ in range(round(PUSH_DURATION / model.opt.timestep)):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    assert mass * data.subtree_linvel[0, 0] - momentum[0] == pytest.approx(wrench[0] * PUSH_DURATION, rel=1e-6)
    # the force acts at the CoM height: the angular momentum about the CoM barely changes (the CoM moves a
    # little in 50 ms), against the 0.2 m x J of the same push at the torso's own centre of mass
    assert abs(data.subtree_angmom[0, 1] - angular[1]) < 0.02 * abs(wrench[0]) * PUSH_DURATION * 0.2


def test_bad_pushes_are_refused():
    for kwargs, message in [
        ({"phase": "swing", "direction": "forward", "impulse": 1.0}, "push phase must be one of"),
        ({"phase": "mid single support", "direction": "up", "impulse": 1.0}, "forward or backward"),
        ({"phase": "mid single support", "direction": "forward", "impulse": -1.0}, ">= 0 in N s"),
        ({"phase": "mid single support", "direction": "forward", "impulse": True}, ">= 0 in N s"),
    ]:
        with pytest.raises(ValueError, match=message):
            Push(**kwargs)


@pytest.mark.slow
def test_the_bisection_is_monotone_on_its_grid():
    """The gait survives every sampled impulse up to its reported largest one, and fails at the smallest
    failing one the bisection reports (1 N s above)."""
    gait = load_gait(GAITS / "bound_1.0.npz")
    case = ("double support", "forward")
    (r,) = robustness(gait, [case])
    assert r.status == "bounded" and r.min_failing - r.max_impulse == 1.0 and r.walks >= 7
    grid = sorted(set(np.round(np.linspace(0, r.max_impulse, 5)).tolist()) | {r.max_impulse, r.min_failing})
    outcomes = walk_pushed(gait, [Push(*case, x) for x in grid])
    assert [o.survived for o in outcomes] == [x <= r.max_impulse for x in grid]
    assert outcomes[-1].end_time is not None and outcomes[0].recovery() == 1  # the unpushed walk is steady


def test_findings_are_computed_from_the_table(tmp_path):
    rows = []
    for mode, values in (("bound", (10.0, 20.0)), ("active", (15.0, 27.0)), ("passive", (10.0, 20.5))):
        for (phase, direction), x in zip((("double support", "forward"), ("mid single support", "backward")), values):
            rows.append(
                {
                    "gait_file": f"gaits/{mode}_1.0.npz",
                    "mode": mode,
                    "speed": 1.0,
                    "stiffness": 0.0,
                    "arm_feedback": "on" if mode == "active" else "-",
                    "phase": phase,
                    "direction": direction,
                    "max_impulse": x,
                    "min_failing": x + 1,
                    "recovery": 2,
                    "status": "bounded",
                    "walks": 8,
                }
            )
    rows.append({**rows[2], "arm_feedback": "off", "max_impulse": 12.0})
    rows.append({**rows[3], "arm_feedback": "off", "max_impulse": 21.0})
    back = read_push_table(write_push_table(tmp_path / "push.csv", rows))
    assert back == rows
    text = "\n".join(findings(back))
    assert "bound: mean 15.0 N s, worst 10 N s" in text
    assert "active against bound arms: mean largest impulse x 1.40: more robust" in text  # 21 / 15
    assert "passive, k = 0 against bound arms: mean largest impulse x 1.02: no difference" in text
    assert "(active arms, on against off): +4.5 N s on the mean largest impulse: it adds" in text  # 21 - 16.5
    assert "forward pushes are the harder" in text


@pytest.mark.slow
def test_cli_push_writes_table_figure_and_report(tmp_path, capsys):
    assert (
        main(
            [
                "push",
                str(GAITS / "bound_1.0.npz"),
                "--phase",
                "late",
                "--direction",
                "backward",
                "--out",
                str(tmp_path),
                "-q",
            ]
        )
        == 0
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["push.csv", "push.png", "report.md"]
    (row,) = read_push_table(tmp_path / "push.csv")
    assert row["phase"] == "late single support" and row["status"] in ("bounded", "beyond range")
    assert 0 <= row["max_impulse"] <= MAX_IMPULSE
    assert "largest" in capsys.readouterr().out


def _pushes(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The push schedule of a 2 s episode of the active gait (residual controller, zero action), and
    each step's push force and root_x."""
    env = gymnasium.make(
        ENV_ID,
        reference_gait=GAITS / "active_1.0.npz",
        push_impulse=(5.0, 15.0),
        push_interval=0.5,
        residual=True,
        episode_duration=2.0,
    )
    env.reset(seed=seed)
    schedule = env.unwrapped.push_schedule.copy()
    walk, truncated = [], False
    while not truncated:
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        walk.append((info["push_force"], env.unwrapped.data.qpos[0]))
        assert not terminated
    return schedule, np.array(walk)


def test_the_env_pushes_follow_the_seed():
    """The same seed gives the same pushes (and the same walk); another seed, other pushes; each push is
    50 ms of impulse / 50 ms inside its interval."""
    schedule_a, walk_a = _pushes(7)
    schedule_b, walk_b = _pushes(7)
    schedule_c, _ = _pushes(8)
    assert schedule_a.shape == (4, 3) and np.array_equal(schedule_a, schedule_b) and np.array_equal(walk_a, walk_b)
    assert not np.allclose(schedule_a, schedule_c)
    assert np.all((schedule_a[:, 1] >= 5.0) & (schedule_a[:, 1] <= 15.0)) and set(schedule_a[:, 2]) <= {-1.0, 1.0}
    starts = np.arange(4) * 0.5
    assert np.all((schedule_a[:, 0] >= starts) & (schedule_a[:, 0] + PUSH_DURATION <= starts + 0.5))
    force = walk_a[:, 0]
    assert abs(np.count_nonzero(force) - 4 * PUSH_DURATION / 0.001) <= 4  # 50 control steps of 1 ms each
    assert np.allclose(
        sorted(set(np.round(force[force != 0] * PUSH_DURATION, 9))),
        sorted(np.round(schedule_a[:, 1] * schedule_a[:, 2], 9)),
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"push_impulse": (5.0, 1.0)}, "push_impulse must be \\(low, high\\), finite numbers 0 <= low <= high"),
        ({"push_impulse": (-1.0, 1.0)}, "0 <= low <= high"),
        ({"push_impulse": (1.0, 1e12)}, "0 <= low <= high <= 640 in N s; got \\(1.0, 1000000000000.0\\)"),
        ({"push_interval": 0.01}, "push_interval must be a finite number > 0.05"),
    ],
)
def test_bad_push_options(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gymnasium.make(ENV_ID, arm_mode="bound", **kwargs)


def test_the_push_study_table_is_committed_with_its_gaits():
    """docs/push: every row's gait file is committed and resolves from the repository root."""
    root = pathlib.Path(__file__).resolve().parents[1]
    rows = read_push_table(root / "docs" / "push" / "push.csv")
    assert len({(r["gait_file"], r["phase"], r["direction"], r["arm_feedback"]) for r in rows}) == len(rows)
    for r in rows:
        assert not pathlib.Path(r["gait_file"]).is_absolute() and (root / r["gait_file"]).is_file()
        assert load_gait(root / r["gait_file"]).mode == r["mode"]


def test_the_readme_quotes_the_computed_push_findings():
    """Every ratio and mean the README's push section quotes is one the findings compute from docs/push."""
    import re

    root = pathlib.Path(__file__).resolve().parents[1]
    section = (
        (root / "docs" / "robustness.md")
        .read_text()
        .split("## Beyond the paper: does arm swing", 1)[1]
        .split("\n## ", 1)[0]
    )
    text = "\n".join(findings(read_push_table(root / "docs" / "push" / "push.csv")))
    ratios = re.findall(r"x (\d\.\d\d)((?:, \d\.\d\d)*)", section)
    quoted = [v for first, rest in ratios for v in [first, *re.findall(r"\d\.\d\d", rest)]]
    quoted += re.findall(r"(\d+\.\d) N s", section) + re.findall(r"(\d+\.\d) against", section)
    assert len(quoted) >= 10
    for value in quoted:
        assert value in text, value
