"""The figures a reader compares with the paper's (stick strips, torques over a stride, ground reactions),
the replay plot's axes, and the video's overlay, slow motion and frame-rate checks."""

import pathlib

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.kinematics import BipedKinematics
from armswing_mj.robot.physics import Physics
from armswing_mj.viz import figure, plots, sticks
from armswing_mj.viz.render import GaitRenderer, draw_overlay, frame_times, overlay_text, write_video

#: One xdist worker runs this file (``--dist loadgroup``): its module fixtures draw once.
pytestmark = pytest.mark.xdist_group("figures")
GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"


@pytest.fixture(scope="module")
def active():
    return load_gait(GAITS / "active_1.0.npz")


@pytest.fixture(scope="module")
def bound():
    return load_gait(GAITS / "bound_1.0.npz")


def _png(path, min_side=300):
    image = iio.imread(path)
    assert image.ndim == 3 and min(image.shape[:2]) >= min_side
    assert path.stat().st_size > 20_000 and image.std() > 10  # drawn, not blank
    return image


def test_new_figures_write_decodable_pngs(tmp_path, active, bound):
    _png(sticks.plot_step_strip(tmp_path / "strip.png", [bound, active], frames=4))
    _png(plots.plot_torque_comparison(tmp_path / "tau.png", [bound, active]))
    _png(plots.plot_ground_reactions(tmp_path / "grf.png", GAITS / "active_1.0.npz"))
    with pytest.raises(ValueError, match="frames must be"):
        sticks.plot_step_strip(tmp_path / "bad.png", [active], frames=2)


def test_stick_points_are_the_models_kinematics(active):
    """Each point equals the independent planar kinematics of the MJCF and MuJoCo's own site positions."""
    physics = Physics.of(active.arms)
    m = physics.model
    kin = BipedKinematics(m)
    data = mujoco.MjData(m)
    for sample in (0, active.n_ds - 1, 25):
        points = sticks.stick_points(active, sample)
        frames = kin.frames(active.qpos[sample][None])
        expected = {name: kin.site(frames, name)[0] for name in ("heel_1", "toe_1", "heel_2", "toe_2")}
        for i in (1, 2):
            expected[f"knee_{i}"] = frames.pos[0, m.body(f"tibia_{i}").id]
            expected[f"ankle_{i}"] = frames.pos[0, m.body(f"foot_{i}").id]
            arm = m.body(f"arm_{i}").id
            expected[f"hand_{i}"] = kin.point(frames, arm, np.array([0.0, -0.586]))[0]
        expected["hip"] = frames.pos[0, m.body("torso").id]
        expected["shoulder"] = kin.point(frames, m.body("torso").id, m.site("shoulder").pos[[0, 2]])[0]
        for name, xz in expected.items():
            np.testing.assert_allclose(points[name], xz, atol=1e-9, err_msg=name)
        data.qpos[:] = active.qpos[sample]
        mujoco.mj_kinematics(m, data)
        for name in ("hip", "shoulder", "heel_1", "toe_1", "heel_2", "toe_2"):
            np.testing.assert_allclose(points[name], data.site(name).xpos[[0, 2]], atol=1e-9, err_msg=name)


def test_the_strip_draws_the_stick_points(active):
    """The drawn polylines are the stick points of their samples, shifted by frame x spread."""
    fig = sticks.step_strip_figure([active], frames=[3, 20], spread=0.35)
    try:
        lines = {ln.get_gid(): ln for ax in fig.axes for ln in ax.get_lines() if ln.get_gid()}
        for k, sample in enumerate((3, 20)):
            for name, xz in sticks.stick_polylines(sticks.stick_points(active, sample)).items():
                np.testing.assert_allclose(lines[f"0/{sample}/{name}"].get_xydata(), xz + [k * 0.35, 0.0], atol=1e-12)
        assert len(lines) == 2 * len(sticks.STICK_LINES)
    finally:
        figure._pyplot().close(fig)


def test_stride_swaps_the_legs(active):
    t, tau = plots.stride(active)
    physics = Physics.of(active.arms)
    n = len(active.t)
    np.testing.assert_allclose(t[n:], active.t + active.step_time)
    for a, b in (("hip_1", "hip_2"), ("ankle_2", "ankle_1"), ("shoulder_1", "shoulder_2")):
        np.testing.assert_array_equal(tau[n:, physics.actuator_index(a)], active.tau[:, physics.actuator_index(b)])


def test_centre_of_pressure_stays_in_the_support(active):
    cop = plots.centre_of_pressure(active)
    ss = active.phase == 1
    np.testing.assert_array_equal(cop[ss], active.zmp[ss])
    for i in np.flatnonzero(~ss):
        p = sticks.stick_points(active, int(i))
        assert p["toe_2"][0] - 1e-9 <= cop[i] <= p["heel_1"][0] + 1e-9


def test_joint_colours_are_one_map():
    assert figure.joint_colour("hip_1") == figure.joint_colour("hip_2") == figure.JOINT_COLOURS["hip"]
    assert len(set(figure.JOINT_COLOURS.values())) == len(figure.JOINT_COLOURS)
    with pytest.raises(ValueError, match="no colour"):
        figure.joint_colour("elbow_1")


def test_robust_limits_clip_a_spike():
    tau = np.sin(np.linspace(0, 6, 1000)) * 40
    tau[500] = 900.0
    lo, hi, clipped = figure.robust_limits(tau)
    assert clipped and hi < 100 and lo > -100 and hi > 39


def test_stiffness_scan_marks_failed_replays(tmp_path):
    rows = [
        {
            "stiffness": k,
            "criterion": 700 - k,
            "arm_amplitude": 10 + k,
            "status": "converged",
            "step_time": 0.36,
            "speed": 1.0,
            "mode": "passive",
            "replay": "fail" if k == 2 else "pass",
        }
        for k in range(6)
    ]
    rows.append(dict(rows[0], stiffness=7.0, status="max_iterations"))
    _png(plots.plot_stiffness_scan(tmp_path / "scan.png", rows, period=Physics.of("passive").arm.period), 250)


def test_overlay_changes_only_its_box(active):
    rend = GaitRenderer(active, width=160, height=120)
    try:
        image = rend.frame(active.qpos[20])
    finally:
        rend.close()
    text = overlay_text(active, 1.234, steps=10, slow_motion=2)
    assert "active arms" in text and "V = 1 m/s" in text and "t =  1.234 s" in text and "step 2/10" in text
    # the video's last frame, at the end of the last step, is that step's: "step 10/10", not "11/10"
    assert "step 10/10   SS" in overlay_text(active, 10 * active.step_time, steps=10)
    out, (x0, y0, x1, y1) = draw_overlay(image, text)
    assert out.shape == image.shape and 0 <= x0 < x1 <= 160 and 0 <= y0 < y1 <= 120
    changed = np.any(out != image, axis=2)
    inside = np.zeros_like(changed)
    inside[y0:y1, x0:x1] = True
    assert not changed[~inside].any() and changed[inside].mean() > 0.5


def test_slow_motion_doubles_the_frames_and_fps_is_checked(tmp_path, active):
    time = np.linspace(0.0, 0.5, 501)
    qpos = np.repeat(active.qpos[:1], len(time), axis=0)
    counts = []
    for slow in (1, 2):
        path = write_video(tmp_path / f"v{slow}.mp4", active, time, qpos, fps=10, slow_motion=slow, width=64, height=48)
        counts.append(len(iio.imread(path, plugin="FFMPEG")))
    assert counts == [len(frame_times(0.5, 10)), len(frame_times(0.5, 20))] == [6, 11]
    assert counts[1] - 1 == 2 * (counts[0] - 1)  # the same simulated time over twice the frames
    for bad in (0, 500, float("nan"), True, "30"):
        with pytest.raises(ValueError, match=r"fps must be a number in \[1, 120\], got"):
            write_video(tmp_path / "bad.mp4", active, time, qpos, fps=bad)
    with pytest.raises(ValueError, match="slow_motion must be"):
        write_video(tmp_path / "bad.mp4", active, time, qpos, slow_motion=0)
    assert not (tmp_path / "bad.mp4").exists()


def test_ghost_is_seen_even_when_tracked(active):
    """The reference's ghost tints a halo around a replay that tracks it exactly, and shows where it departs."""
    rend = GaitRenderer(active, width=160, height=120)
    try:
        q = active.qpos[20]
        plain, tracked = rend.frame(q), rend.frame(q, q)
        ahead = q.copy()
        ahead[Physics.of(active.arms).qpos_index("root_x")] += 0.6
        departed = rend.frame(q, ahead)
    finally:
        rend.close()
    halo = np.any(tracked != plain, axis=2).sum()
    assert 30 < halo < 0.1 * plain.shape[0] * plain.shape[1]
    assert np.any(departed != plain, axis=2).sum() > 2 * halo


def test_each_arm_mode_has_one_colour_in_every_criterion_figure(monkeypatch, tmp_path):
    """fig_criterion (fixed k) and fig_all_modes (every chain) draw an arm mode in the same colour
    (matplotlib's cycle gave the same mode two colours, by plotting order); a free spring has squares."""
    from matplotlib.colors import to_hex

    from armswing_mj.study import report
    from armswing_mj.study.grouping import by_chain
    from armswing_mj.study.storage import read_table
    from armswing_mj.viz.figure import ARM_COLOURS

    drawn = {}

    def keep(fig, path, **_):
        drawn[pathlib.Path(path).name] = {
            line.get_label(): (to_hex(line.get_color()), line.get_marker())
            for ax in fig.axes
            for line in ax.get_lines()
            if not line.get_label().startswith("_")
        }
        return pathlib.Path(path)

    monkeypatch.setattr(report, "save_figure", keep)
    rows = [r for r in read_table(GAITS.parent / "docs" / "study" / "results.csv") if r["problem"] == "paper"]
    chains = by_chain(rows)
    report.figure_criterion(tmp_path / "fixed.png", {n: rs for n, rs in chains.items() if not rs[0]["free_stiffness"]})
    report.figure_criterion(tmp_path / "all.png", chains)
    report.figure_ratio(tmp_path / "ratio.png", chains, title="ratio")
    for lines in drawn.values():
        for label, (colour, marker) in lines.items():
            mode = label.split("_")[0].split(" ")[0]
            assert colour == ARM_COLOURS[mode], (label, colour)
            if label != "bound arms":  # the ratio figure's reference line
                assert marker == ("s" if "free_k" in label else "o"), (label, marker)
    assert drawn["fixed.png"]["active"] == drawn["all.png"]["active"] == drawn["ratio.png"]["active"]


def test_a_figure_names_a_gait_s_problem_unless_it_is_the_paper_s():
    """gait_label, the name every figure gives a gait: a margins gait says so, the paper's problem's does not."""
    from armswing_mj.viz.figure import gait_label

    margins, paper = load_gait(GAITS / "active_1.0.npz"), load_gait(GAITS / "paper" / "active_1.0.npz")
    assert (margins.meta.problem, paper.meta.problem) == ("margins", "paper")
    assert gait_label(margins) == "active arms, V = 1 m/s, k = 0 N m/rad, margins problem"
    assert gait_label(paper) == "active arms, V = 1 m/s, k = 0 N m/rad"


def test_fig_12_beside_the_paper_s_axes_draws_each_panel(tmp_path):
    """Two panels (free and held step), two branches each, a labelled peak: one PNG, two columns wide."""
    arm = Physics.of("passive").arm

    def scan(phase, amplitude):
        return [
            {"stiffness": k, "criterion": 700.0 + k, "arm_amplitude": amplitude(k), "status": "converged",
             "step_time": 0.428, "arm_phase": phase}
            for k in (0.0, 4.8, 10.0, 50.0, 250.0)
        ]  # fmt: skip

    opposite = scan("opposite", lambda k: 60.0 if k == 4.8 else 5.0)
    panels = [
        (
            title,
            0.428,
            {"opposite": opposite, "in phase": scan("in phase", lambda k: 10.0 - k / 50)},
            [(opposite[1], 1)],
        )
        for title in ("free", "held")
    ]
    assert round(2 * 0.428 / arm.period(4.8)) == 1
    path = plots.plot_fig12(tmp_path / "fig12.png", panels, paper_criterion=(1500.0, 2000.0), paper_amplitude=60.0,
                            k_max=250.0)  # fmt: skip
    height, width = _png(path, 250).shape[:2]
    assert width > 1.5 * height
