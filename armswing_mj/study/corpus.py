"""The committed gaits as a corpus: every file audited (:mod:`armswing_mj.walk.audit`), and the manifest.

``armswing check PATH...`` audits gait files (a folder stands for every ``.npz`` under it) on a process
pool. ``--manifest FILE`` records each file's sha256 with its verdict; the test suite holds the
manifest against the files (``tests/test_manifest.py``): a gait changed, added or removed since its
last audit is caught without re-running the audit, which ``.ci/run`` does as its own step.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
from collections.abc import Callable, Sequence

from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.study.pool import map_tasks
from armswing_mj.walk.audit import audit

#: The committed gaits' manifest, relative to the repository root.
MANIFEST = pathlib.Path("gaits") / "manifest.json"
#: The folders whose gaits the manifest covers, relative to the repository root.
CORPUS = ("gaits", "docs")


def gait_files(paths: Sequence[str | os.PathLike]) -> list[pathlib.Path]:
    """The gait files that ``paths`` name: a file itself, a folder every ``*.npz`` under it (hidden files and
    folders skipped: an atomic writer's temporaries, a virtual environment), in sorted order per folder.
    ValueError for a path that does not exist or a folder without gaits."""
    out: list[pathlib.Path] = []
    for given in paths:
        path = pathlib.Path(given)
        if path.is_dir():
            found = sorted(
                p for p in path.rglob("*.npz") if not any(part.startswith(".") for part in p.relative_to(path).parts)
            )
            if not found:
                raise ValueError(f"{path}: expected gait files (.npz) in this folder, found none")
            out += found
        elif path.is_file():
            out.append(path)
        else:
            raise ValueError(f"{path}: expected a gait file or a folder of them, got no such path")
    return list(dict.fromkeys(out))


def sha256(path: str | os.PathLike) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def _task(path: str) -> dict:
    result = audit(load_gait(path))
    worst = {name: c.value for name, c in result.checks.items() if isinstance(c.value, float)}
    return {
        "gait_file": path,
        "sha256": sha256(path),
        "passed": result.passed,
        "failed": result.failed(),
        "criterion": result.criterion,
        "figures": worst,
    }


def check_gaits(
    paths: Sequence[str | os.PathLike], *, workers: int = 1, progress: Callable[[int, int], None] | None = None
) -> list[dict]:
    """One row per gait file of :func:`gait_files` (``paths``): gait_file, sha256, passed, failed (the failed
    checks' names), criterion (N^2 m s) and figures (each numeric check's value). Every file is read before
    any audit runs (a bad file is a ValueError first); ``progress(done, total)`` after each gait."""
    files = [str(p) for p in gait_files(paths)]
    for p in files:
        load_gait(p)
    return map_tasks(_task, [(p,) for p in files], workers=workers, progress=progress)


def findings(rows: list[dict]) -> list[str]:
    """How many gaits pass, the failures by check, and each check's worst figure with its gait."""
    if not rows:
        return ["no gaits"]
    n, ok = len(rows), sum(r["passed"] for r in rows)
    folders = len({pathlib.Path(r["gait_file"]).parent for r in rows})
    out = [f"{ok} of {n} gait files pass every check ({folders} folders)."]
    failed: dict[str, list[str]] = {}
    for r in rows:
        for name in r["failed"]:
            failed.setdefault(name, []).append(r["gait_file"])
    for name, files in failed.items():
        out.append(f"FAILED {name}: {len(files)} gait{'s' if len(files) > 1 else ''}, e.g. {files[0]}")
    worst = {}
    for r in rows:
        for name, value in r["figures"].items():
            if name not in worst or value > worst[name][0]:
                worst[name] = (value, r["gait_file"])
    out.append("Worst figure of each check:")
    out += [f"  {name:28s} {v:9.2g}  {f}" for name, (v, f) in worst.items()]
    return out


def write_manifest(
    path: str | os.PathLike, rows: list[dict], *, command: str, root: str | os.PathLike = "."
) -> pathlib.Path:
    """The manifest (JSON, atomically): the ``command`` that audited, and per gait file, relative to ``root``
    and sorted, its sha256, verdict and failed checks."""
    gaits = {
        pathlib.Path(os.path.relpath(r["gait_file"], root)).as_posix(): {
            "sha256": r["sha256"],
            "passed": r["passed"],
            "failed": r["failed"],
        }
        for r in rows
    }
    path = pathlib.Path(path)
    with atomic_path(path) as tmp:
        pathlib.Path(tmp).write_text(
            json.dumps({"command": command, "gaits": dict(sorted(gaits.items()))}, indent=1) + "\n"
        )
    return path


def read_manifest(path: str | os.PathLike) -> dict[str, dict]:
    """The manifest's gaits: relative path -> {sha256, passed, failed}."""
    return json.loads(pathlib.Path(path).read_text())["gaits"]
