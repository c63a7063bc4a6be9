"""The study runner: planning, resuming after a kill, and the same rows from both executors."""

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from armswing_mj.study.config import QUICK_CONFIG, load_config, plan
from armswing_mj.study.execute import neighbours, run_study
from armswing_mj.study.rows import amplitude_peaks, refinement
from armswing_mj.study.storage import ROW_FILES, collect

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_plan_orders_speed_chains_from_the_anchor_and_scans_in_k():
    chains = plan({"speeds": "0.7:1.2:0.1", "chains": [{"name": "a", "mode": "active"},
                                                        {"name": "k", "mode": "passive", "speeds": "1.0",
                                                         "stiffness": "0:20:10"}]})
    a, k = chains
    assert [v for v, _ in a.points] == [1.0, 1.1, 1.2, 0.9, 0.8, 0.7]
    assert neighbours(a) == [[1, 3], [0, 2], [1], [0, 4], [3, 5], [4]]  # along the speed axis
    assert k.points == ((1.0, 0.0), (1.0, 10.0), (1.0, 20.0)) and neighbours(k) == [[1], [0, 2], [1]]


@pytest.mark.parametrize("config, message", [
    ({"chains": [{"name": "b", "mode": "bound", "stiffness": "5"}]}, "bound arms have no shoulder joint to carry a spring"),
    ({"chains": [{"name": "x", "mode": "wings"}]}, "arm mode must be one of"),
    ({"chains": [{"name": "a", "mode": "active"}, {"name": "a", "mode": "bound"}]}, "unique identifier name"),
    ({"chains": [{"name": "a", "mode": "active", "speeds": "1:0:1"}]}, "START:STOP:STEP"),
])
def test_bad_configs(config, message):
    with pytest.raises(ValueError, match=message):
        plan(config)


def test_missing_config_file():
    with pytest.raises(ValueError, match="study config not found"):
        load_config("/no/such/study.json")


def _rows_by_key(rows):
    return {(r["chain"], r["index"]): r for r in rows}


@pytest.fixture(scope="module")
def resumed_quick_study(tmp_path_factory):
    """The quick study killed (SIGKILL) once its first point is written, then re-run to the end."""
    out = tmp_path_factory.mktemp("quick_local")
    cmd = [sys.executable, "-m", "armswing_mj.cli", "study", "--quick", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    while not list(out.glob(ROW_FILES)) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.5)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p: p.read_text() for p in out.glob(ROW_FILES)}
    assert before, "the study wrote no row before it was killed"
    rows = run_study(QUICK_CONFIG, out, executor="local", workers=2)
    return out, before, rows


@pytest.mark.slow
def test_killed_study_resumes_and_has_every_row_once(resumed_quick_study):
    out, before, rows = resumed_quick_study
    total = sum(len(c.points) for c in plan(QUICK_CONFIG))
    keys = [(r["chain"], r["index"]) for r in rows]
    assert len(keys) == total == len(set(keys))
    for path, text in before.items():  # finished rows were kept, not solved again
        assert path.read_text() == text
    table = (out / "results.csv").read_text().strip().splitlines()
    assert len(table) == 1 + total
    assert sum(r["status"] == "converged" for r in rows) >= total - 1
    assert all(r["replay"] in ("pass", "fail") for r in rows if r["status"] == "converged")


@pytest.mark.slow
def test_dask_executor_gives_the_same_rows(resumed_quick_study, tmp_path):
    pytest.importorskip("dask.distributed")
    _, _, local = resumed_quick_study
    dask_rows = run_study(QUICK_CONFIG, tmp_path, executor="dask", workers=2)
    a, b = _rows_by_key(local), _rows_by_key(dask_rows)
    assert a.keys() == b.keys()
    for key in a:
        for field in ("status", "speed", "stiffness", "criterion", "step_length", "iterations", "replay"):
            assert a[key][field] == b[key][field], (key, field)
    assert json.loads((tmp_path / "config.json").read_text()) == QUICK_CONFIG
    assert len(collect(tmp_path)) == len(a)


def test_refinement_halves_the_spacing_around_peaks_and_adds_predicted_resonances():
    def row(k, amplitude, step_time=0.5):
        return {"stiffness": k, "status": "converged", "arm_amplitude": amplitude, "step_time": step_time,
                "criterion": 700.0 - amplitude}

    rows = [row(0, 5.0), row(10, 30.0), row(20, 4.0), row(30, 3.0), row(40, 2.0)]
    # a resonance predicted at k = 25 for every step time: it meets the scan between 20 and 30
    new = refinement(rows, resolution=0.2, peaks=3, resonance_k=lambda t: [25.0])
    assert new == [5.0, 15.0, 25.0]
    # once the peak's neighbours are within the resolution, nothing more is added there
    close = [row(9.9, 1.0), row(10.0, 2.0), row(10.1, 1.0)]
    assert refinement(close, resolution=0.2, peaks=3, resonance_k=lambda t: []) == []


def test_refine_is_a_stiffness_scan_option():
    chains = plan({"chains": [{"name": "k", "mode": "passive", "stiffness": "0:10:5", "refine": 0.2}]})
    assert chains[0].refine == 0.2 and chains[0].problem == "paper"
    with pytest.raises(ValueError, match="refine applies to stiffness scans only"):
        plan({"chains": [{"name": "v", "mode": "active", "speeds": "1.0,1.1", "refine": 0.2}]})
    with pytest.raises(ValueError, match="problem variant must be one of"):
        plan({"chains": [{"name": "v", "mode": "active", "problem": "gentle"}]})


def test_branch_is_an_arm_mode_option():
    chains = plan({"chains": [{"name": "o", "mode": "passive", "stiffness": "0:4:2", "branch": "opposite"}]})
    assert chains[0].branch == "opposite"
    with pytest.raises(ValueError, match="branch must be 'opposite' or 'in phase' for arm modes"):
        plan({"chains": [{"name": "b", "mode": "bound", "branch": "opposite"}]})
    with pytest.raises(ValueError, match="branch must be"):
        plan({"chains": [{"name": "p", "mode": "passive", "branch": "sideways"}]})


def test_a_plateau_of_amplitude_is_one_peak_at_its_least_criterion():
    rows = [{"stiffness": k, "status": "converged", "arm_amplitude": a, "criterion": c, "step_time": 0.4}
            for k, a, c in ((0, 12.0, 659), (2, 60.0, 715), (4, 60.0, 668), (6, 59.99, 647), (8, 60.0, 644),
                            (10, 43.0, 657), (12, 5.0, 661))]
    assert [r["stiffness"] for r in amplitude_peaks(rows)] == [8]


def test_a_chain_sets_the_open_limits_and_the_sensitivity_table_reads_them():
    """A chain's ``limits`` reach its plan (and the optimiser's Biped); the report's sensitivity table gives
    each setting's C at 1 m/s and highest converged speed, and its verdict against 1.65 / 2.1 m/s."""
    from armswing_mj.robot.biped import Biped
    from armswing_mj.study.report import sensitivity

    config = {"problem": "paper", "speeds": "1.0:1.2:0.1", "chains": [
        {"name": "bound_base", "mode": "bound"}, {"name": "active_base", "mode": "active"},
        {"name": "bound_strong", "mode": "bound", "limits": {"leg_torque_max": 300, "joint_speed_max": "none"}},
        {"name": "active_strong", "mode": "active", "limits": {"leg_torque_max": 300, "joint_speed_max": "none"}}]}
    chains = {c.name: c for c in plan(config)}
    strong = chains["bound_strong"].limits
    assert strong.leg_torque_max == 300 and strong.joint_speed_max == 1000.0 and chains["bound_base"].limits.mu == 0.7
    assert list(Biped("active", limits=strong).torque_max) == [300.0] * 6 + [60.0] * 2

    def row(name, speed, ok, c=100.0):
        return {"chain": name, "speed": speed, "stiffness": 0.0, "status": "converged" if ok else "infeasible",
                "criterion": c, "worst_constraint": "" if ok else "torque"}

    rows = {"bound_base": [row("bound_base", 1.0, True, 700.0), row("bound_base", 1.1, True), row("bound_base", 1.2, False)],
            "active_base": [row("active_base", v, True) for v in (1.0, 1.1, 1.2)],
            "bound_strong": [row("bound_strong", v, True) for v in (1.0, 1.1, 1.2)],
            "active_strong": [row("active_strong", 1.0, True, 650.0), row("active_strong", 1.1, False),
                              row("active_strong", 1.2, False)]}
    text = "\n".join(sensitivity(rows, list(chains.values())))
    assert "| default | 700.0 | 100.0 | 1.1 (torque) | 1.2 (the grid ends at 1.2) | neither |" in text
    assert "| joint_speed_max none, leg_torque_max 300 | 100.0 | 650.0 | 1.2 (the grid ends at 1.2) | 1 (torque) |" in text
    assert "highest speed 1 below the default's 1.2 m/s" in text  # a relaxed problem that lost a speed


@pytest.mark.parametrize("limits, message", [({"mux": 1}, "unknown limit 'mux'"),
                                              ({"ankle": 1.2}, "limit ankle must be \\[lower, upper\\]"),
                                              ({"mu": -1}, "GaitLimits.mu must be a positive finite number")])
def test_bad_chain_limits_are_refused(limits, message):
    with pytest.raises(ValueError, match=message):
        plan({"chains": [{"name": "b", "mode": "bound", "limits": limits}]})
