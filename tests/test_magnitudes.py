"""The findings rows of the paper's magnitudes and its whole Fig. 12 series (armswing_mj/study/magnitudes.py):
each verdict follows from the rows by eq. 23 and the paper's ranges, and the peak torques are the gait
file's."""

import pathlib

import mujoco
import numpy as np

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.model import load_model
from armswing_mj.robot.physics import Physics
from armswing_mj.study.magnitudes import (
    criterion_magnitude,
    optimal_springs_at_speed,
    peak_torques,
    resonance_series,
    torque_magnitude,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
HELD = 0.428  # s, the paper's step at 1 m/s
_kth = Physics.of("passive").arm.resonance_k  # eq. 23


def _row(chain, k, amplitude, phase, *, c=700.0, step_time=HELD, speed=1.0, **extra):
    return {
        "chain": chain,
        "mode": "passive",
        "speed": speed,
        "stiffness": float(k),
        "status": "converged",
        "criterion": c,
        "arm_amplitude": float(amplitude),
        "arm_phase": phase,
        "step_time": step_time,
        "problem": "paper",
        "branch": "opposite" if chain == "op" else "in phase",
        **extra,
    }


def _scans(j3_phase="opposite"):
    """Two branch scans on the held step: opposite peaks at k_1 (on it) and k_3 (0.4% off), in phase a peak
    16% above k_2, both ending at k = 120, below k_4 = 153."""
    k1, k2, k3 = (_kth(HELD, j) for j in (1, 2, 3))
    op = [
        _row("op", k, a, j3_phase if abs(k - 1.004 * k3) < 1e-9 else "opposite")
        for k, a in ((0, 10), (2, 20), (k1, 60), (8, 30), (40, 5), (70, 8), (1.004 * k3, 40), (100, 6), (120, 4))
    ]
    ip = [_row("ip", k, a, "in phase") for k, a in ((0, 12), (20, 6), (1.16 * k2, 15), (60, 5), (120, 3))]
    return {"op": op, "ip": ip}


def test_each_order_of_fig_12_is_judged_against_the_law_at_its_own_step():
    """j = 1 and 3: a peak within 10% of k_j of eq. 23, arms opposite (odd j): reproduced; j = 2: a peak of
    order 2 but 16% above k_2: partly; j = 4, 5: no scan reaches k_j: not scanned. The j = 3 peak with the
    arms in phase (the wrong parity): partly."""
    series = resonance_series(_scans())
    assert [f.claim.split(":")[0] for f in series] == [f"Fig. 12 peak j = {j}" for j in range(1, 6)]
    assert [f.verdict for f in series] == ["reproduced", "partly", "reproduced", "not scanned", "not scanned"]
    assert "(+16.0%)" in series[1].figures and "(+0.4%)" in series[2].figures
    assert f"the law's k_4 = {_kth(HELD, 4):.1f} at T = 0.428 s" in series[3].figures
    assert [f.verdict for f in resonance_series(_scans("in phase"))][2] == "partly"


def test_a_peak_is_judged_at_its_own_step_not_the_scan_s_first():
    """The free step moves with k: a peak at k = 4 whose own T puts 2T/To(k) at 1 is the first resonance,
    though the k_1 of the scan's first step (T = 0.367 s) is 8.3."""
    t_peak = next(t for t in np.linspace(0.3, 0.8, 50001) if _kth(t, 1) <= 4.0)
    op = [
        _row("op", k, a, "opposite", step_time=t)
        for k, a, t in ((0, 12, 0.367), (2, 30, 0.42), (4, 80, t_peak), (6, 40, 0.45), (10, 20, 0.40))
    ]
    (first, *_) = resonance_series({"op": op})
    assert first.verdict == "reproduced"
    assert "the law's k_1 = 8.3 at T = 0.367 s" in first.figures and "whose k_1 is 4.0 (+0.0%)" in first.figures


def test_an_order_scanned_without_a_peak_says_what_the_amplitude_did_at_its_k_j():
    """A scan through k_4 (153.1 at the held step) with no amplitude peak there: not reproduced, and the row
    names the scan's points within 10% of k_4 and the largest amplitude among them; a scan whose points all
    miss k_5 by more than 10% names its nearest point instead."""
    k4, k5 = _kth(HELD, 4), _kth(HELD, 5)
    ip = [_row("ip", k, a, "in phase") for k, a in ((0, 12), (60, 5), (0.95 * k4, 3.5), (k4, 3.2), (200, 2))]
    series = resonance_series({"ip": ip, "op": [_row("op", k, 4, "opposite") for k in (0, 0.5 * k5, 1.2 * k5)]})
    assert series[3].verdict == "not reproduced"
    assert f"on ip 2 points within 10% of their k_4, the largest amplitude 3.5 deg at k = {0.95 * k4:g}" in (
        series[3].figures
    )
    assert f"on op no point within 10% of its k_5 (the nearest k = {1.2 * k5:g}, +20.0% off" in series[4].figures
    slow = [_row("ip", k, 14, "in phase", step_time=0.718) for k in (0, 10)]  # margins' T: k_1 < 0 there
    assert "on ip the law's k_1 is negative at every point's step" in resonance_series({"ip": slow})[0].figures


def test_magnitudes_inside_outside_and_across_the_paper_s_ranges():
    """C at 1 m/s: inside 1500-2000 on every speed chain reproduces, on some partly, on none not; the Fig. 14
    row: in phase with k > 10 at every speed above 1.1 m/s reproduces, either alone partly."""

    def chain(name, c, **extra):
        return [_row(name, 0, 5, "in phase", c=c, speed=v, **extra) for v in (0.7, 1.0)]

    assert criterion_magnitude({"a": chain("a", 1600.0), "b": chain("b", 1900.0)}).verdict == "reproduced"
    assert criterion_magnitude({"a": chain("a", 1600.0), "b": chain("b", 612.2)}).verdict == "partly"
    assert criterion_magnitude({"b": chain("b", 612.2)}).verdict == "not reproduced"

    def free(phase, k):
        return [_row("f", k, 40, phase, speed=v, free_stiffness=True, c=1000.0 + v) for v in (0.7, 1.0, 1.3, 1.6)]

    assert optimal_springs_at_speed({"f": free("in phase", 20.0)}).verdict == "reproduced"
    assert optimal_springs_at_speed({"f": free("opposite", 20.0)}).verdict == "partly"
    assert optimal_springs_at_speed({"f": free("opposite", 5.0)}).verdict == "not reproduced"


def test_peak_torques_are_the_gait_file_s_largest_torques_per_joint_kind():
    """The study's active 1 m/s optimum: the largest |tau| over the hip, knee and ankle motors and over the
    shoulders, by the MJCF's actuator names, read from its own file; the finding names them."""
    path = ROOT / "docs" / "study" / "gaits" / "active_1.0.npz"
    gait = load_gait(path)
    model = load_model("active")
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    legs = [i for i, n in enumerate(names) if n.split("_")[0] in ("hip", "knee", "ankle")]
    arms = [i for i, n in enumerate(names) if n.startswith("shoulder")]
    assert len(legs) == 6 and len(arms) == 2
    peaks = peak_torques({"gait_file": path.name}, path.parent)
    assert peaks == {"legs": np.abs(gait.tau[:, legs]).max(), "shoulders": np.abs(gait.tau[:, arms]).max()}
    rows = [
        _row("active", 0, 60, "opposite", speed=v, gait_file=f"gaits/active_{v}.npz", mode="active") for v in (0.7, 1.0)
    ]
    found = torque_magnitude({"active": rows}, path.parent.parent)
    assert found.figures == f"active: legs {peaks['legs']:.1f}, shoulders {peaks['shoulders']:.1f} N m"
    assert found.verdict == ("reproduced" if 100 <= peaks["legs"] <= 150 else "not reproduced")


def test_the_results_page_s_glance_is_the_study_table_s():
    """docs/results.md's "Results at a glance" is the default study report's glance, computed from
    docs/study/results.csv (its C, steps and arm swings are the table's 1 m/s rows), line for line."""
    from armswing_mj.study.glance import glance_lines
    from armswing_mj.study.grouping import by_chain
    from armswing_mj.study.storage import read_table

    computed = glance_lines(by_chain(read_table(ROOT / "docs" / "study" / "results.csv")))
    page = (ROOT / "docs" / "results.md").read_text().split("## Results at a glance", 1)[1].split("\n## ", 1)[0]
    shown = [line for line in page.splitlines() if line.startswith("|")]
    assert shown == computed and len(computed) >= 7
    report = (ROOT / "docs" / "study" / "report.md").read_text().split("## At a glance", 1)[1]
    assert [line for line in report.split("\n## ", 1)[0].splitlines() if line.startswith("|")] == computed
    rows = read_table(ROOT / "docs" / "study" / "results.csv")
    at_1 = {f"{r['criterion']:.1f}" for r in rows if r["speed"] == 1.0 and r["status"] == "converged"}
    assert {line.split(" | ")[1] for line in computed[2:]} <= at_1


def test_a_branch_continued_down_and_up_from_one_optimum_is_one_curve():
    """A peak at the seam of a down and an up continuation from the same optimum (k_1, the same C there) is
    a peak of the joined branch, found once; an up continuation of the other branch is not joined to it."""
    from armswing_mj.study.magnitudes import scan_peaks

    k1 = _kth(HELD, 1)
    down = [_row("op", k, a, "opposite", continuation="down") for k, a in ((0, 20), (2, 50), (k1, 80))]
    up = [_row("op", k, a, "opposite", continuation="up") for k, a in ((k1, 80), (8, 40), (20, 10))]
    ip = [_row("ip", k, a, "in phase", continuation="up") for k, a in ((k1, 80), (8, 60), (20, 5))]
    for rs, name in ((down, "down"), (up, "up")):
        for r in rs:
            r["chain"] = name
    peaks = scan_peaks({"down": down, "up": up, "ip": ip})
    assert [(name, r["stiffness"], j) for name, r, j in peaks] == [("down + up", k1, 1)]
    assert resonance_series({"down": down, "up": up})[0].verdict == "reproduced"
