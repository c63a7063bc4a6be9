"""docs/calibration/: the hypotheses table of the paper's magnitudes (scripts/calibrate_magnitudes.py). Each
row's optimum is re-read from its gait file and its changed limit re-checked on the file's samples (the
solver's exit flag is not trusted); the report is its rows rendered by the code that judged them."""

import csv
import json
import math
import pathlib

import numpy as np
import pytest
from conftest import load_script

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.model import load_model
from armswing_mj.robot.physics import Physics

ROOT = pathlib.Path(__file__).resolve().parents[1]
FOLDER = ROOT / "docs" / "calibration"
ROWS = list(csv.DictReader((FOLDER / "rows.csv").open()))
SOLVED = [
    r for r in ROWS if r["status"] == "converged" and r["gait_file"] and not r["hypothesis"].startswith("criterion per")
]


def _script():
    return load_script("scripts/calibrate_magnitudes.py")


def test_the_report_is_its_rows_rendered():
    run = json.loads((FOLDER / "run.json").read_text())
    assert (FOLDER / "report.md").read_text() == _script().report(ROWS, run)


def test_every_hypothesis_has_a_row_for_every_arm_mode():
    """Each mode holds every hypothesis, solved or said not run (the report lists those apart)."""
    script = _script()
    for mode in script.MODES:
        assert {r["hypothesis"] for r in ROWS if r["mode"] == mode} >= set(script.HYPOTHESES), mode
    waiting = [r for r in ROWS if r["status"] == script.NOT_RUN]
    assert all(not r["gait_file"] and not r.get("criterion") for r in waiting)
    report = (FOLDER / "report.md").read_text()
    assert all(f"{r['mode']}: {r['hypothesis']}" in report.split("Not run yet", 1)[1] for r in waiting)


@pytest.mark.parametrize("row", SOLVED, ids=[f"{r['mode']}-{r['gait_file']}" for r in SOLVED])
def test_each_optimum_holds_its_changed_limit(row):
    """The file's C is the row's, and the row's change holds on the file's samples: a held d or Tds/T is
    the optimum's, the joint rates (the joints its problem limits) and leg torques stay within the row's limits
    (to 1e-6 relative: the solver's feasibility tolerance), the samples are the row's."""
    limits, samples = _script().HYPOTHESES[row["hypothesis"]]
    gait = load_gait(FOLDER / row["gait_file"])
    assert gait.meta.criterion == pytest.approx(float(row["criterion"]), rel=1e-12)
    physics = Physics(load_model(gait.arms.mode))
    if "step_length" in limits:
        assert gait.step_length == pytest.approx(limits["step_length"][0], rel=1e-9)
    if "ds_ratio" in limits:
        assert gait.ds_time / gait.step_time == pytest.approx(limits["ds_ratio"][0], rel=1e-6)
    rate = limits.get("joint_speed_max", 10.0)
    if rate != "none":
        rates = list(gait.joint_limits.rates)  # the rate-limited joints of the row's problem (eq. 17)
        assert np.max(np.abs(gait.qvel[:, rates])) <= rate * (1 + 1e-6)
    legs = [i for i, n in enumerate(physics.actuator_names) if not n.startswith("shoulder")]
    assert np.max(np.abs(gait.tau[:, legs])) <= limits.get("leg_torque_max", 150.0) * (1 + 1e-6)
    assert gait.n_ds == samples[0]


def test_the_criterion_per_stride_is_twice_the_step_s():
    """C per stride (2 T, divided by the step length) of a symmetric gait: twice eq. (14)'s per step."""
    for mode in _script().MODES:
        base = [r for r in ROWS if r["mode"] == mode and r["hypothesis"] == "paper as is"]
        stride = [r for r in ROWS if r["mode"] == mode and r["hypothesis"].startswith("criterion per")]
        if base and base[0]["status"] == "converged":
            assert float(stride[0]["criterion"]) == 2 * float(base[0]["criterion"])
            assert not math.isnan(float(stride[0]["criterion"]))


def test_results_md_quotes_the_report_s_numbers():
    """Every decimal number of docs/results.md's paragraph on the hypotheses table is one the report computed
    from its rows (its bases, conclusion and table), and the paragraph quotes at least eight."""
    import re

    section = (ROOT / "docs" / "results.md").read_text().split("Why these C sit", 1)[1].split("\n\n", 1)[0]
    quoted = re.findall(r"(?<![\w.])\d+\.\d+(?![\w.])", section)
    report = (FOLDER / "report.md").read_text()
    assert len(quoted) >= 8
    assert [v for v in quoted if v not in report] == []
