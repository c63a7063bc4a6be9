"""The consistency table of the committed gaits (issue 12: consistency passes for every converged
committed gait): it names every committed gait file, as the file is now, every one passes, the README
quotes its computed findings, and a small run tells a gait whose torques are 5% off."""

import dataclasses
import pathlib
import re

from armswing_mj.cli import main
from armswing_mj.robot.gaitfile import load_gait, write_gait
from armswing_mj.study.consistency_table import consistency_findings, read_consistency_table

ROOT = pathlib.Path(__file__).resolve().parents[1]
TABLE = ROOT / "docs" / "validation" / "consistency" / "consistency.csv"


def committed_gaits() -> list[str]:
    """Every committed gait file, relative to the repository root (gaits/, gaits/paper/, docs/**/gaits/)."""
    files = [
        *(ROOT / "gaits").glob("*.npz"),
        *(ROOT / "gaits" / "paper").glob("*.npz"),
        *(ROOT / "docs").glob("**/gaits/*.npz"),
    ]
    return sorted(str(p.relative_to(ROOT)) for p in files if not p.name.startswith("."))


def test_the_committed_table_is_of_every_committed_gait_as_it_is():
    """One row per committed gait file, and each row's criterion is the file's (a re-optimised gait
    makes the table stale)."""
    rows = read_consistency_table(TABLE)
    assert sorted(r["gait_file"] for r in rows) == committed_gaits()
    stale = [r["gait_file"] for r in rows if r["criterion"] != load_gait(ROOT / r["gait_file"]).meta.criterion]
    assert not stale


def test_every_committed_gait_is_consistent():
    """Consistency passes for every committed gait (all are converged optima), each phase's defect at most
    1% of its peak acceleration (toe support's too, in a gait with heel-off)."""
    rows = read_consistency_table(TABLE)
    assert not {r["gait_file"]: r["failed_checks"] for r in rows if not r["consistent"]}
    assert all(r["defect_ds"] <= 0.01 and r["defect_ss"] <= 0.01 for r in rows)
    assert all(r["defect_toe"] <= 0.01 for r in rows if r["defect_toe"] is not None)


def test_the_readme_quotes_the_computed_consistency_findings():
    section = (ROOT / "docs" / "validator.md").read_text().split("## The validator", 1)[1].split("\n## ", 1)[0]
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
