"""The consistency table of the committed gaits (issue 12: consistency passes for every converged
committed gait): it names every committed gait file, as the file is now, every one passes, the README
quotes its computed findings, and a small run tells a gait whose torques are 5% off."""

import dataclasses
import pathlib
import re

import pytest

from armswing_mj.cli import main
from armswing_mj.robot.gaitfile import load_gait, write_gait
from armswing_mj.study.consistency_table import consistency_findings, read_consistency_table

ROOT = pathlib.Path(__file__).resolve().parents[1]
TABLE = ROOT / "docs" / "validation" / "consistency" / "consistency.csv"


def committed_gaits() -> list[str]:
    """Every committed gait file, relative to the repository root (gaits/, gaits/paper/, docs/**/gaits/)."""
    files = [*(ROOT / "gaits").glob("*.npz"), *(ROOT / "gaits" / "paper").glob("*.npz"),
             *(ROOT / "docs").glob("**/gaits/*.npz")]
    return sorted(str(p.relative_to(ROOT)) for p in files if not p.name.startswith("."))


def test_the_committed_table_is_of_every_committed_gait_as_it_is():
    """One row per committed gait file, and each row's criterion is the file's (a re-optimised gait
    makes the table stale)."""
    rows = read_consistency_table(TABLE)
    assert sorted(r["gait_file"] for r in rows) == committed_gaits()
    stale = [r["gait_file"] for r in rows if r["criterion"] != load_gait(ROOT / r["gait_file"]).meta["criterion"]]
    assert not stale


#: The committed gaits that fail consistency: the held-step scan's optima at k = 44.25-51 N m/rad
#: (README, the held-step paragraph), whose double support of 0.116 s, the front foot's load rising
#: from 54 to 359 N over its first two sample intervals (k = 46.5), the 11 samples do not resolve.
UNRESOLVED = {f"docs/resonance_held_T/gaits/passive_k_in_phase_held_T_1.0_k{k}.npz"
              for k in ("44.25", "45", "46.5", "47.25", "48", "49.5", "51")}


def test_every_committed_gait_is_consistent_but_the_unresolved_seven():
    """Consistency passes for every committed gait (all are converged optima) but UNRESOLVED, which
    fail on the double-support defect alone."""
    rows = read_consistency_table(TABLE)
    failed = {r["gait_file"]: r["failed_checks"] for r in rows if not r["consistent"]}
    assert set(failed) == UNRESOLVED
    assert set(failed.values()) == {"defect_ds"}
    assert all(r["defect_ds"] <= 0.01 and r["defect_ss"] <= 0.01 for r in rows if r["gait_file"] not in UNRESOLVED)


def test_the_unresolved_gaits_are_consistent_on_finer_double_support_samples():
    """The same optimum (the file's variables) sampled on 21 instead of 11 points of double support
    passes consistency: the motion is what the optimiser claims, its samples are too coarse."""
    from armswing_mj.optim.export import gait_from_evaluation
    from armswing_mj.optim.problem import GaitProblem
    from armswing_mj.robot.params import DEFAULT_LIMITS, problem_limits
    from armswing_mj.walk.consistency import consistency

    for name in sorted(UNRESOLVED):
        gait = load_gait(ROOT / name)
        recorded = {k: v for k, v in gait.meta["limits"].items() if v is not None}
        problem = GaitProblem(gait.arms, gait.speed, n_ds=21, limits=problem_limits("paper", DEFAULT_LIMITS.replaced(recorded)))
        finer = gait_from_evaluation(problem, problem.evaluate(gait.meta["variables"]), {})
        assert finer.meta["criterion"] == pytest.approx(gait.meta["criterion"], rel=2e-3), name
        assert consistency(finer)["checks"]["defect_ds"]["value"] < 0.005 and consistency(finer)["passed"], name


def test_the_readme_quotes_the_computed_consistency_findings():
    section = (ROOT / "README.md").read_text().split("## The validator", 1)[1].split("\n## ", 1)[0]
    paragraph = section.split("Consistency of every committed gait", 1)[1].split("\n\n", 1)[0]
    text = "\n".join(consistency_findings(read_consistency_table(TABLE)))
    quoted = re.findall(r"\d+ of \d+", paragraph) + re.findall(r"\d\.\d{4}", paragraph)
    assert len(quoted) >= 3
    for value in quoted:
        assert value in text, value


def test_a_small_run_tells_torques_5_percent_off(tmp_path, capsys):
    good = ROOT / "gaits" / "paper" / "bound_1.0.npz"
    gait = load_gait(good)
    bad = write_gait(tmp_path / "bound_strong.npz", dataclasses.replace(gait, tau=1.05 * gait.tau))
    assert main(["consistency", str(good), str(bad), "--out", str(tmp_path / "out")]) == 1
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["consistency.csv", "report.md"]
    rows = read_consistency_table(tmp_path / "out" / "consistency.csv")
    assert [r["consistent"] for r in rows] == [True, False]
    assert {"defect_ds", "defect_ss"} <= set(rows[1]["failed_checks"].split())
    assert "Consistency passes for 1 of 2 gaits (50.0%)." in capsys.readouterr().out


def test_bad_consistency_input_is_refused(tmp_path, capsys):
    assert main(["consistency", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "out")]) == 2
    assert "gait file not found" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
