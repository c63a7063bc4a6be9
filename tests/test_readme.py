"""The README's promises, run: its example script and recipes, its findings box, and the face of the ``armswing`` command."""

import os
import pathlib
import re
import subprocess
import sys

import pytest
from conftest import load_script

import armswing_mj
from armswing_mj.cli import EXAMPLES, build_parser, main
from armswing_mj.cli.parser import ALIASES
from armswing_mj.study.storage import read_table

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
#: The README and the documentation site's pages: every command and example a user is shown.
DOCUMENTS = "\n".join([README, *(p.read_text() for p in sorted((ROOT / "docs").glob("*.md")))])
EXAMPLE = ROOT / "examples" / "python_api.py"


def _run_script(path: pathlib.Path, cwd: pathlib.Path) -> subprocess.CompletedProcess:
    """A script run as a user runs it: a fresh interpreter, in ``cwd``, holding the committed gaits."""
    (cwd / "gaits").symlink_to(ROOT / "gaits")
    return subprocess.run(
        [sys.executable, str(path)],
        check=False,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        env=dict(os.environ),
    )


@pytest.mark.slow
def test_the_python_example_runs_as_a_script(tmp_path):
    """examples/python_api.py, run as ``python examples/python_api.py`` (its workers are processes: the
    script needs its ``__main__`` guard, which ``exec`` never showed)."""
    done = _run_script(EXAMPLE, tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "converged" in done.stdout and "nq = 11, nu = 6" in done.stdout
    assert (tmp_path / "out" / "bound_1.0.npz").is_file() and (tmp_path / "out" / "active_1.0.mp4").is_file()


@pytest.mark.slow
def test_the_limit_and_env_examples_run_as_scripts(tmp_path):
    """examples/vary_a_limit.py (a limit varied, each optimum judged by MuJoCo against its own mu) and
    examples/walk_the_env.py (the residual id under its reference controller, from the packaged gait: the
    folder's gaits/ is gone, then 2 envs vectorised), run as a user runs them."""
    limit = _run_script(ROOT / "examples" / "vary_a_limit.py", tmp_path)
    assert limit.returncode == 0, limit.stderr[-2000:]
    lines = [line for line in limit.stdout.splitlines() if line.startswith("mu = ")]
    assert [line.split(" ")[2] for line in lines] == ["0.7", "0.4"]
    assert all(f"against {line.split(' ')[2]};" in line for line in lines)  # the replay reads the gait's mu
    assert sorted(p.name for p in (tmp_path / "out").glob("*.npz")) == ["bound_1.0_mu0.4.npz", "bound_1.0_mu0.7.npz"]
    (tmp_path / "gaits").unlink()
    walk = _run_script(ROOT / "examples" / "walk_the_env.py", tmp_path)
    assert walk.returncode == 0, walk.stderr[-2000:]
    lines = walk.stdout.splitlines()
    assert "zero residual: return" in lines[0] and "over 1000 steps" in lines[0]  # walks the whole episode
    assert sum("2 envs of the zero residual" in line for line in lines) == 2


def test_the_getting_started_page_shows_the_example_as_it_is():
    page = (ROOT / "docs" / "getting-started.md").read_text().split("## Python API", 1)[1]
    assert re.search(r"```python\n(.*?)```", page, re.DOTALL).group(1) == EXAMPLE.read_text()


def test_the_readme_env_recipe_runs_as_a_script(tmp_path):
    block = re.search(r"\*\*Walk the env\.\*\*.*?```python\n(.*?)```", README, re.DOTALL).group(1)
    (tmp_path / "recipe.py").write_text(block)
    done = _run_script(tmp_path / "recipe.py", tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_readme_is_a_front_door_whose_findings_are_the_study_reports():
    """At most 150 lines; its findings box is the default study report's findings table (claim and verdict,
    row for row), and each C it quotes is a 1 m/s row of that study's table."""
    assert len(README.splitlines()) <= 150
    report = (ROOT / "docs" / "study" / "report.md").read_text().split("## Findings of the paper", 1)[1]
    computed = [
        (cells[0], cells[2])
        for line in report.split("\n## ", 1)[0].splitlines()
        if line.startswith("| ") and not line.startswith("| finding")
        for cells in [[c.strip() for c in line.strip().strip("|").split("|")]]
    ]
    box = README.split("## The findings", 1)[1].split("\n## ", 1)[0]
    quoted = [
        tuple(c.strip() for c in line.strip().strip("|").split("|"))
        for line in box.splitlines()
        if line.startswith("| ") and not line.startswith("| the paper's")
    ]
    assert quoted == computed and len(computed) >= 8
    rows = read_table(ROOT / "docs" / "study" / "results.csv")
    at_1 = {f"{r['criterion']:.1f}" for r in rows if abs(r["speed"] - 1.0) < 1e-9 and r["problem"] == "paper"}
    sentence = box.split("At 1 m/s", 1)[1].split("\n\n", 1)[0]
    cs = re.findall(r"\b\d+\.\d\b", sentence)
    assert cs and set(cs) <= at_1


def test_the_package_face_is_light_and_complete():
    """``import armswing_mj`` loads neither CasADi nor gymnasium; the API's names are there on first use."""
    code = (
        "import sys, armswing_mj; print('casadi' in sys.modules, 'gymnasium' in sys.modules); "
        "armswing_mj.optimize; print('casadi' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False", "True"]
    assert set(armswing_mj.__all__) >= {"load_gait", "optimize", "replay", "render_video", "make_env"}
    with pytest.raises(AttributeError, match="no attribute 'optimise'"):
        armswing_mj.optimise  # noqa: B018


def test_version_and_every_command_help_has_a_description_and_an_example(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"armswing {armswing_mj.__version__}"
    choices = build_parser()._subparsers._group_actions[0].choices
    aliases = {alias: name for name, spellings in ALIASES.items() for alias in spellings}
    assert set(choices) == set(EXAMPLES) | set(aliases)
    assert all(choices[alias] is choices[name] for alias, name in aliases.items())  # the same command
    with pytest.raises(SystemExit) as refused:  # parsed as optimize: its speed check
        main(["optimise", "--mode", "bound", "--speed", "9"])
    assert refused.value.code == 2 and "speed must be at most 2.88 m/s" in capsys.readouterr().err
    for name in EXAMPLES:
        with pytest.raises(SystemExit):
            main([name, "--help"])
        text = capsys.readouterr().out
        description = text.split("\n\n")[1]
        assert len(description.split()) >= 5, (name, description)
        assert f"example:\n  armswing {name}" in text, name
        assert "``" not in text  # no raw reST
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "``" not in capsys.readouterr().out


@pytest.mark.parametrize("flag", ["-q", "-v"])
def test_quiet_and_verbose_on_every_command(flag, capsys):
    """-q and -v are taken before and after every command (a help run parses them)."""
    for name in EXAMPLES:
        for argv in ([flag, name, "--help"], [name, flag, "--help"]):
            with pytest.raises(SystemExit) as exc:
                main(argv)
            assert exc.value.code == 0, argv
    capsys.readouterr()


def test_every_readme_command_parses():
    """Each ``armswing ...`` line of the shell blocks of the README and the documentation pages parses (no
    flag renamed under it)."""
    parser = build_parser()
    lines = [
        line.strip() for block in re.findall(r"```bash\n(.*?)```", DOCUMENTS, re.DOTALL) for line in block.splitlines()
    ]
    commands = [part.strip() for line in lines for part in line.split("&&") if part.strip().startswith("armswing ")]
    assert commands, "the README shows no armswing command"
    for command in commands:
        parser.parse_args(command.split()[1:])


def test_ci_installs_and_tests_as_the_readme_s_two_commands_say():
    """README's two commands (install and demo; the test extra and the suite), each part of them a command of
    .ci/run in their order (the demo there --quiet); the first is lean: the package alone, no extra."""
    blocks = [b.strip() for b in re.findall(r"```bash\n(.*?)```", README, re.DOTALL)]
    install = next(b for b in blocks if "armswing demo" in b)
    test = next(b for b in blocks if "pytest" in b)
    assert "\n" not in install and "\n" not in test
    assert "pip install -e . " in install + " " and "[" not in install  # no extra: torch comes with rl alone
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    parts = [p.strip() for block in (install, test) for p in block.split("&&")][2:]  # after venv and activate
    wanted = [p if p != "armswing demo" else "armswing demo --quiet" for p in parts]
    at = [ci.index(p) for p in wanted]
    assert at == sorted(at), (wanted, at)


def test_install_and_demo_outputs_are_ignored_by_git():
    """What ``pip install -e .`` and ``armswing demo`` write is ignored, and nothing of it is tracked."""
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    written = [
        "armswing_mj.egg-info/PKG-INFO",
        "out/active_1.0.npz",
        "out/active_1.0.mp4",
        "MUJOCO_LOG.TXT",
        "armswing_mj/__pycache__/cli.cpython-311.pyc",
        ".venv/bin/python",
        "build/lib/x.py",
    ]
    ignored = subprocess.run(
        ["git", "check-ignore", *written], check=False, cwd=ROOT, capture_output=True, text=True
    ).stdout
    assert sorted(ignored.split()) == sorted(written)
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    assert not [f for f in tracked if f.startswith(("out/", "build/")) or ".egg-info" in f or "MUJOCO_LOG" in f]


def test_every_committed_table_names_committed_gait_files():
    """Each committed results table's gait files are relative paths that resolve from the repository root
    (docs/spec.md section 6)."""
    import csv

    tracked = (
        subprocess.run(
            ["git", "ls-files", "*results.csv"], cwd=ROOT, capture_output=True, text=True, check=False
        ).stdout.split()
        if (ROOT / ".git").exists()
        else []
    )
    tables = tracked or [str(p.relative_to(ROOT)) for p in ROOT.glob("docs/**/results.csv")]
    assert tables
    for table in tables:
        with open(ROOT / table, newline="") as f:
            files = [r["gait_file"] for r in csv.DictReader(f) if r.get("gait_file")]
        for name in files:
            assert not pathlib.Path(name).is_absolute(), (table, name)
            assert (ROOT / name).is_file(), (table, name)


def _script(name):
    return load_script(f"scripts/{name}.py")


def _probe():
    return _script("probe_reproducibility")


def test_comparing_two_study_tables_names_each_point_s_verdict(tmp_path, capsys):
    """scripts/compare_studies.py: a folder against itself is all ``same``; a second folder's point
    above, below, missing or not converged is named so, with the relative difference of C; a free
    stiffness is the optimum's, not the point's: its rows meet by chain and speed."""
    import csv

    compare = _script("compare_studies")
    fields = [
        "chain",
        "speed",
        "stiffness",
        "free_stiffness",
        "status",
        "criterion",
        "arm_phase",
        "iterations",
        "start",
        "seconds",
        "work_seconds",
    ]

    def write(folder, rows):
        folder.mkdir()
        with open(folder / "results.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fields)
            w.writeheader()
            for chain, c, status, *k in rows:  # k: a free stiffness, the optimum's
                w.writerow(
                    {
                        "chain": chain,
                        "speed": 1.0,
                        "stiffness": k[0] if k else 0.0,
                        "free_stiffness": bool(k),
                        "status": status,
                        "criterion": c,
                        "arm_phase": "opposite",
                        "iterations": 10,
                        "start": "guess",
                        "seconds": 1.0,
                        "work_seconds": 2.0,
                    }
                )

    write(
        tmp_path / "a",
        [
            ("same", 100.0, "converged"),
            ("up", 100.0, "converged"),
            ("down", 100.0, "converged"),
            ("gone", 100.0, "converged"),
            ("lost", 100.0, "converged"),
            ("free", 90.0, "converged", 7.331),
        ],
    )
    write(
        tmp_path / "b",
        [
            ("same", 100.00005, "converged"),
            ("up", 101.0, "converged"),
            ("down", 99.0, "converged"),
            ("lost", 100.0, "infeasible"),
            ("new", 90.0, "converged"),
            ("free", 90.0, "converged", 7.3312),
        ],
    )
    compare.main([str(tmp_path / "a"), str(tmp_path / "b")])
    out = capsys.readouterr().out.splitlines()
    verdicts = {line.split()[0]: line.split("  ")[-2].split()[-1] for line in out[1:-3]}
    assert verdicts == {"up": "HIGHER", "down": "lower", "gone": "first", "lost": "UNCONVERGED", "new": "second"}
    assert "+1.00e-02" in next(line for line in out if line.startswith("up"))
    assert out[-3] == "1 HIGHER; 1 UNCONVERGED; 1 lower; 1 only first; 1 only second; 2 same of 7 points"
    assert out[-2] == "first: 6 points, 60 iterations, 12 s of work (the points' work_seconds)"
    compare.main([str(tmp_path / "a"), str(tmp_path / "a")])
    assert capsys.readouterr().out.splitlines()[-3] == "6 same of 6 points"
    with pytest.raises(SystemExit, match="expected a study folder with results.csv"):
        compare.main([str(tmp_path / "a"), str(tmp_path / "missing")])


def test_the_reproducibility_probe_starts_from_the_committed_starts():
    """scripts/probe_reproducibility.py (docs/reproducibility.md): its points are the default study's cold
    points (C of their committed first default-guess start) and up to 10 of each k scan (the row's C),
    each from a start it can rebuild (the guess, or the committed optimum its row's label names)."""
    from armswing_mj.robot.gaitfile import load_gait

    probe = _probe()
    todo = probe.points("all")
    cold = [p for p in todo if p["start"] == "guess"]
    assert [(p["mode"], p["speed"]) for p in cold] == list(probe.COLD)
    for p in cold:
        starts = load_gait(ROOT / "docs" / "study" / "gaits" / f"{p['mode']}_{p['speed']}.npz").meta.solver["starts"]
        assert p["committed"] == next(s for s in starts if s["label"].startswith("guess"))["criterion"]
    for scan in probe.SCANS:
        mine = [p for p in todo if p.get("chain") == scan]
        assert 1 <= len(mine) <= probe.PER_SCAN and all(p["branch"] in ("opposite", "in phase") for p in mine)
        for p in mine:
            assert p["start"].startswith(probe.REBUILT_STARTS) and p["committed"] > 0


def test_the_reproducibility_table_says_same_only_when_every_column_agrees():
    """Same: every setting converged, C within rtol of the first column's and the same branch."""
    probe = _probe()
    todo = [{"name": n, "committed": 100.0} for n in ("a", "b", "c", "d")]

    def rec(c, branch="opposite", status="converged"):
        return {"criterion": c, "branch": branch, "iterations": 10, "status": status}

    results = {
        "native": {"a": rec(100.0), "b": rec(100.0), "c": rec(100.0), "d": rec(100.0)},
        "avx2": {
            "a": rec(100.0 * (1 + 5e-7)),
            "b": rec(100.0 * (1 + 2e-6)),
            "c": rec(100.0, "in phase"),
            "d": rec(100.0, status="infeasible"),
        },
    }
    lines = probe.table(todo, results, ["native", "avx2"], "slsqp", 1e-6)
    verdicts = [line.split()[-1] for line in lines[2:-1]]
    assert verdicts == ["same", "DIFFERENT", "DIFFERENT", "DIFFERENT"]
    assert lines[-1].startswith("1 of 4 points the same") and lines[-2].endswith("*  DIFFERENT")


@pytest.mark.slow
def test_the_reproducibility_probe_solves_a_cold_point_from_its_committed_start():
    """One point solved in this process as the probe's workers do, with the default method: converged,
    its branch named, C at the 0.7 m/s bound-arm optimum IPOPT reaches on every machine and formulation
    measured (334.495). (SLSQP's optimum there moves with the rounding: 334.5-346.1 over CPUs and CasADi
    releases on the flat graph, 640.9 on the per-sample one, which differs from it by 5e-11.)"""
    probe = _probe()
    point = next(p for p in probe.points("cold") if p["mode"] == "bound")
    record = probe.solve_point(point, "ipopt")
    assert record["status"] == "converged" and record["branch"] == "-" and record["iterations"] > 0
    assert record["criterion"] == pytest.approx(334.495, rel=1e-4)


def test_a_solve_s_record_says_where_the_arms_swing_not_only_their_largest_angle():
    """The arms' line of ``armswing optimize`` (api.describe): the angles' range, each arm's swing (half its
    range) and its centre, read from the gait's shoulder angles, besides the largest |angle| (arms held
    forward at -15 to 4 deg swing 9 deg, though their largest |angle| is 15)."""
    import numpy as np

    from armswing_mj import api

    gait = api.load_gait(ROOT / "gaits" / "passive_1.0.npz")
    shoulders = [gait.meta.joint_names.index(n) for n in ("shoulder_1", "shoulder_2")]
    deg = np.degrees(gait.qpos[:, shoulders])
    (line,) = [line for line in api.describe(gait) if line.strip().startswith("arms:")]
    swing = (deg.max(axis=0) - deg.min(axis=0)).max() / 2
    centre = (deg.max(axis=0) + deg.min(axis=0)).mean() / 2
    assert f"angles {deg.min():.1f} to {deg.max():.1f} deg, swing +-{swing:.1f} deg about {centre:.1f}" in line
    assert f"max |angle| {np.abs(deg).max():.2f} deg" in line and swing < np.abs(deg).max() / 1.5


def test_quiet_keeps_the_results_and_drops_progress_and_log_lines(tmp_path, capsys):
    """-q, as its help says: stderr holds errors only (none here: no banner, no progress), stdout the
    replay's verdict and report, as without it."""
    argv = ["replay", str(ROOT / "gaits" / "bound_1.0.npz"), "--steps", "1", "--out", str(tmp_path)]
    assert main(["-q", *argv]) in (0, 1)
    quiet = capsys.readouterr()
    assert quiet.err == "" and quiet.out.startswith("replay of bound gait at 1.0 m/s: ")
    main(argv)
    loud = capsys.readouterr()
    assert loud.err and loud.out.splitlines()[0] == quiet.out.splitlines()[0]


def test_every_command_s_workers_default_to_the_number_of_cores():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    defaults = {
        name: next(a.default for a in command._actions if a.dest == "workers")
        for name, command in sub.choices.items()
        if any(a.dest == "workers" for a in command._actions)
    }
    assert {"optimize", "study", "push", "validate", "consistency", "check"} <= set(defaults)
    assert set(defaults.values()) == {os.cpu_count() or 1}, defaults
