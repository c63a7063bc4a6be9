"""Bad input, tried as a new user would: each probe is one line of error, its exit code, before any work,
and nothing written. The table is the documentation of the errors."""

import dataclasses
import fcntl
import json
import multiprocessing
import os
import pathlib
import signal
import subprocess
import sys
import time

import gymnasium
import numpy as np
import pytest

from armswing_mj.cli import main
from armswing_mj.robot.atomic import atomic_path, remove_partials
from armswing_mj.robot.gaitfile import load_gait, write_gait
from armswing_mj.study.defaults import QUICK_CONFIG
from armswing_mj.study.execute import run_study
from armswing_mj.study.storage import ROW_FILES, collect, write_row
from armswing_mj.walk.env import CONTROL_ENV_ID as ENV_ID

ROOT = pathlib.Path(__file__).resolve().parents[1]
GAIT = ROOT / "gaits" / "bound_1.0.npz"


def _gait_file(tmp_path, **changes) -> str:
    """The committed bound gait with meta keys or arrays changed, as a new file."""
    gait = load_gait(GAIT)
    raw = gait.meta.to_json()
    keys = {f.name for f in dataclasses.fields(gait.meta)}  # the meta's, those the file holds and the optional ones
    meta = dict(raw, **{k: v for k, v in changes.items() if k in keys})
    arrays = {k: v for k, v in changes.items() if k not in keys}
    path = tmp_path / "edited.npz"
    with np.load(GAIT) as npz:
        data = {k: npz[k] for k in npz.files}
    data.update(arrays, meta=np.array(json.dumps(meta)))
    np.savez(path, **data)
    return str(path)


def _replay(tmp_path, **changes) -> list[str]:
    """The replay command of the committed bound gait edited by ``changes``."""
    return ["replay", "--out", str(tmp_path / "o"), _gait_file(tmp_path, **changes)]


def _config(tmp_path, config) -> str:
    path = tmp_path / "study.json"
    path.write_text(json.dumps(config))
    return str(path)


# (name, argv builder, message in the one error line, exit code)
PROBES = [
    (
        "out an existing file",
        lambda d: ["optimize", "--mode", "bound", "--speed", "1", "--out", str(GAIT)],
        "expected a folder, got an existing file",
        2,
    ),
    (
        "out a gait file's name for a folder",
        lambda d: ["optimize", "--mode", "bound", "--speed", "1", "--out", str(d / "mine.npz")],
        "expected a folder (the command names its files), got a .npz file name",
        2,
    ),
    (
        "an even sample count",
        lambda d: ["optimize", "--mode", "bound", "--speed", "1", "--samples", "10,31", "--out", str(d)],
        "samples must be [n_ds, n_ss]: odd sample counts 3-101",
        2,
    ),
    (
        "out where nothing can be written",
        lambda d: ["optimize", "--mode", "bound", "--speed", "1", "--out", "/proc/none"],
        "cannot write there",
        1,
    ),
    (
        "a speed beyond walking",
        lambda d: ["optimize", "--mode", "bound", "--speed", "4"],
        "speed must be at most 2.88 m/s",
        2,
    ),
    (
        "bound arms with a spring",
        lambda d: ["optimize", "--mode", "bound", "--speed", "1", "--stiffness", "5"],
        "bound arms have no shoulder joint to carry a spring",
        2,
    ),
    (
        "a stiffness that is no number",
        lambda d: ["optimize", "--mode", "passive", "--speed", "1", "--stiffness", "x"],
        "shoulder stiffness must be a number >= 0 in N m/rad, or 'free'",
        2,
    ),
    (
        "a k range of 1e12 values",
        lambda d: ["scan-stiffness", "--speed", "1", "--stiffness", "0:1e12:1", "--out", str(d / "s")],
        "a range holds at most 1000 values",
        2,
    ),
    (
        "a k range of ten million values",
        lambda d: ["scan-stiffness", "--speed", "1", "--stiffness", "0:1e6:0.1", "--out", str(d / "s")],
        "a range holds at most 1000 values",
        2,
    ),
    (
        "a config key misspelt",
        lambda d: ["study", "--config", _config(d, {**QUICK_CONFIG, "replay_stepz": 3}), "--out", str(d / "s")],
        "unknown key 'replay_stepz'",
        2,
    ),
    (
        "a chain key misspelt",
        lambda d: [
            "study",
            "--config",
            _config(d, {"chains": [{"name": "p", "mode": "passive", "stifness": "0:10:5"}]}),
            "--out",
            str(d / "s"),
        ],
        "unknown key 'stifness'",
        2,
    ),
    (
        "replay steps not an integer",
        lambda d: ["study", "--config", _config(d, {**QUICK_CONFIG, "replay_steps": "10"}), "--out", str(d / "s")],
        "'replay_steps' must be an integer >= 1",
        2,
    ),
    ("a study folder that is a file", lambda d: ["study", "--quick", "--out", str(GAIT)], "expected a folder", 2),
    (
        "gait joint_names a number",
        lambda d: _replay(d, joint_names=5),
        "joint_names must be a non-empty list of distinct names",
        2,
    ),
    (
        "gait without single support",
        lambda d: _replay(d, phase=np.zeros(42, dtype=int)),
        "phase must hold the walk gait's phases, integers 0 (DS) then 1 (SS)",
        2,
    ),
    (
        "heel-off with passive arms",
        lambda d: ["optimize", "--mode", "passive", "--speed", "1", "--structure", "heel_off", "--out", str(d / "o")],
        "the heel_off gait takes bound or active arms",
        2,
    ),
    (
        "gait of an unknown structure",
        lambda d: _replay(d, structure="run"),
        "meta.structure: gait structure must be one of walk, heel_off; got 'run'",
        2,
    ),
    ("gait step_time 1e6", lambda d: _replay(d, step_time=1e6), "meta.step_time must be in (0, 10]", 2),
    ("gait step_time 0", lambda d: _replay(d, step_time=0.0), "meta.step_time must be in (0, 10]", 2),
    ("gait ds_time beyond T", lambda d: _replay(d, ds_time=5.0), "meta.ds_time must be in (0, step_time", 2),
    ("gait t constant", lambda d: _replay(d, t=np.zeros(42)), "t must rise strictly", 2),
    ("gait speed true", lambda d: _replay(d, speed=True), "meta.speed must be a finite number", 2),
    (
        "a text file named .npz",
        lambda d: ["replay", "--out", str(d / "o"), str(_text(d))],
        "not a gait file (.npz zip archive)",
        2,
    ),
    (
        "a video frame rate of 0",
        lambda d: ["replay", str(GAIT), "--video", "--fps", "0", "--out", str(d / "o")],
        "expected a number in [1, 120], got '0'",
        2,
    ),
]


def _text(d: pathlib.Path) -> pathlib.Path:
    path = d / "notes.npz"
    path.write_text("not a gait\n")
    return path


@pytest.mark.parametrize("name, argv, message, code", PROBES, ids=[p[0] for p in PROBES])
def test_bad_input_is_one_line_before_any_work(tmp_path, capsys, name, argv, message, code):
    args = argv(tmp_path)
    before = set(tmp_path.rglob("*"))
    try:
        got = main(args)
    except SystemExit as exc:  # argparse
        got = exc.code
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert got == code, err
    assert len(err) == 1 and message in err[0], err  # one line, and no banner: no work had started
    assert not captured.out
    assert {p for p in tmp_path.rglob("*") if not p.is_dir()} <= {p for p in before if not p.is_dir()}


def test_env_refuses_non_finite_actions_and_takes_a_path():
    env = gymnasium.make(ENV_ID, arm_mode="bound", reference_gait=GAIT)  # a pathlib.Path
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be 6 finite numbers"):
        env.step(np.full(6, np.nan))
    assert not (pathlib.Path.cwd() / "MUJOCO_LOG.TXT").exists() or "MUJOCO_LOG.TXT" in (ROOT / ".gitignore").read_text()


def _study_dir(tmp_path) -> pathlib.Path:
    out = tmp_path / "study"
    out.mkdir()
    (out / "config.json").write_text(json.dumps(QUICK_CONFIG))
    return out


def test_resume_with_another_config_is_refused_unless_restart(tmp_path):
    out = _study_dir(tmp_path)
    other = {**QUICK_CONFIG, "speeds": "1.0,1.1,1.2"}
    with pytest.raises(ValueError, match=r"holds a study of another configuration \(differs in speeds\).*--restart"):
        run_study(other, out)
    assert json.loads((out / "config.json").read_text()) == QUICK_CONFIG  # not overwritten


def test_a_row_of_another_point_is_refused(tmp_path):
    out = _study_dir(tmp_path)
    write_row(
        out / "rows" / "bound" / "000.json",
        {
            "chain": "bound",
            "index": 0,
            "mode": "bound",
            "speed": 0.9,
            "stiffness": 0.0,
            "free_stiffness": False,
            "problem": "paper",
            "branch": "",
        },
    )
    with pytest.raises(ValueError, match=r"000.json: a row of another point \(speed 0.9 \(planned 1.0\)\)"):
        run_study(QUICK_CONFIG, out)


def test_a_second_run_on_one_folder_is_refused(tmp_path):
    out = _study_dir(tmp_path)
    with open(out / ".lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ValueError, match="is in use by another run"):
            run_study(QUICK_CONFIG, out)


def test_rows_of_chains_not_planned_are_not_counted(tmp_path):
    out = tmp_path / "s"
    write_row(out / "rows" / "bound" / "000.json", {"chain": "bound", "index": 0})
    write_row(out / "rows" / "old" / "000.json", {"chain": "old", "index": 0})
    assert [r["chain"] for r in collect(out, ["bound"])] == ["bound"]


def _killed_inside_write(target: str, kind: str) -> None:
    """In a child: write ``target`` and die by SIGKILL between the temporary's creation and its rename."""
    os.replace = lambda *a: os.kill(os.getpid(), signal.SIGKILL)  # the rename never comes
    if kind == "row":
        write_row(pathlib.Path(target), {"chain": "c", "index": 99})
    else:
        write_gait(target, load_gait(GAIT))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["row", "gait"])
def test_kill_inside_a_write_leaves_nothing_a_reader_sees(tmp_path, kind):
    """Twenty times: rows 000-002 written, a kill inside the next write, a resume that sweeps the
    temporary and writes it again: every row exactly once, the finished ones byte-identical."""
    context = multiprocessing.get_context("fork")
    folder = tmp_path / "rows" / "c"
    for i in range(3):
        write_row(folder / f"{i:03d}.json", {"chain": "c", "index": i})
    finished = {p: p.read_bytes() for p in folder.iterdir()}
    target = folder / "003.json" if kind == "row" else tmp_path / "gaits" / "c_1.0.npz"
    for _ in range(20):
        child = context.Process(target=_killed_inside_write, args=(str(target), kind))
        child.start()
        child.join()
        assert child.exitcode == -signal.SIGKILL
        assert not target.exists()
        assert [r["index"] for r in collect(tmp_path)] == [0, 1, 2]  # the partial is invisible
        assert remove_partials(tmp_path) == 1
        if kind == "row":
            write_row(target, {"chain": "c", "index": 3})
        else:
            write_gait(target, load_gait(GAIT))
        assert {p.name for p in target.parent.iterdir()} >= {target.name}
        assert not [p for p in tmp_path.rglob(".*") if p.is_file()]
        target.unlink()
    assert {p: p.read_bytes() for p in folder.iterdir()} == finished


def test_gait_files_bear_exactly_the_name_given(tmp_path):
    path = write_gait(tmp_path / "g.npz", dataclasses.replace(load_gait(GAIT)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.npz"] and load_gait(path).meta.speed == 1.0
    with atomic_path(tmp_path / "x.json") as tmp:
        assert ".partial" in tmp and not list(tmp_path.glob(ROW_FILES))


@pytest.mark.slow
def test_ctrl_c_stops_the_workers_keeps_the_rows_and_exits_130(tmp_path):
    """SIGINT to the main process alone, once a row is written: one line, exit 130, within seconds.
    (The child takes SIGINT as from a terminal: a background job of a non-interactive shell, as CI
    may be, inherits SIGINT ignored, and Python then keeps ignoring it.)"""
    out = tmp_path / "study"
    # bound arms at two speeds write their rows in seconds while active arms at three still solve: a
    # study with work left when the signal comes (a study that has written every row is done)
    config = tmp_path / "five_points.json"
    chains = [
        {"name": "b", "mode": "bound", "speeds": "1.0,1.1", "starts": 2},
        {"name": "a", "mode": "active", "speeds": "0.9,1.0,1.1", "starts": 2},
    ]
    config.write_text(json.dumps({"replay_steps": 2, "chains": chains}))
    code = (
        "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "from armswing_mj.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "study", "--config", str(config), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 400
    while not list(out.glob(ROW_FILES)) and time.time() < deadline and proc.poll() is None:
        time.sleep(0.5)
    assert list(out.glob(ROW_FILES)), "the study wrote no row"
    proc.send_signal(signal.SIGINT)
    sent = time.time()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert time.time() - sent < 20
    line = err.strip().splitlines()[-1]
    kept = len(list(out.glob(ROW_FILES)))
    assert kept < 5 and line == f"armswing: interrupted: {kept} of 5 rows kept; re-run the same command to resume"


def _pool_workers(pid: int) -> list[int]:
    """The spawned pool workers among a process's children (not the resource tracker), by command line."""
    children = subprocess.run(
        ["ps", "-ww", "--ppid", str(pid), "-o", "pid=,args="], capture_output=True, check=False, text=True
    ).stdout.splitlines()
    return [int(c.split()[0]) for c in children if "spawn_main" in c]


def _alive(pid: int) -> bool:
    state = subprocess.run(["ps", "-o", "stat=", "-p", str(pid)], capture_output=True, check=False, text=True).stdout
    return bool(state.strip()) and not state.strip().startswith("Z")


def _snapshot(folder: pathlib.Path) -> dict:
    return {p: (p.stat().st_mtime_ns, p.stat().st_size) for p in folder.rglob("*") if p.is_file()}


def _signalled(args: list[str], sig: signal.Signals, settle: float = 0.0) -> tuple[subprocess.Popen, str, list[int]]:
    """Run ``armswing ARGS``, send ``sig`` to its main process alone once two pool workers run (after
    ``settle`` s more), and return the process, its stderr and the workers still alive 10 s later."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "armswing_mj.cli", *args],
        cwd=ROOT,
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline, workers = time.time() + 60, []
        while len(workers) < 2 and time.time() < deadline and proc.poll() is None:
            time.sleep(0.2)
            workers = _pool_workers(proc.pid)
        assert len(workers) == 2, f"{args[0]} started {len(workers)} workers"
        time.sleep(settle)
        proc.send_signal(sig)
        sent = time.time()
        _, err = proc.communicate(timeout=10)  # a surviving worker holds stderr open: this times out
        while any(_alive(w) for w in workers) and time.time() - sent < 10:
            time.sleep(0.1)
        return proc, err, [w for w in workers if _alive(w)]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_a_signalled_study_leaves_no_worker_and_no_late_write(tmp_path, sig):
    """SIGTERM or SIGKILL to a study's main process alone (its 2 workers solving): within 10 s none of
    its workers is left (SIGKILL: by the parent-death signal; SIGTERM: stopped as Ctrl-C stops them, one
    line, exit 143), and nothing in the folder changes after that."""
    out = tmp_path / "s"
    proc, err, left = _signalled(["study", "--quick", "--out", str(out), "--workers", "2"], sig, settle=1.0)
    assert not left, f"workers {left} outlived the study ({sig.name})"
    if sig is signal.SIGTERM:
        assert proc.returncode == 143, err[-300:]
        assert err.strip().splitlines()[-1].startswith("armswing: terminated: ") and "Traceback" not in err, err
    else:
        assert proc.returncode == -signal.SIGKILL
    before = _snapshot(out)
    time.sleep(2.0)
    assert _snapshot(out) == before


def test_sigterm_stops_the_optimiser_s_workers_at_once(tmp_path):
    """``armswing optimize --workers 2`` (two starts solving): SIGTERM ends it in seconds, exit 143, one
    line, both workers gone; SIGKILL of the main process takes its workers with it."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        proc, err, left = _signalled(
            ["optimize", "--mode", "passive", "--speed", "1.0", "--workers", "2", "--out", str(tmp_path), "--quiet"],
            sig,
        )
        assert not left, f"workers {left} outlived optimize ({sig.name})"
        if sig is signal.SIGTERM:
            assert proc.returncode == 143 and err.strip().splitlines() == ["armswing: terminated"], err[-300:]
        assert list(tmp_path.iterdir()) == []


def test_a_signalled_validate_leaves_no_worker(tmp_path):
    """``armswing validate`` of four gaits on 2 workers (each walking 10 steps): SIGTERM ends it, exit 143,
    one line; SIGKILL of its main process alone takes its workers with it, within 10 s."""
    gaits = [str(ROOT / "gaits" / f"{m}_1.0.npz") for m in ("bound", "active")] * 2
    for sig in (signal.SIGTERM, signal.SIGKILL):
        proc, err, left = _signalled(
            ["validate", *gaits, "--steps", "10", "--workers", "2", "--out", str(tmp_path / sig.name), "--quiet"], sig
        )
        assert not left, f"workers {left} outlived validate ({sig.name})"
        if sig is signal.SIGTERM:
            assert proc.returncode == 143 and err.strip().splitlines()[-1].startswith("armswing: terminated"), err[
                -300:
            ]


def _study_cli(out, capsys, *extra, config=None):
    """``armswing study`` on ``out`` (the quick config unless given): exit code and stderr lines."""
    path = out.parent / "config.json"
    path.write_text(json.dumps(config or QUICK_CONFIG))
    code = main(["study", "--config", str(path), "--out", str(out), "--workers", "1", "--quiet", *extra])
    return code, capsys.readouterr().err.strip().splitlines()


def test_a_lock_that_is_a_link_is_refused_and_its_target_untouched(tmp_path, capsys):
    out = _study_dir(tmp_path)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (out / ".lock").symlink_to(victim)
    code, err = _study_cli(out, capsys)
    assert code == 2 and len(err) == 1 and ".lock is a symbolic link" in err[0], err
    assert victim.read_text() == "precious"


def test_restart_refuses_a_folder_no_study_made(tmp_path, capsys):
    """``--out . --restart`` from a repository root must not delete its gaits: a folder without the study
    marker, holding other files, is refused with one line and left as it was."""
    out = tmp_path / "repo"
    (out / "gaits").mkdir(parents=True)
    (out / "gaits" / "bound_1.0.npz").write_bytes(b"committed")
    (out / "config.json").write_text("{}")
    (out / "results.csv").write_text("a,b\n")
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    code, err = _study_cli(out, capsys, "--restart")
    assert code == 2 and len(err) == 1 and "--restart clears only a folder a study run made" in err[0], err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != ".lock"} == before


def test_restart_clears_a_folder_a_study_made(tmp_path, monkeypatch):
    """A folder a study run marked is cleared by a restart (the run itself is not needed to see it)."""
    from armswing_mj.study import execute

    out = _study_dir(tmp_path)
    monkeypatch.setattr(execute, "_run", lambda *a: [])
    run_study(QUICK_CONFIG, out)
    assert (out / execute.MARKER).is_file()
    write_row(out / "rows" / "bound" / "000.json", {"chain": "bound", "index": 0})
    run_study({**QUICK_CONFIG, "speeds": "1.0,1.1,1.2"}, out, restart=True)
    assert not (out / "rows").exists() and json.loads((out / "config.json").read_text())["speeds"] == "1.0,1.1,1.2"


@pytest.mark.parametrize("linked", ["rows", "gaits", "rows/bound"])
def test_a_linked_rows_or_gaits_folder_is_refused(tmp_path, capsys, linked):
    out = _study_dir(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / linked).parent.mkdir(parents=True, exist_ok=True)
    (out / linked).symlink_to(elsewhere, target_is_directory=True)
    code, err = _study_cli(out, capsys)
    assert code == 2 and len(err) == 1 and f"{linked} is a symbolic link" in err[0], err
    assert list(elsewhere.iterdir()) == []


@pytest.mark.parametrize("name", ["x/../../victim/evil", "a" * 250, "ä", "1st", ""])
def test_a_chain_name_that_is_no_safe_folder_name_is_refused_before_any_work(tmp_path, capsys, name):
    config = {**QUICK_CONFIG, "chains": [{**QUICK_CONFIG["chains"][0], "name": name}]}
    out = tmp_path / "s"
    code, err = _study_cli(out, capsys, config=config)
    assert code == 2 and len(err) == 1 and "1-64 ASCII letters, digits and _" in err[0] and len(err[0]) < 300, err
    assert not out.exists()


def test_a_zip_bomb_or_a_lying_array_header_is_refused_before_any_array_is_read(tmp_path, capsys):
    """A gait file is bounded by its archive's directory and its arrays' headers: a member that unpacks to
    more than MAX_GAIT_BYTES (a zip bomb: 1 MB of zeros a few kB packed, with the limit lowered to show
    it), or an .npy header claiming a huge shape, is one line, exit 2, no traceback, no allocation."""
    import zipfile

    from armswing_mj.robot import gaitfile

    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("t.npy", b"\0" * 2**20)
    lying = tmp_path / "lying.npz"
    header = np.lib.format.header_data_from_array_1_0(np.zeros(3))
    header["shape"] = (10**12,)
    import io

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, header)
    with zipfile.ZipFile(lying, "w") as z:
        z.writestr("t.npy", buf.getvalue() + b"\0" * 24)
    old = gaitfile.MAX_GAIT_BYTES
    gaitfile.MAX_GAIT_BYTES = 2**19
    try:
        with pytest.raises(gaitfile.GaitFileError, match=r"bomb.npz: unpacks to 1048576 bytes"):
            gaitfile.load_gait(bomb)
    finally:
        gaitfile.MAX_GAIT_BYTES = old
    with pytest.raises(gaitfile.GaitFileError, match=r"lying.npz: array t claims shape \(1000000000000,\)"):
        gaitfile.load_gait(lying)
    assert main(["replay", str(lying), "--steps", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "claims shape" in err[0]


@pytest.mark.parametrize(
    "content", [None, b"[" * 100000 + b"]" * 100000, b"\xff\xfe{}"], ids=["dev-zero", "deep", "not-utf8"]
)
def test_a_config_that_is_endless_deep_or_not_text_is_one_line(tmp_path, capsys, content):
    path = "/dev/zero" if content is None else tmp_path / "c.json"
    if content is not None:
        path.write_bytes(content)
    assert main(["study", "--config", str(path), "--out", str(tmp_path / "s"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0] and "Traceback" not in err[0], err
    assert not (tmp_path / "s").exists()


def test_an_unknown_mujoco_gl_is_one_line_and_exit_2():
    """MUJOCO_GL=foo makes ``import mujoco`` raise: every command says so in one line, exit 2, no traceback."""
    env = dict(os.environ, MUJOCO_GL="foo")
    proc = subprocess.run(
        [sys.executable, "-m", "armswing_mj.cli", "replay", str(GAIT), "--steps", "1"],
        env=env,
        capture_output=True,
        text=True,
        cwd=ROOT,
        check=False,
    )
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "MUJOCO_GL" in lines[0] and "expected egl" in lines[0], lines


def test_no_gl_context_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    """A backend that cannot make a context (EGL or OSMesa missing): one line naming MUJOCO_GL and the
    packages, exit 2 (bad environment), before the replay's work, not a traceback with the exit of a
    failed check."""
    import mujoco

    def broken(*args, **kwargs):
        raise RuntimeError("no EGL display")

    monkeypatch.setattr(mujoco, "Renderer", broken)
    assert main(["replay", str(GAIT), "--steps", "1", "--video", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot render with MUJOCO_GL=" in err[0] and "libegl1" in err[0], err
    assert list(tmp_path.iterdir()) == []  # found before the replay: no report, no plot


@pytest.mark.parametrize("exe", ["/nonexistent/ffmpeg", "README.md"], ids=["missing", "not executable"])
def test_no_ffmpeg_for_a_video_is_one_line_and_exit_2_before_any_work(tmp_path, capsys, monkeypatch, exe):
    """A video needs the ffmpeg binary (the imageio-ffmpeg wheel's, or IMAGEIO_FFMPEG_EXE, which
    imageio-ffmpeg takes on trust): one that is missing or not executable is one line naming the variable
    and the package, exit 2, found before the replay (no report, no plot, no still)."""
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(ROOT / exe) if exe == "README.md" else exe)
    assert main(["replay", str(GAIT), "--steps", "1", "--video", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no ffmpeg binary to write videos with (IMAGEIO_FFMPEG_EXE=" in err[0], err
    assert "pip install imageio-ffmpeg" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_walk_that_falls_before_its_plot_window_is_a_failed_check_not_an_error(tmp_path, capsys):
    """Gains x 1000 make the biped fall in its first step: the replay writes its report and plot (the
    steps it has) and exits 1 (a failed check), not 2 with numpy's "zero-size array" message."""
    code = main(
        [
            "replay",
            str(ROOT / "gaits" / "passive_1.0.npz"),
            "--steps",
            "3",
            "--gain-scale",
            "1000",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err
    assert code == 1 and "failed checks: no_fall" in err and "zero-size" not in err, err[-300:]
    assert {p.suffix for p in tmp_path.iterdir()} == {".json", ".png"}


@pytest.mark.parametrize(
    "content,message",
    [
        (b"[1, 2]", "expected the row of chain 'bound', index 0; got a JSON list"),
        (b"null", "got a JSON NoneType"),
        (b'{"chain": "x/../../victim/evil", "index": 0}', "got chain 'x/../../victim/evil', index 0"),
        (b"{not json", "not a row file (JSONDecodeError"),
        (b"\xff\xfe", "not a row file (UnicodeDecodeError"),
        (b" " * (2**20 + 1), "larger than 1048576 bytes: expected a row file"),
        (b'{"chain": "bound", "index": 0, "criterion": "cheap"}', 'criterion must be a number; got "cheap"'),
        (b'{"chain": "bound", "index": 0, "warm_from": [1, "x"]}', "warm_from must be a list of integers"),
        (b'{"chain": "bound", "index": 0, "free_stiffness": 1}', "free_stiffness must be a bool; got 1"),
    ],
)
def test_a_corrupt_or_misplaced_row_is_one_line_naming_its_file(tmp_path, capsys, content, message):
    out = _study_dir(tmp_path)
    (out / "rows" / "bound").mkdir(parents=True)
    (out / "rows" / "bound" / "000.json").write_bytes(content)
    code, err = _study_cli(out, capsys)
    assert code == 2 and len(err) == 1 and "rows/bound/000.json" in err[0] and message in err[0], err


def test_a_row_at_an_unplanned_index_or_a_rows_file_is_refused_before_any_work(tmp_path, capsys):
    out = _study_dir(tmp_path)
    write_row(out / "rows" / "bound" / "1000.json", {"chain": "bound", "index": 1000})
    code, err = _study_cli(out, capsys)
    assert code == 2 and len(err) == 1 and "1000.json: a row at an index chain bound does not plan" in err[0], err
    (tmp_path / "b").mkdir()
    other = _study_dir(tmp_path / "b")
    (other / "rows").write_text("not a folder")
    code, err = _study_cli(other, capsys)
    assert code == 2 and len(err) == 1 and "rows is a file" in err[0], err


def test_a_speed_beyond_walking_in_a_config_is_refused_before_any_work(tmp_path, capsys):
    config = {**QUICK_CONFIG, "speeds": "5.0"}
    code, err = _study_cli(tmp_path / "s", capsys, config=config)
    assert code == 2 and len(err) == 1 and "speed must be at most 2.88 m/s" in err[0], err
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("content", [b"[1, 2]", b"null", b'{"a": 1}', b"{bad"])
def test_a_corrupt_timing_file_is_one_line_naming_it(tmp_path, content):
    from armswing_mj.study.storage import read_timing

    (tmp_path / "timing.json").write_bytes(content)
    if content == b"[1, 2]" or content == b"null" or content == b'{"a": 1}':
        with pytest.raises(ValueError, match=r"timing.json: expected a JSON list of run records"):
            read_timing(tmp_path)
    else:
        with pytest.raises(ValueError, match=r"timing.json: not a timing file"):
            read_timing(tmp_path)


def test_a_huge_timing_file_is_refused_not_read(tmp_path):
    """A crafted folder's timing.json of 8 GB (sparse: no disk used) is read to at most MAX_RECORD_BYTES
    and refused in one line naming it, not read until memory runs out."""
    from armswing_mj.study.storage import read_timing

    with open(tmp_path / "timing.json", "wb") as f:
        f.truncate(8 * 2**30)
    with pytest.raises(ValueError, match=r"timing.json: larger than 1048576 bytes: expected a timing file"):
        read_timing(tmp_path)


@pytest.mark.parametrize(
    "key,value,message",
    [
        ("solver", [1, 2], "meta.solver must be a JSON dict"),
        ("variables", "x", "meta.variables must be a JSON list"),
        ("variables", [1.0, None], "meta.variables must be a list of finite numbers"),
        ("free_stiffness", "yes", "meta.free_stiffness must be a JSON bool"),
        ("package_version", 1, "meta.package_version must be a JSON str"),
    ],
)
def test_a_meta_value_of_the_wrong_type_is_one_line_naming_the_key(tmp_path, capsys, key, value, message):
    gait = load_gait(GAIT)
    path = tmp_path / "g.npz"  # crafted by hand: the writer validates what it writes
    arrays = {
        name: getattr(gait, name) for name in ("t", "phase", "qpos", "qvel", "qacc", "tau", "grf", "zmp", "impulse")
    }
    np.savez(path, meta=np.array(json.dumps({**gait.meta.to_json(), key: value})), **arrays)
    assert main(["replay", str(path), "--steps", "1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "g.npz" in err[0], err
