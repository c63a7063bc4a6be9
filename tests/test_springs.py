"""docs/springs/: Fig. 14 searched over both arm branches and k up to 250 N m/rad (scripts/search_springs.py).
Each kept optimum is re-read from its gait file: its C, k and arm swing are the row's, the free k nests the
fixed-k optimum it started from, and the report is its rows rendered by the code that judged them."""

import csv
import pathlib

import pytest
from conftest import load_script

from armswing_mj.optim.passive_arms import arm_swing
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.physics import Physics

ROOT = pathlib.Path(__file__).resolve().parents[1]
FOLDER = ROOT / "docs" / "springs"
ROWS = list(csv.DictReader((FOLDER / "rows.csv").open()))
KEPT = [r for r in ROWS if r["status"] == "converged" and r["seed"] != "study"]


def _script():
    return load_script("scripts/search_springs.py")


def test_the_report_is_its_rows_rendered():
    assert (FOLDER / "report.md").read_text() == _script().report(ROWS, "fig_springs.png")
    assert (FOLDER / "fig_springs.png").is_file()


def test_every_speed_and_mode_has_its_seeds_on_both_branches():
    """At each speed of the study's free-k chains, each mode: the study's optimum, and each k_j <= 250 of
    eq. 23 at its step on both branches."""
    script = _script()
    for mode in script.MODES:
        for speed in script.SPEEDS:
            mine = {(r["seed"], r["branch"]) for r in ROWS if r["mode"] == mode and float(r["speed"]) == speed}
            step = script.study_optimum(mode, speed).step_time
            wanted = {("study", "")} | {(f"k_{j}", b) for j, _ in script.seeds(step) for b in script.BRANCHES}
            assert mine == wanted, (mode, speed)


@pytest.mark.parametrize("row", KEPT, ids=[r["gait_file"] for r in KEPT])
def test_each_free_spring_optimum_is_its_file_s_and_nests_its_fixed_k_start(row):
    """The file's C and k are the row's; k inside [0, 250]; the free-k optimum at or below the fixed-k one it
    was started from (the free problem contains it; 1e-6 relative: the solver's tolerance); the arm swing
    recomputed from the file's shoulder angles is the row's."""
    gait = load_gait(FOLDER / row["gait_file"])
    assert gait.meta.free_stiffness and gait.meta.problem == "paper"
    assert gait.meta.criterion == pytest.approx(float(row["criterion"]), rel=1e-12)
    assert gait.stiffness == pytest.approx(float(row["stiffness"]), rel=1e-12) and 0.0 <= gait.stiffness <= 250.0
    assert float(row["criterion"]) <= float(row["fixed_criterion"]) * (1 + 1e-6)
    amplitude, phase = arm_swing(Physics.of(gait.arms).arm_coordinates(gait.qpos))
    assert phase == row["arm_phase"] and amplitude == pytest.approx(float(row["arm_amplitude"]), rel=1e-9)


def test_the_optimal_spring_at_each_speed_is_the_least_c_of_its_rows():
    """The report's optimum per mode and speed is the least C of the converged rows there (to the solver's
    tolerance, which keeps the study's own optimum on a tie), the study's own optimum among them: so never
    above the study's free-k optimum."""
    script = _script()
    best = script.optima(ROWS)
    for (mode, speed), row in best.items():
        here = [r for r in ROWS if r["mode"] == mode and float(r["speed"]) == speed and r["status"] == "converged"]
        assert float(row["criterion"]) <= min(float(r["criterion"]) for r in here) * (1 + script.TIE)
        study = next(r for r in here if r["seed"] == "study")
        assert float(row["criterion"]) <= float(study["criterion"])


def test_the_results_page_quotes_the_search_as_its_report_computes_it():
    """Every decimal number of docs/results.md's Fig. 14 paragraph is in the search's report (its findings
    and rows), and the paragraph quotes at least ten."""
    import re

    section = (ROOT / "docs" / "results.md").read_text().split("Fig. 14 searched whole", 1)[1].split("\n\n", 1)[0]
    quoted = re.findall(r"(?<![\w.])\d+\.\d+(?![\w.])", section)
    report = (FOLDER / "report.md").read_text()
    assert len(quoted) >= 10
    assert [q for q in quoted if q not in report] == []
