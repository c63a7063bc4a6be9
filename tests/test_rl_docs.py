"""docs/rl/: the trained policy's page is its evaluation's numbers, rendered by the code that judged them."""

import csv
import json
import pathlib

import pytest
from conftest import load_script

ROOT = pathlib.Path(__file__).resolve().parents[1]
RL = ROOT / "docs" / "rl"


def _evaluate_policy():
    return load_script("examples/evaluate_policy.py")


def test_the_rl_page_is_its_evaluation_rendered():
    """index.md is render_page(evaluation.json) to the byte: every finding and verdict computed from the
    tables, none typed."""
    results = json.loads((RL / "evaluation.json").read_text())
    assert (RL / "index.md").read_text() == _evaluate_policy().render_page(results)


def test_the_learning_curve_ran_its_training_and_holds_its_baselines():
    """The curve's last point is the training's last step, its baselines (the zero and a random residual) one
    value each over the curve, the run within the 30 minutes the example promises on 2 cores."""
    training = json.loads((RL / "training.json").read_text())
    rows = list(csv.DictReader((RL / "learning_curve.csv").open()))
    assert int(float(rows[-1]["env_steps"])) == training["timesteps"] and int(float(rows[0]["env_steps"])) == 0
    for column in ("zero_return", "random_return"):
        assert len({r[column] for r in rows}) == 1
    assert training["wall_seconds"] < 30 * 60
    for name in ("ppo_residual.zip", "vecnormalize.pkl", "learning_curve.png", "arm_swing.png"):
        assert (RL / name).is_file(), name


@pytest.mark.parametrize("controller", ["PPO residual", "reference controller"])
def test_every_push_case_is_bisected_to_the_resolution(controller):
    """Each of the eight phase-direction cases: the largest survived and the smallest failing impulse 1 N s
    apart (bounded) or the range's end survived."""
    rows = json.loads((RL / "evaluation.json").read_text())["pushes"][controller]
    assert len(rows) == 8
    for r in rows:
        bounded = r["status"] == "bounded" and r["min_failing"] - r["max_impulse"] == 1.0
        assert bounded or r["status"] == "beyond range", r
