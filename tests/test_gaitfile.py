"""Gait files: round trip, atomic writes, and clear errors for bad files."""

import dataclasses
import json
import pathlib

import numpy as np
import pytest

from armswing_mj.robot import gaitfile
from armswing_mj.robot.gaitfile import GaitFileError, load_gait, write_gait

GAIT = pathlib.Path(__file__).resolve().parents[1] / "gaits" / "active_1.0.npz"


def test_round_trip(tmp_path):
    gait = load_gait(GAIT)
    out = write_gait(tmp_path / "copy.npz", gait)
    again = load_gait(out)
    for name in gaitfile.ARRAYS:
        assert np.array_equal(getattr(gait, name), getattr(again, name), equal_nan=True)
    assert again.meta == gait.meta
    assert [p.name for p in tmp_path.iterdir()] == ["copy.npz"]  # no temporary left behind


def test_failed_write_leaves_no_file(tmp_path, monkeypatch):
    gait = load_gait(GAIT)

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(OSError, match="disk full"):
        write_gait(tmp_path / "g.npz", gait)
    assert list(tmp_path.iterdir()) == []


def test_missing_file():
    with pytest.raises(GaitFileError, match="gait file not found"):
        load_gait("/nonexistent/gait.npz")


def test_truncated_file(tmp_path):
    data = GAIT.read_bytes()
    bad = tmp_path / "truncated.npz"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(GaitFileError, match=r"not a gait file \(.npz zip archive\)"):
        load_gait(bad)


def test_foreign_npz(tmp_path):
    bad = tmp_path / "foreign.npz"
    np.savez(bad, weights=np.zeros(3))
    with pytest.raises(GaitFileError, match="not an armswing gait file: missing arrays t, phase"):
        load_gait(bad)


def _edited(tmp_path, **changes):
    with np.load(GAIT) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays["meta"]))
    for key, value in changes.items():
        if key in meta:
            meta[key] = value
        else:
            arrays[key] = value
    arrays["meta"] = np.array(json.dumps(meta))
    path = tmp_path / "edited.npz"
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"schema": "other/9"}, "schema must be 'armswing-gait/1'"),
        ({"mode": "flying"}, "arm mode must be one of"),
        ({"joint_names": ["a"]}, "joint_names must"),
        ({"qpos": np.zeros((3, 11))}, r"array qpos must have shape \(42, 11\)"),
        ({"tau": np.full((42, 8), np.nan)}, "array tau has non-finite entries"),
        ({"speed": "fast"}, "meta.speed must be a finite number"),
        (
            {"samples": [0, 30]},
            r"meta.samples must be one positive integer per phase of the gait \(2: n_ds, n_ss\), got \[0, 30\]",
        ),
        (
            {"samples": [11, 31, 21]},
            r"meta.samples must be one positive integer per phase of the gait \(2: n_ds, n_ss\), got \[11, 31, 21\]",
        ),
        ({"joint_names": ["a", "a"]}, "joint_names must be a non-empty list of distinct names"),
    ],
)
def test_malformed_files(tmp_path, changes, message):
    with pytest.raises(GaitFileError, match=message):
        load_gait(_edited(tmp_path, **changes))


def test_the_meta_is_every_key_of_the_file_and_nothing_else(tmp_path):
    """GaitMeta holds each key of the file's JSON (the committed file's object again, key for key);
    a key it does not declare, or a required one missing, is one error naming it."""
    with np.load(GAIT) as npz:
        arrays = {k: npz[k] for k in npz.files}
    raw = json.loads(str(arrays["meta"]))
    assert load_gait(GAIT).meta.to_json() == raw
    for edit, message in (
        (dict(raw, wings=2), "meta has unknown keys wings"),
        ({k: v for k, v in raw.items() if k != "mu"}, "meta lacks mu"),
    ):
        arrays["meta"] = np.array(json.dumps(edit))
        np.savez(tmp_path / "edited.npz", **arrays)
        with pytest.raises(GaitFileError, match=message):
            load_gait(tmp_path / "edited.npz")


def test_a_meta_that_breaks_its_rules_is_not_written(tmp_path):
    gait = load_gait(GAIT)
    broken = dataclasses.replace(gait, meta=gait.meta.replace(ds_time=2 * gait.step_time))
    with pytest.raises(GaitFileError, match="meta.ds_time must be in"):
        write_gait(tmp_path / "broken.npz", broken)
    assert list(tmp_path.iterdir()) == []


def test_a_gait_file_name_says_the_problem_it_was_solved_under():
    """The paper's problem keeps the plain name; the margins variant and any other limits are tagged, the
    latter by a hash of the limits, so two problems' optima never share a name."""
    from armswing_mj.robot.arms import ArmConfig
    from armswing_mj.robot.params import solve_limits

    arms = ArmConfig("active")
    names = {
        key: gaitfile.gait_file_name(arms, 1.0, limits=solve_limits(problem, limits))
        for key, (problem, limits) in {
            "paper": ("paper", None),
            "margins": ("margins", None),
            "mu": ("paper", {"mu": 0.5}),
            "mu again": ("paper", {"mu": 0.5}),
            "clearance": ("paper", {"clearance": 0.01}),
        }.items()
    }
    assert names["paper"] == "active_1.0.npz" and names["margins"] == "active_1.0_margins.npz"
    assert names["mu"] == names["mu again"] != names["clearance"]
    assert names["mu"].startswith("active_1.0_paper-") and names["clearance"].startswith("active_1.0_custom-")
    assert gaitfile.gait_file_name(arms, 1.0) == "active_1.0.npz"  # a study's chain names carry no tag
