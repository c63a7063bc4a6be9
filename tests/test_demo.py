"""``armswing demo``, the README's main job, end to end on a machine without a display."""

import json

import imageio.v3 as iio
import pytest

from armswing_mj.cli import main


@pytest.mark.slow
def test_demo_writes_gait_report_plot_still_and_video(tmp_path, capsys):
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
