"""Forward replay in MuJoCo: good gaits pass, bad gaits fail the right checks, videos decode."""

import dataclasses
import json
import pathlib

import imageio.v3 as iio
import numpy as np
import pytest

from armswing_mj.cli import main
from armswing_mj.robot.gaitfile import load_gait, write_gait
from armswing_mj.robot.kinematics import BipedKinematics
from armswing_mj.robot.physics import Physics
from armswing_mj.viz.render import frame_times, write_video
from armswing_mj.walk.checks import Thresholds, validate
from armswing_mj.walk.consistency import consistency
from armswing_mj.walk.control import PhaseClock, step_labels
from armswing_mj.walk.reference import Reference
from armswing_mj.walk.replay import replay
from armswing_mj.walk.simulate import replay_model, simulate, simulate_many
from armswing_mj.walk.walker import walk, walker_model
from armswing_mj.walk.wholebody import SWING_LIFT, WholeBodyController

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"


def test_reference_is_periodic_and_matches_the_samples():
    """The multi-step reference hits the file's samples, and step k+1 starts where step k ends."""
    gait = load_gait(GAITS / "active_1.0.npz")
    ref = Reference(gait)
    n = gait.n_ds
    inner = np.r_[1 : n - 1, n + 1 : len(gait.t) - 1]
    sample = ref.sample(gait.t[inner])
    assert np.allclose(sample.qpos, gait.qpos[inner], atol=1e-12)
    assert np.allclose(sample.tau, gait.tau[inner], atol=1e-12)
    eps = 1e-9
    before, after = ref.sample(np.array([3 * gait.step_time - eps])), ref.sample(np.array([3 * gait.step_time + eps]))
    assert np.allclose(before.qpos, after.qpos, atol=1e-6)
    assert after.step[0] == 3 and before.step[0] == 2


@pytest.mark.parametrize("name", ["active_1.0", "passive_1.0"])
def test_one_time_reference_is_the_array_reference(name):
    """A controller samples the reference one time at a time (its own code path, for speed): at every
    time of four steps' grid (samples, phase ends, step ends) it returns the array path's numbers to
    a few units in the last place, with and without accelerations; phase and step exactly.

    Why a tolerance and not the bit: the two paths evaluate the same cubic (eq. 7) in another order of
    operations, and numpy's kernels for the array path depend on the CPU's vector width (AVX2 or
    AVX-512): measured, they differ by at most 2.7e-16 relative here and in 37 of 2716 samples on an
    AVX-512 Xeon; 8 ulps (1.8e-15 relative) bounds any reordering of this four-term sum of O(1) terms."""
    gait = load_gait(GAITS / f"{name}.npz")
    ref = Reference(gait)
    T = gait.step_time
    times = np.unique(np.concatenate([np.linspace(0.0, 4 * T, 601), gait.t, gait.t + T, [gait.ds_time, T, 2 * T]]))
    whole = ref.sample(times)
    tol = 8 * np.finfo(float).eps
    for accelerations in (True, False):
        for i, t in enumerate(times):
            one = ref.sample(np.array([t]), accelerations=accelerations)
            for field in ("phase", "step"):
                assert np.array_equal(getattr(one, field)[0], getattr(whole, field)[i]), (field, t)
            for field in ("qpos", "qvel", "tau") + (("qacc",) if accelerations else ()):
                a, b = getattr(one, field)[0], getattr(whole, field)[i]
                assert np.all(np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b))), (field, t, np.abs(a - b).max())
            assert accelerations or one.qacc is None


@pytest.mark.parametrize("name", ["active_1.0", "bound_1.0"])
def test_optimal_gait_walks_ten_steps_under_the_joint_pd(name):
    """The first validator's time-indexed joint PD walks the margins gaits it was tuned on."""
    gait = load_gait(GAITS / f"{name}.npz")
    report = validate(gait, simulate(gait, 10), 10)
    failed = {k: c for k, c in report["checks"].items() if not c["pass"]}
    assert report["passed"], failed
    assert report["steps_completed"] == 10
    assert report["checks"]["tracking_rms"]["value"] < 0.02
    assert report["checks"]["slip"]["value"] < 0.005


@pytest.mark.parametrize("name", ["bound_1.0", "paper/bound_1.0", "paper/active_1.0", "paper/passive_1.0_k2"])
def test_optimal_gaits_of_both_problems_walk_under_the_wholebody_controller(name):
    """Walkability (phase clock, whole-body QP): margins and paper-problem optima walk ten steps and pass
    every check, the feet flat and not slipping, the tracking within 0.05 rad rms."""
    gait = load_gait(GAITS / f"{name}.npz")
    run, report = replay(gait, 10)
    failed = {k: c for k, c in report["checks"].items() if not c["pass"]}
    assert report["walkable"], failed
    assert report["steps_completed"] == 10 and report["controller"]["name"] == "wholebody"
    assert report["controller"]["qp_solves"] > 0 and report["controller"]["qp_failures"] == 0
    assert report["checks"]["tracking_rms"]["value"] < 0.05
    assert report["checks"]["slip"]["value"] < 0.01
    # the phase clock kept the gait's pace: 10 steps in 10 T, within one step time
    assert abs(run.time[-1] - 10 * gait.step_time) < gait.step_time


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper/bound_1.0", "passive_1.0"])
def test_wholebody_verdict_does_not_hinge_on_the_gains(name):
    """The same verdict, every check alike, for every feedback gain x 0.8 and x 1.25 as for x 1."""
    gait = load_gait(GAITS / f"{name}.npz")
    verdicts = {s: replay(gait, 10, gain_scale=s)[1] for s in (0.8, 1.0, 1.25)}
    assert all(v["walkable"] for v in verdicts.values()), {s: v["checks"] for s, v in verdicts.items()}


def test_half_torques_fail():
    """Torques x 0.5: the gait's torques do not explain its motion. Consistency fails, and the whole-body
    controller has to supply as much torque again (feedback share above its threshold)."""
    gait = load_gait(GAITS / "active_1.0.npz")
    weak = dataclasses.replace(gait, tau=0.5 * gait.tau)
    _, report = replay(weak, 4)
    assert not report["passed"] and not report["consistent"]
    assert not report["checks"]["feedback_share"]["pass"]
    pd = validate(weak, simulate(weak, 10), 10)
    assert not pd["passed"]


def test_one_and_a_half_torques_fail():
    gait = load_gait(GAITS / "active_1.0.npz")
    strong = dataclasses.replace(gait, tau=1.5 * gait.tau)
    _, report = replay(strong, 4)
    assert not report["passed"] and not report["consistent"]
    assert not validate(strong, simulate(strong, 10), 10)["passed"]


@pytest.mark.parametrize("name", ["bound_1.0", "paper/active_1.0", "passive_1.0"])
def test_torques_off_by_5_percent_fail_consistency(name):
    """The consistency check tells a gait whose torques are 5% off from its own (which passes it)."""
    gait = load_gait(GAITS / f"{name}.npz")
    assert consistency(gait)["passed"]
    for scale in (0.95, 1.05):
        report = consistency(gait, scale=scale)
        assert not report["checks"]["defect_ds"]["pass"] and not report["checks"]["defect_ss"]["pass"], scale


@pytest.mark.parametrize("controller", ["wholebody", "joint-pd"])
def test_friction_below_the_gaits_need_fails(controller):
    """MuJoCo's floor friction set below the friction ratio the gait needs: the walk fails."""
    gait = load_gait(GAITS / "active_1.0.npz")
    ss = gait.phase == 1
    needed = float(np.max(np.abs(gait.grf[ss, 0]) / gait.grf[ss, 1]))
    model = walker_model(gait) if controller == "wholebody" else replay_model(gait)
    model.geom_friction[:, 0] = 0.5 * needed
    run = walk(gait, 10, model=model) if controller == "wholebody" else simulate(gait, 10, model=model)
    report = validate(gait, run, 10)
    assert not report["passed"]
    assert not report["checks"]["slip"]["pass"] or not report["checks"]["no_fall"]["pass"]


def test_friction_is_judged_against_the_gaits_own_mu():
    """The friction check's limit is the cone the gait was optimised in (meta.mu), not one number for
    every gait: the same walk passes under a mu just above its largest ratio and fails just below."""
    gait = load_gait(GAITS / "active_1.0.npz")
    run = simulate(gait, 2)
    worst = validate(gait, run, 2)["checks"]["friction_ratio"]["value"]
    for mu, passed in ((worst * 1.01, True), (worst * 0.99, False)):
        edited = dataclasses.replace(gait, meta=gait.meta.replace(mu=mu))
        check = validate(edited, run, 2)["checks"]["friction_ratio"]
        assert check["threshold"] == pytest.approx(mu) and check["pass"] is passed, (mu, check)


def test_zmp_outside_the_sole_fails_the_zmp_check():
    """Moving the stance moment so the ZMP is 5 cm behind the heel is caught."""
    gait = load_gait(GAITS / "bound_1.0.npz")
    grf = gait.grf.copy()
    ss = gait.phase == 1
    grf[ss, 2] = 0.05 * grf[ss, 1]  # my = -x_zmp fz with x_zmp = -0.05 m
    zmp = np.where(ss, -0.05, np.nan)
    edited = dataclasses.replace(gait, grf=grf, zmp=zmp)
    _, report = replay(edited, 2)
    assert not report["checks"]["zmp_reference"]["pass"]
    assert report["checks"]["zmp_reference"]["value"] == pytest.approx(-0.05)
    assert not report["passed"]


def test_cli_replay_writes_a_json_report(tmp_path, capsys):
    assert main(["replay", str(GAITS / "bound_1.0.npz"), "--steps", "3", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "bound_1.0_replay.json",
        "bound_1.0_replay.png",
        "bound_1.0_still.png",
    ]
    report = json.loads((tmp_path / "bound_1.0_replay.json").read_text())
    assert report["steps_completed"] == 3 and report["passed"]
    assert "tracking_rms" in capsys.readouterr().out


@pytest.mark.parametrize(
    "content, message",
    [
        (b"PK\x03\x04 truncated", "not a gait file (.npz zip archive)"),
        (None, "not an armswing gait file"),
    ],
)
def test_cli_replay_rejects_bad_files(tmp_path, capsys, content, message):
    bad = tmp_path / "bad.npz"
    if content is None:
        np.savez(bad, x=np.zeros(2))
    else:
        bad.write_bytes(content)
    assert main(["replay", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


@pytest.mark.slow
def test_video_decodes_with_motion(tmp_path):
    gait = load_gait(GAITS / "active_1.0.npz")
    run = simulate(gait, 2)
    path = write_video(tmp_path / "walk.mp4", gait, run.time, run.qpos, run.qpos_ref, fps=30, width=320, height=240)
    frames = iio.imread(path, plugin="FFMPEG")
    assert frames.shape == (len(frame_times(run.time[-1], 30)), 240, 320, 3)
    assert frames.std() > 20  # not blank
    # the camera follows the biped: its legs swing and the floor slides past, so frames differ
    diffs = [np.abs(frames[i].astype(float) - frames[i + 10].astype(float)).mean() for i in (0, 20)]
    assert min(diffs) > 2.0
    # the biped is in the middle of the picture: the centre column differs from the sky colour
    assert frames[:, 60:200, 150:170].std() > 20


@pytest.mark.slow
def test_cli_video_and_still(tmp_path):
    video, still = tmp_path / "bound_1.0.mp4", tmp_path / "bound_1.0_still.png"
    assert main(["replay", str(GAITS / "bound_1.0.npz"), "--steps", "1", "--video", "--out", str(tmp_path)]) == 0
    assert iio.imread(still).shape == (480, 640, 3)
    assert iio.imread(video, plugin="FFMPEG").shape[1:] == (480, 640, 3)


def test_failing_replay_exits_nonzero(tmp_path, capsys):
    gait = load_gait(GAITS / "active_1.0.npz")
    weak = write_gait(tmp_path / "weak.npz", dataclasses.replace(gait, tau=0.5 * gait.tau))
    assert main(["replay", str(weak), "--steps", "4", "--out", str(tmp_path)]) == 1
    assert "failed checks" in capsys.readouterr().err


def test_every_check_states_its_unit_and_direction_and_obeys_them():
    """Each verdict is its value against its threshold in its direction (<=, >=), never typed by hand."""
    gait = load_gait(GAITS / "bound_1.0.npz")
    report = validate(gait, simulate(gait, 2), 2)
    for name, c in report["checks"].items():
        assert c["unit"] and c["direction"] in ("<=", ">=", "=="), name
        if c["direction"] == "<=":
            assert c["pass"] == (c["value"] <= c["threshold"]), name
        elif c["direction"] == ">=" and name != "zmp_reference":  # zmp_reference allows 1 um of rounding
            assert c["pass"] == (c["value"] >= c["threshold"]), name


def test_batch_replay_is_the_one_by_one_replay():
    """Many gaits of several modes replayed on a pool of two threads give each gait's own run, bit for bit."""
    gaits = [load_gait(GAITS / f"{name}.npz") for name in ("bound_1.0", "active_0.8", "passive_1.0_k250", "bound_1.2")]
    for gait, run in zip(gaits, simulate_many(gaits, 2, threads=2)):
        alone = simulate(gait, 2)
        assert np.array_equal(run.qpos, alone.qpos) and np.array_equal(run.tau_fb, alone.tau_fb)
        assert all(np.array_equal(run.force[g], alone.force[g]) for g in alone.force)


def _clock_walk(gait, touches, **options):
    """(step, local) of a PhaseClock after each 1 ms tick up to 3 T; ``touches(step, local)``: the touching geoms."""
    clock = PhaseClock(gait, **options)
    out = []
    for _ in range(int(3 * gait.step_time / 0.001)):
        flags = {g: False for g in ("heel_1", "toe_1", "heel_2", "toe_2")}
        for g in touches(clock.step, clock.local):
            flags[g] = True
        clock.advance(0.001, flags)
        out.append((clock.step, clock.local))
    return out


def test_phase_clock_keeps_the_pace_or_waits_for_the_heel():
    """Without touches the clock holds each step's end (wait=True) or runs on at the gait's pace
    (wait=False); a late toe impact holds double support for at most toe_wait."""
    gait = load_gait(GAITS / "paper" / "bound_1.0.npz")
    held = _clock_walk(gait, lambda k, t: ())
    assert max(k for k, _ in held) == 0 and held[-1][1] == pytest.approx(gait.step_time, abs=1e-6)
    paced = _clock_walk(gait, lambda k, t: (), wait=False)
    assert paced[-1][0] == 2  # 3 T of ticks: two steps done, within the third
    waited = _clock_walk(gait, lambda k, t: (), wait=False, toe_wait=0.02)
    ticks_in_ds = sum(1 for k, t in waited if k == 0 and t < gait.ds_time)
    assert ticks_in_ds == pytest.approx(round(gait.ds_time / 0.001) + 20, abs=1)
    # a touch of the step's toe_1 label ends double support at once, after min_double of it
    early = _clock_walk(gait, lambda k, t: ("toe_1",) if k == 0 else (), wait=False)
    assert early[round(0.5 * gait.ds_time / 0.001) + 1][1] >= gait.ds_time


def test_swing_lift_raises_the_swing_foot_straight_up_by_its_bound():
    """The one correction of the reference: the swing foot translates up by at most SWING_LIFT, not
    turning and not moving forward, and the stance leg is untouched."""
    gait = load_gait(GAITS / "paper" / "bound_1.0.npz")
    ctl = WholeBodyController(gait, walker_model(gait))
    kin = BipedKinematics(ctl.model)
    lifts = []
    for step in (0, 1):
        for s in np.linspace(0.0, 1.0, 21):
            clock = PhaseClock(gait)
            clock.step, clock.local = step, gait.ds_time + s * (gait.step_time - gait.ds_time) - 1e-9
            q, ref = ctl.targets(clock)
            q0 = ref.qpos[0]
            swing = "2" if step == 0 else "1"
            d = [kin.site(kin.frames(x[None]), f"{p}_{swing}")[0] for x in (q0, q) for p in ("heel", "toe")]
            rise = d[2] - d[0]
            assert np.allclose(d[3] - d[1], rise, atol=1e-8)  # heel and toe alike: a translation
            assert abs(rise[0]) < 1e-8 and -1e-9 <= rise[1] <= SWING_LIFT + 1e-8
            stance = [ctl.physics.qpos_index(f"{j}_{'1' if step == 0 else '2'}") for j in ("hip", "knee", "ankle")]
            assert np.array_equal(q[stance], q0[stance])
            lifts.append(rise[1])
    assert max(lifts) == pytest.approx(SWING_LIFT, rel=1e-6)


def test_the_reference_is_anchored_where_the_front_heel_lands():
    """The gait is a motion relative to its stance foot: after each landing the reference moves along
    the floor by where the front heel came down against the gait's stride, so the reference's heel is
    the run's, and every later step needs the feedback of the one before (a periodic walk, not a
    pull growing step by step back to the gait's own footprints)."""
    gait = load_gait(GAITS / "paper" / "active_1.0.npz")
    run = walk(gait, 8)
    report = validate(gait, run, 8)
    assert report["steps_completed"] == 8
    kin = BipedKinematics(walker_model(gait))
    offsets = []
    for k in range(1, 8):
        i = int(np.argmax(run.step == k)) + 10  # 5 ms after the landing
        heel = step_labels(k)["heel_1"]
        ran, ref = (kin.site(kin.frames(q[i : i + 1]), heel)[0, 0] for q in (run.qpos, run.qpos_ref))
        offsets.append(ref - (kin.site(kin.frames(gait.qpos[:1]), "heel_1")[0, 0] + k * gait.step_length))
        assert abs(ran - ref) < 1e-3, k
    assert max(np.abs(offsets)) > 1e-3  # the landings do differ from the gait's stride
    share = [s["feedback_share"] for s in report["per_step"][2:]]
    assert max(share) <= 1.05 * min(share), share


def test_a_stance_foot_tipping_over_its_toe_fails_foot_flat():
    """The flat-foot check measures the stance foot's heel and toe heights: the walk passes it, and the
    same walk with the stance foot turned 0.02 rad toe down (its heel up 0.072 x 0.02 = 1.4 mm) fails
    it with that lift, less the sole's sink."""
    gait = load_gait(GAITS / "paper" / "bound_1.0.npz")
    run = walk(gait, 2)
    assert validate(gait, run, 2)["checks"]["foot_flat"]["pass"]
    tipped = run.qpos.copy()
    physics = Physics.of(gait.arms)
    for k, ankle in ((0, "ankle_1"), (1, "ankle_2")):
        tipped[(run.step == k) & (run.phase == 1), physics.qpos_index(ankle)] += 0.02
    check = validate(gait, dataclasses.replace(run, qpos=tipped), 2)["checks"]["foot_flat"]
    rise = 0.072 * 0.02  # less the sole's sink in MuJoCo's contact (below 0.5 mm)
    assert not check["pass"] and rise - 0.0005 <= check["value"] <= rise


def test_friction_ratio_reads_the_forces_as_a_force_plate():
    """One 0.5 ms timestep of a heel force at the cone's edge (contact chatter) leaves the friction
    check passing; the same force held for the force window fails it."""
    gait = load_gait(GAITS / "paper" / "bound_1.0.npz")
    run = walk(gait, 2)
    assert validate(gait, run, 2)["checks"]["friction_ratio"]["pass"]
    heel, toe = step_labels(1)["heel_1"], step_labels(1)["toe_1"]
    i = int(np.argmax((run.step == 1) & (run.local > gait.ds_time + 0.5 * (gait.step_time - gait.ds_time))))
    width = round(Thresholds().force_window / (run.time[1] - run.time[0]))
    for samples, passed in ((1, True), (2 * width, False)):
        force = {g: f.copy() for g, f in run.force.items()}
        rows = slice(i, i + samples)
        force[heel][rows, 0] = force[heel][rows, 1] + force[toe][rows, 1]  # |fx| = fz of the foot
        force[toe][rows, 0] = 0.0
        check = validate(gait, dataclasses.replace(run, force=force), 2)["checks"]["friction_ratio"]
        assert check["pass"] is passed, (samples, check)


def test_a_gait_of_stronger_legs_is_walked_and_checked_with_its_own_motors():
    """A gait optimised with 300 N m leg motors (docs/sensitivity/) is walked by models whose hip, knee
    and ankle bounds are 300 N m (the shoulders keep the MJCF's 60), and its consistency run does not
    clamp its torques (those above 150 N m produce its motion; clamped at the MJCF's 150 N m, it failed)."""
    gait = load_gait(GAITS.parent / "docs" / "sensitivity" / "gaits" / "active_torque_300_2.2.npz")
    assert gait.leg_torque_max == 300.0 and np.abs(gait.tau).max() > 250.0
    legs = [i for i, n in enumerate(gait.meta.actuator_names) if not n.startswith("shoulder")]
    arms = [i for i in range(len(gait.meta.actuator_names)) if i not in legs]
    bounds = walker_model(gait).actuator_ctrlrange[:, 1]
    assert np.all(bounds[legs] == 300.0) and np.all(bounds[arms] == 60.0)
    replayed = replay_model(gait)
    assert sorted(set(replayed.jnt_actfrcrange[replayed.jnt_actfrclimited.astype(bool), 1])) == [60.0, 300.0]
    assert walker_model(load_gait(GAITS / "active_1.0.npz")).actuator_ctrlrange[legs, 1].tolist() == [150.0] * 6
    assert consistency(gait)["passed"]


def test_the_arm_checks_fail_with_no_step_start_to_compare():
    """A passive-arm run of one step has no later step start: the arm periodicity and drift checks have
    nothing to judge and fail (a check that cannot fail is no check); one deviation within the bound passes."""
    from armswing_mj.walk.checks import arm_drift, arm_periodicity

    th = Thresholds()
    assert not arm_periodicity([], th).passed and not arm_drift([], th).passed
    assert arm_periodicity([0.5 * th.arm_period], th).passed and arm_drift([0.5 * th.arm_period], th).passed
    assert not arm_periodicity([2 * th.arm_period], th).passed
