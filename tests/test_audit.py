"""The audit of a gait file (armswing_mj/walk/audit.py, ``armswing check``): a committed gait passes every
check, and each law's check fails when the file is made to break that law (negative controls: a check
that cannot fail is no check)."""

import dataclasses
import json
import pathlib

import numpy as np
import pytest

from armswing_mj.cli import main
from armswing_mj.robot.gaitfile import load_gait, write_gait
from armswing_mj.walk.audit import audit

ROOT = pathlib.Path(__file__).resolve().parents[1]
PASSIVE = load_gait(ROOT / "gaits" / "passive_1.0.npz")


def _broken(gait, **arrays):
    meta = arrays.pop("meta", gait.meta)
    return dataclasses.replace(gait, meta=meta, **arrays)


def _edit(array, index, delta):
    out = array.copy()
    out[index] += delta
    return out


def test_a_committed_gait_passes_every_check():
    result = audit(PASSIVE)
    assert result.passed, result.failed()
    assert {
        "recorded_status",
        "law_eq_1",
        "law_impact",
        "law_periodicity",
        "rows_torque",
        "criterion_recorded",
        "zmp_column",
        "derivative_rate",
        "consistency_defect_ss",
    } <= set(result.checks)


def _names(gait):
    return gait.meta.joint_names


SS = int(np.flatnonzero(PASSIVE.phase == 1)[5])
N_DS = PASSIVE.n_ds
SHOULDER = _names(PASSIVE).index("shoulder_1")
ROOT_X = _names(PASSIVE).index("root_x")

BREAKS = {
    # law broken: (how, the check that must fail)
    "solver did not converge": (
        lambda g: _broken(g, meta=g.meta.replace(solver={**g.meta.solver, "status": "failed"})),
        "recorded_status",
    ),
    "criterion misrecorded by 1%": (
        lambda g: _broken(g, meta=g.meta.replace(criterion=g.meta.criterion * 1.01)),
        "criterion_recorded",
    ),
    "stance foot slides 0.1 mm": (lambda g: _broken(g, qpos=_edit(g.qpos, (SS, ROOT_X), 1e-4)), "law_contact_ss"),
    "a torque off by 1 N m": (lambda g: _broken(g, tau=_edit(g.tau, (SS, 0), 1.0)), "law_eq_1"),
    "post-impact rate off by 1e-3": (lambda g: _broken(g, qvel=_edit(g.qvel, (N_DS, SHOULDER), 1e-3)), "law_impact"),
    "arm not periodic by 1e-3 rad": (lambda g: _broken(g, qpos=_edit(g.qpos, (-1, SHOULDER), 1e-3)), "law_periodicity"),
    "friction beyond the cone": (
        lambda g: _broken(g, grf=_edit(g.grf, (SS, 0), 1.5 * g.meta.mu * g.grf[SS, 1] - g.grf[SS, 0])),
        "rows_friction_ss",
    ),
    "ZMP column shifted 1 mm": (lambda g: _broken(g, zmp=_edit(g.zmp, SS, 1e-3)), "zmp_column"),
    "accelerations twice too large": (lambda g: _broken(g, qacc=2 * g.qacc), "derivative_rate"),
    "torques 5% too weak": (
        lambda g: _broken(g, tau=0.95 * g.tau, meta=g.meta.replace(criterion=g.meta.criterion * 0.95**2)),
        "consistency_defect_ss",
    ),
}


@pytest.mark.parametrize("law", BREAKS)
def test_each_check_fails_when_its_law_is_broken(law):
    how, check = BREAKS[law]
    result = audit(how(PASSIVE))
    assert not result.passed and check in result.failed(), result.failed()


def test_armswing_check_exits_1_and_the_manifest_records_the_failure(tmp_path, capsys):
    folder = tmp_path / "gaits"
    folder.mkdir()
    write_gait(folder / "good.npz", PASSIVE)
    write_gait(folder / "bad.npz", BREAKS["a torque off by 1 N m"][0](PASSIVE))
    manifest = tmp_path / "manifest.json"
    assert main(["-q", "check", str(folder), "--workers", "1", "--manifest", str(manifest)]) == 1
    out = capsys.readouterr().out
    assert "1 of 2 gait files pass every check" in out and "FAILED law_eq_1" in out
    gaits = json.loads(manifest.read_text())["gaits"]
    assert {pathlib.PurePath(k).name: v["passed"] for k, v in gaits.items()} == {"bad.npz": False, "good.npz": True}


@pytest.mark.parametrize(
    "given, expected",
    [
        ("nowhere.npz", "expected a gait file or a folder of them"),
        ("empty", "expected gait files (.npz) in this folder"),
    ],
)
def test_armswing_check_refuses_a_missing_path_or_an_empty_folder(tmp_path, capsys, given, expected):
    (tmp_path / "empty").mkdir()
    assert main(["check", str(tmp_path / given)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0]
