"""The manifest of the committed gaits (gaits/manifest.json, written by ``armswing check gaits docs
--manifest gaits/manifest.json``): every committed gait file is listed with its present sha256 and
passed every check of its audit (armswing_mj/walk/audit.py) when it was last audited, so a gait added,
changed or removed since is caught here without re-running the audit; ``.ci/run`` re-runs it whole."""

import pathlib

from armswing_mj.study.corpus import CORPUS, MANIFEST, gait_files, read_manifest, sha256

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_every_committed_gait_is_in_the_manifest_as_audited():
    listed = read_manifest(ROOT / MANIFEST)
    present = {p.relative_to(ROOT).as_posix(): p for p in gait_files([ROOT / c for c in CORPUS])}
    assert len(present) >= 615
    assert sorted(set(present) - set(listed)) == [], "committed gaits never audited: run armswing check"
    assert sorted(set(listed) - set(present)) == [], "the manifest lists gaits that are gone"
    changed = [name for name, path in present.items() if sha256(path) != listed[name]["sha256"]]
    assert changed == [], "gaits changed since their audit: run armswing check gaits docs --manifest ..."
    failed = {name: entry["failed"] for name, entry in listed.items() if not entry["passed"]}
    assert failed == {}
