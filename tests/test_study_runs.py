"""The study runner run whole: a study killed and resumed, the same rows from both executors,
Ctrl-C, and the machine a run records (apart from tests/test_study.py so that xdist runs them beside it)."""

import csv
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from armswing_mj.study.config import plan
from armswing_mj.study.defaults import QUICK_CONFIG
from armswing_mj.study.execute import run_study
from armswing_mj.study.machine import machine
from armswing_mj.study.storage import ROW_FILES, collect, read_timing

#: One xdist worker runs this file (``--dist loadgroup``): its module fixture runs the killed and resumed study once.
pytestmark = pytest.mark.xdist_group("study_runs")
ROOT = pathlib.Path(__file__).resolve().parents[1]


#: The killed and resumed study, and the dask run beside it: the quick study's bound chain, its cold point's
#: multi-start 2 starts (what is tested is the runner, not the optima).
RUN_CONFIG = {**QUICK_CONFIG, "chains": [{"name": "bound", "mode": "bound", "starts": 2}]}


def _rows_by_key(rows):
    return {(r["chain"], r["index"]): r for r in rows}


def test_ctrl_c_stops_a_study_and_its_worker_at_once(tmp_path):
    """Ctrl-C (SIGINT to the terminal's whole process group: the study, its worker, the resource tracker)
    while a worker solves: the study exits 130 within seconds, its worker gone, with a one-line message
    and no traceback (README: "Ctrl-C stops the workers at once"). The study runs as a terminal's foreground
    job would, SIGINT at its default: a shell's background job (a CI run started with ``&``) ignores it, and
    so would the study."""
    foreground = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "from armswing_mj.cli import main; sys.exit(main())"
    )
    cmd = [sys.executable, "-c", foreground, "study", "--quick", "--out", str(tmp_path / "s"), "--workers", "1"]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    try:
        worker = None
        deadline = time.time() + 120
        while worker is None and time.time() < deadline:  # the pool's worker process, once it is solving
            children = subprocess.run(
                ["ps", "-ww", "--ppid", str(proc.pid), "-o", "pid=,pcpu=,args="],
                capture_output=True,
                check=False,
                text=True,
            ).stdout.split("\n")
            # a spawned pool worker (not the resource tracker, also a child and busy for a moment as it starts)
            busy = [int(c.split()[0]) for c in children if "spawn_main" in c and float(c.split()[1]) > 20]
            worker = busy[0] if busy else None
            time.sleep(0.5)
        assert worker is not None, "no worker started solving"
        time.sleep(2.0)
        sent = time.time()
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        took = time.time() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130 and took < 10, (proc.returncode, took, err[-300:])
    assert subprocess.run(["ps", "-p", str(worker)], capture_output=True, check=False).returncode != 0, (
        "the worker survived"
    )
    assert "interrupted" in err and "Traceback" not in err, err[-500:]


@pytest.fixture(scope="module")
def resumed_quick_study(tmp_path_factory):
    """The study's (:data:`RUN_CONFIG`) main process killed (SIGKILL, it alone, as ``kill -9 PID`` would) once its first
    point is written: its workers die with it within 10 s (the parent-death signal), nothing is written
    after; then re-run to the end (``test_dask_executor_gives_the_same_rows`` holds the resumed rows to a
    clean run's). The killed run's duration (s) is written to ``out/../killed_seconds``."""
    out = tmp_path_factory.mktemp("quick_local")
    config = out.parent / "run_config.json"
    config.write_text(json.dumps(RUN_CONFIG))
    cmd = [sys.executable, "-m", "armswing_mj.cli", "study", "--config", str(config), "--out", str(out)]
    started = time.time()
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    while not list(out.glob(ROW_FILES)) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.5)
    children = subprocess.run(
        ["ps", "-ww", "--ppid", str(proc.pid), "-o", "pid=,args="], capture_output=True, check=False, text=True
    ).stdout.splitlines()
    workers = [int(c.split()[0]) for c in children if "spawn_main" in c]
    proc.kill()
    proc.wait()
    (out.parent / "killed_seconds").write_text(str(time.time() - started))
    gone = time.time() + 10

    def alive(pid):
        state = subprocess.run(
            ["ps", "-o", "stat=", "-p", str(pid)], capture_output=True, text=True, check=False
        ).stdout.strip()
        return bool(state) and not state.startswith("Z")

    while any(alive(w) for w in workers) and time.time() < gone:
        time.sleep(0.1)
    left = [w for w in workers if alive(w)]
    if left:
        os.killpg(proc.pid, signal.SIGKILL)
    assert workers and not left, f"workers {left} of {workers} outlived the killed study"
    files = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    time.sleep(1.0)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == files, "a write after the kill"
    before = {p: p.read_text() for p in out.glob(ROW_FILES)}
    assert before, "the study wrote no row before it was killed"
    rows = run_study(RUN_CONFIG, out, executor="local", workers=2)
    return out, before, rows


@pytest.mark.slow
def test_killed_study_resumes_and_has_every_row_once(resumed_quick_study):
    out, before, rows = resumed_quick_study
    total = sum(len(c.points) for c in plan(RUN_CONFIG))
    keys = [(r["chain"], r["index"]) for r in rows]
    assert len(keys) == total == len(set(keys))
    for path, text in before.items():  # finished rows were kept, not solved again
        assert path.read_text() == text
    table = (out / "results.csv").read_text().strip().splitlines()
    assert len(table) == 1 + total
    assert sum(r["status"] == "converged" for r in rows) >= total - 1
    assert all(r["replay"] in ("pass", "fail") for r in rows if r["status"] == "converged")
    with open(out / "results.csv", newline="") as f:  # a folder outside the working directory: absolute paths
        named = [r["gait_file"] for r in csv.DictReader(f) if r["gait_file"]]
    assert named and all(pathlib.Path(g).is_absolute() and pathlib.Path(g).is_file() for g in named)
    runs = read_timing(out)  # the killed run recorded nothing; the resumed one its wall time and workers
    assert len(runs) == 1 and runs[0]["workers"] == 2 and runs[0]["rows"] == total - len(before)
    assert runs[0]["machine"] == machine()  # what its optima depend on besides the code
    kept = {(p.parent.name, int(p.stem)) for p in before}
    fresh = [r for r in rows if (r["chain"], r["index"]) not in kept]
    # a fresh row's work includes its draft's, which the killed run may have solved
    killed = float((out.parent / "killed_seconds").read_text())
    assert fresh and all(0 < r["work_seconds"] <= runs[0]["wall_seconds"] + killed for r in fresh)


def test_a_run_records_the_machine_its_optima_depend_on(tmp_path):
    """machine(): the versions installed (as importlib reads them), the CPU's widest vector set from its
    flags; the report's timing line names each run's machine once, and runs recorded without one (before
    the record existed) add nothing."""
    import importlib.metadata

    import numpy

    from armswing_mj.study.machine import LIBRARIES, machine_text
    from armswing_mj.study.report import timing_line
    from armswing_mj.study.storage import record_run

    record = machine()
    assert record["numpy"] == numpy.__version__
    assert all(record[name] == importlib.metadata.version(name) for name in LIBRARIES)
    flags = pathlib.Path("/proc/cpuinfo").read_text() if pathlib.Path("/proc/cpuinfo").is_file() else ""
    assert record["vector"] == ("avx512f" if " avx512f" in flags else "avx2" if " avx2" in flags else record["vector"])
    text = machine_text(record)
    assert (
        text.startswith(record["cpu"]) and f"numpy {record['numpy']}" in text and f"casadi {record['casadi']}" in text
    )
    rows = [{"work_seconds": 30.0}]
    record_run(tmp_path, {"started": "", "wall_seconds": 20.0, "executor": "local", "workers": 2, "rows": 1})
    assert "Computed on" not in timing_line(tmp_path, rows)
    other = dict(record, cpu="Another CPU", vector="avx512f")
    for entry in (record, record, other):
        record_run(
            tmp_path,
            {"started": "", "wall_seconds": 20.0, "executor": "local", "workers": 2, "rows": 1, "machine": entry},
        )
    line = timing_line(tmp_path, rows * 4)
    assert line.count(text) == 1 and line.count(machine_text(other)) == 1 and "a core efficiency of 75%" in line


@pytest.mark.slow
def test_dask_executor_gives_the_same_rows(resumed_quick_study, tmp_path):
    """The same study on dask.distributed gives the resumed local study's rows."""
    pytest.importorskip("dask.distributed")
    _, _, local = resumed_quick_study
    config = RUN_CONFIG
    dask_rows = run_study(config, tmp_path, executor="dask", workers=2)
    a, b = _rows_by_key(local), _rows_by_key(dask_rows)
    assert a and a.keys() == b.keys()
    for key in a:
        for field in ("status", "speed", "stiffness", "criterion", "step_length", "iterations", "replay"):
            assert a[key][field] == b[key][field], (key, field)
    assert json.loads((tmp_path / "config.json").read_text()) == config
    assert len(collect(tmp_path)) == len(a)
