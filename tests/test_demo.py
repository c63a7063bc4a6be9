"""``armswing demo``, the README's main job, end to end on a machine without a display."""

import json
import pathlib

import imageio.v3 as iio
import pytest

from armswing_mj.cli import main
from armswing_mj.optim.solver import STATIONARY_TOL
from armswing_mj.robot.gaitfile import load_gait

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"


@pytest.mark.slow
def test_demo_writes_gait_report_plot_still_and_video(tmp_path, capsys):
    """The demo's outputs, named by its problem; its gait is the README's margins optimum again, from the
    default multi-start (IPOPT, about 30 s): converged, and the committed gaits/active_1.0.npz's C to
    STATIONARY_TOL. That gait is SLSQP's (C 1190.493827); IPOPT's eight cold starts all end on the in-phase
    optimum 1199.588 or higher, and the second round (the best with its arms swapped to the opposite
    branch) reaches 1190.493762: the same optimum, 6e-8 apart."""
    assert main(["demo", "--out", str(tmp_path), "--steps", "3", "--quiet", "--fps", "15"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "active_1.0_margins.mp4",
        "active_1.0_margins.npz",
        "active_1.0_margins_replay.json",
        "active_1.0_margins_replay.png",
        "active_1.0_margins_still.png",
    ]  # the demo solves the margins problem: its files say so (a plain optimize's paper optimum is active_1.0)
    report = json.loads((tmp_path / "active_1.0_margins_replay.json").read_text())
    assert report["passed"] and report["steps_completed"] == 3
    assert iio.imread(tmp_path / "active_1.0_margins.mp4", plugin="FFMPEG").shape[1:] == (480, 640, 3)
    assert "demo outputs in" in capsys.readouterr().out
    fresh, committed = load_gait(tmp_path / "active_1.0_margins.npz"), load_gait(GAITS / "active_1.0.npz")
    assert fresh.meta.solver["status"] == "converged" and fresh.meta.problem == committed.meta.problem == "margins"
    assert fresh.meta.criterion == pytest.approx(committed.meta.criterion, rel=STATIONARY_TOL)
