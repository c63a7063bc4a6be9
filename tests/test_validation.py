"""The validator on many gaits: its findings come from its table, the table's gaits exist, the README
quotes the computed findings, and a small run has one row per gait and gain scale."""

import pathlib
import re
import time

import pytest

from armswing_mj.cli import main
from armswing_mj.study.consistency_table import consistency_findings, read_consistency_table
from armswing_mj.study.pool import map_tasks
from armswing_mj.study.validation import COLUMNS, findings, read_validation_table, run_validation

ROOT = pathlib.Path(__file__).resolve().parents[1]
TABLE = ROOT / "docs" / "validation" / "validation.csv"
PD_TABLE = ROOT / "docs" / "validation" / "joint_pd" / "validation.csv"
STUDY_TABLE = ROOT / "docs" / "validation" / "study" / "validation.csv"
CONSISTENCY_TABLE = ROOT / "docs" / "validation" / "consistency" / "consistency.csv"


def _row(path, scale, walkable, failed="", problem="paper", consistent=True):
    return {
        "gait_file": path,
        "problem": problem,
        "mode": "bound",
        "speed": 1.0,
        "stiffness": 0.0,
        "gain_scale": scale,
        "consistent": consistent,
        "walkable": walkable,
        "steps": 10,
        "steps_completed": 10 if walkable else 3,
        "failed_checks": failed,
        "tracking_rms": 0.01,
        "feedback_share": 0.2,
    }


def test_findings_are_computed_from_the_table():
    """Shares, failures by check and the agreement across gain scales, from a synthetic table."""
    rows = [_row("a", s, True) for s in (0.8, 1.0, 1.25)]
    rows += [_row("b", 0.8, False, "no_fall"), _row("b", 1.0, True), _row("b", 1.25, True)]
    rows += [
        _row("c", s, False, "foot_flat friction_ratio", problem="margins", consistent=False) for s in (0.8, 1.0, 1.25)
    ]
    text = "\n".join(findings(rows))
    assert "2 of 3 gaits (66.7%), below the 90% bar" in text
    assert "paper problem: 2 of 2" in text and "margins problem: 0 of 1" in text
    assert "  ./: 2 of 3." in text
    assert "friction_ratio 1" in text and "foot_flat 1" in text
    assert "Verdict the same at gain scales 0.8, 1, 1.25: 2 of 3 gaits (66.7%), below the 95% bar" in text
    assert "gain scale 0.8: 1 of 3 walkable" in text
    assert "Consistency (open loop, no gains) fails for 1 of 3 gaits" in text


def test_a_small_validation_has_a_row_per_gait_and_scale(tmp_path, capsys):
    paths = [ROOT / "gaits" / "paper" / "bound_1.0.npz", ROOT / "gaits" / "bound_1.0.npz"]
    rows = run_validation(paths, steps=2, scales=(1.0, 1.25))
    assert [(pathlib.Path(r["gait_file"]).name, r["gain_scale"]) for r in rows] == [
        ("bound_1.0.npz", 1.0),
        ("bound_1.0.npz", 1.25),
        ("bound_1.0.npz", 1.0),
        ("bound_1.0.npz", 1.25),
    ]
    assert all(set(r) == set(COLUMNS) for r in rows)
    assert [r["problem"] for r in rows] == ["paper", "paper", "margins", "margins"]
    assert main(["validate", str(paths[0]), "--steps", "1", "--gain-scale", "1", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md", "validation.csv"]
    assert read_validation_table(tmp_path / "validation.csv")[0]["steps"] == 1


def test_bad_validation_input_is_refused(tmp_path, capsys):
    with pytest.raises(ValueError, match="gain scales must be numbers > 0"):
        run_validation([ROOT / "gaits" / "bound_1.0.npz"], scales=(0.0,))
    assert main(["validate", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("table", [TABLE, PD_TABLE, STUDY_TABLE])
def test_the_committed_validation_names_committed_gaits(table):
    rows = read_validation_table(table)
    assert {r["gain_scale"] for r in rows} == {0.8, 1.0, 1.25}
    for r in rows:
        assert not pathlib.Path(r["gait_file"]).is_absolute() and (ROOT / r["gait_file"]).is_file()


def test_the_readme_quotes_the_computed_validation_findings():
    """Every count and share the README's validator section quotes is one the findings compute (of the
    whole-body table, the joint-PD one, the whole-body table of docs/study/'s gaits, or the consistency
    table of every committed gait)."""
    section = (ROOT / "docs" / "validator.md").read_text().split("## The validator", 1)[1].split("\n## ", 1)[0]
    text = "\n".join(
        findings(read_validation_table(TABLE))
        + findings(read_validation_table(PD_TABLE))
        + findings(read_validation_table(STUDY_TABLE))
        + consistency_findings(read_consistency_table(CONSISTENCY_TABLE))
    )
    quoted = re.findall(r"\d+ of \d+", section) + re.findall(r"\d+\.\d%", section)
    assert len(quoted) >= 6
    for value in quoted:
        assert value in text, value


def test_an_interrupted_pool_stops_its_workers_and_leaves_the_queue(tmp_path):
    """Ctrl-C (or a task's error) while many gaits are walking: the workers are terminated and the queued
    tasks cancelled, not drained. Eight tasks of 2 s on 2 workers, interrupted when the first is done:
    at most the two of the first wave finish."""
    tasks = [
        (f"import pathlib, time; time.sleep(2); pathlib.Path({str(tmp_path / str(i))!r}).touch()",) for i in range(8)
    ]

    def interrupt(done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        map_tasks(exec, tasks, workers=2, progress=interrupt)
    time.sleep(2.5)  # what a surviving worker would still finish
    assert 1 <= len(list(tmp_path.iterdir())) <= 2
