"""The optimiser end to end: a fresh solve, warm starts, honest failure, the CLI."""

import dataclasses
import os
import pathlib
import re
import shlex
import subprocess
import sys

import numpy as np
import pytest

from armswing_mj.cli import build_parser, main
from armswing_mj.optim.evaluation import evaluate, judge
from armswing_mj.optim.export import gait_from_result
from armswing_mj.optim.guess import initial_guess
from armswing_mj.optim.passive_arms import arm_swing
from armswing_mj.optim.pipeline import Multistart, optimize
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.result import Status
from armswing_mj.optim.solver import STATIONARY_TOL, solve
from armswing_mj.optim.starts import warm_start
from armswing_mj.optim.variables import GaitLayout
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.params import problem_limits

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"


def test_layout_sizes_match_table_2():
    assert GaitLayout("active").size == 27
    assert GaitLayout("bound").size == 19


def test_default_guess_satisfies_the_built_in_equalities():
    """Whatever the variables, the step closes: by MuJoCo's read-outs (robot/laws.py), the contacts hold,
    heel_2 lands at d, the state repeats after the leg swap, and the impact and eq. 1 are solved, each to
    its law's tolerance, at the default guess, which violates the inequalities."""
    problem = GaitProblem("active", 1.0)
    ev = evaluate(problem, initial_guess(problem.biped, problem.layout, 1.0))
    laws = judge(problem, ev)
    assert not laws.failed() and set(laws.residuals) >= {"contact_ds", "contact_ss", "landing", "impact", "eq_1"}
    assert laws.violation > 0.1


@pytest.mark.parametrize("name", ["bound_1.0", "active_1.0", "paper/active_1.0"])
def test_committed_gait_is_a_local_optimum(name):
    """Restarted from a committed gait with a fresh quasi-Newton Hessian, SLSQP stops at once without
    a point lower by more than STATIONARY_TOL of C."""
    gait = load_gait(GAITS / f"{name}.npz")
    problem = GaitProblem(gait.mode, gait.meta.speed, limits=problem_limits(gait.meta.problem))
    result = solve(problem, np.array(gait.meta.variables), method="slsqp", stationary_tol=None)
    assert result.status is Status.CONVERGED
    assert result.iterations <= 10
    assert result.criterion >= gait.meta.criterion * (1 - STATIONARY_TOL)


def test_a_restart_finds_nothing_much_lower_than_the_paper_bound_gait():
    """gaits/paper/bound_1.0 lies in a flat valley: SLSQP restarted from it with a fresh Hessian first
    steps far off (C above 750) and does not settle within its 1000 iterations, so the confirmation
    keeps the point as the multi-start left it; none of the restart's feasible iterates is lower by
    more than 1e-4 of C."""
    gait = load_gait(GAITS / "paper" / "bound_1.0.npz")
    problem = GaitProblem("bound", 1.0, limits=problem_limits("paper"))
    result = solve(problem, np.array(gait.meta.variables), method="slsqp", stationary_tol=None)
    assert result.trace[0].criterion > 750.0
    feasible = [row.criterion for row in result.trace if row.violation <= 1e-6]
    assert feasible and min(feasible) >= gait.meta.criterion * (1 - 1e-4)


@pytest.mark.slow
def test_a_converged_solve_is_stationary_under_a_fresh_hessian():
    """SLSQP's quasi-Newton model can stall and report success short of the optimum (bound arms,
    0.7 m/s, from the default guess): the solve restarts it while a restart gains more than
    STATIONARY_TOL and the iteration budget lasts, so its result is never above the unchecked one;
    a multi-start confirms its winner the same way and records the confirmed C."""
    problem = GaitProblem("bound", 0.7)
    x0 = initial_guess(problem.biped, problem.layout, 0.7)
    unchecked = solve(problem, x0, method="slsqp", stationary_tol=None)
    checked = solve(problem, x0, method="slsqp")
    assert unchecked.converged and checked.converged
    assert checked.criterion <= unchecked.criterion
    assert checked.iterations > unchecked.iterations and checked.label == unchecked.label == ""
    problem, best = optimize(Multistart(arms="bound", speed=0.7, method="slsqp", starts=2))
    assert best.converged and best.criterion == min(s["criterion"] for s in best.starts if s["status"] == "converged")


@pytest.mark.parametrize("name", ["bound_1.0", "paper/bound_1.0", "paper/active_1.0"])
def test_ipopt_from_a_committed_optimum_ends_no_higher_with_appendix_a_r2x(name):
    """IPOPT (exact Hessian, the DS split free) started warm at a committed SLSQP optimum converges on
    the KKT conditions, and the MuJoCo verdict (Appendix A's r2x) confirms a point no higher than it by more
    than 1e-6 of C (paper/bound_1.0 lies in a flat valley SLSQP does not settle in: see the test above);
    the free r2x ends on Appendix A's choice (within 0.01 N: the interior point stops 1e-9 inside the
    active cones), so the free split is a change of the path, not of the problem."""
    gait = load_gait(GAITS / f"{name}.npz")
    problem = GaitProblem(gait.mode, gait.meta.speed, limits=problem_limits(gait.meta.problem))
    result = solve(problem, np.array(gait.meta.variables), method="ipopt", warm=True)
    assert result.status is Status.CONVERGED, result.message
    assert result.criterion <= gait.meta.criterion * (1 + 1e-6)
    assert result.split_gap is not None and result.split_gap < 1e-2
    assert result.summary()["split_gap"] == result.split_gap


def test_an_ipopt_optimum_the_verdict_refuses_is_polished_by_slsqp():
    """Active arms at 2 m/s from the committed 1.9 m/s optimum (docs/paper_speeds/, ``limited_arms``, the problem
    it was measured on): IPOPT's free split
    keeps the torque limits with an r2x off Appendix A's, so the MuJoCo verdict (Appendix A's r2x) refuses
    its optimum; SLSQP on the problem itself, from there, converges, at SLSQP's own optimum from the same
    start (to 1e-6 of C), and the result says both."""
    gait = load_gait(GAITS.parent / "docs" / "paper_speeds" / "gaits" / "active_1.9_k0.npz")
    problem = GaitProblem("active", 2.0, limits=problem_limits("limited_arms"))
    x0 = warm_start(gait, problem)
    result = solve(problem, x0, warm=True)
    slsqp = solve(problem, x0, method="slsqp")
    assert result.status is Status.CONVERGED and slsqp.status is Status.CONVERGED
    assert "SLSQP polish" in result.message and result.split_gap > 1e-2
    assert result.criterion == pytest.approx(slsqp.criterion, rel=1e-6)
    assert result.trace[-1].iteration == result.iterations > result.trace[0].iteration


def test_warm_start_from_a_neighbouring_speed():
    gait = load_gait(GAITS / "bound_1.0.npz")
    problem = GaitProblem("bound", 1.1, limits=problem_limits("margins"))  # the committed gaits' variant
    result = solve(problem, warm_start(gait, problem), warm=True)
    assert result.status is Status.CONVERGED
    c_10, c_12 = gait.meta.criterion, load_gait(GAITS / "bound_1.2.npz").meta.criterion
    assert c_10 < result.criterion < c_12  # C grows with speed
    passive = warm_start(gait, GaitProblem("passive", 1.1))  # a bound optimum starts passive arms at rest
    assert np.all(passive[GaitLayout("passive").slice("arm_0")] == 0.0)
    broken = dataclasses.replace(gait, meta=gait.meta.replace(variable_names=gait.meta.variable_names[:-1]))
    with pytest.raises(ValueError, match="lacks ds_ratio"):
        warm_start(broken, GaitProblem("bound", 1.0))


def test_unconverged_result_is_never_saved_as_optimal():
    problem, result = optimize(Multistart(arms="bound", speed=1.0, starts=1, solver_options={"max_iterations": 3}))
    assert result.status is not Status.CONVERGED
    assert result.iterations <= 4 * 3  # the direct solve, then three continuation stages, 3 iterations each
    with pytest.raises(ValueError, match="only a converged optimum is saved"):
        gait_from_result(problem, result)


def test_unconverged_solve_exits_nonzero_and_writes_nothing(tmp_path, capsys):
    """A solve stopped at 2 iterations is reported with its status and no gait file."""
    command = shlex.split("optimize --mode bound --speed 1.0 --starts 1 --max-iterations 2 --workers 1 --quiet --out")
    assert main([*command, str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("armswing: error: no converged bound arms gait at V = 1.0 m/s")
    assert "no gait file written" in err[-1]
    assert list(tmp_path.iterdir()) == []


def test_a_speed_beyond_walking_is_refused_before_any_solve(tmp_path, capsys):
    """--speed 4 (Froude number above 1) is one line, exit 2, no solve: nothing like C = 1e66 printed."""
    with pytest.raises(SystemExit) as exc:
        main(["optimize", "--mode", "bound", "--speed", "4.0", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert exc.value.code == 2 and not captured.out
    assert captured.err.count("\n") == 1 and "speed must be at most 2.88 m/s" in captured.err


@pytest.mark.parametrize("command", ["optimize", "demo"])
def test_an_existing_gait_file_is_not_replaced_without_force(command, tmp_path, capsys):
    """A solve that would write over a gait file (another problem's optimum has the same name: the demo's
    margins gait and the plain optimize's paper one) is refused before any work, in one line naming what
    the file holds; nothing is written."""
    import shutil

    target = tmp_path / ("bound_1.0.npz" if command == "optimize" else "bound_1.0_margins.npz")
    shutil.copy(GAITS / "bound_1.0.npz", target)
    before = target.read_bytes()
    argv = [command, "--mode", "bound", "--speed", "1.0", "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(argv))
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1
    assert f"{target} exists (the margins problem's bound arms gait, C " in err[0] and "--force" in err[0]
    assert target.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == [target.name]
    assert build_parser().parse_args([*argv, "--force"]).force


@pytest.mark.parametrize(
    "argv, message",
    [
        (["optimize", "--mode", "bound", "--speed", "nan"], "speed must be a finite number > 0"),
        (["optimize", "--mode", "bound", "--speed", "-1"], "speed must be a finite number > 0"),
        (["optimize", "--mode", "wings", "--speed", "1"], "invalid choice: 'wings'"),
        (
            ["optimize", "--mode", "active", "--speed", "1", "--stiffness", "-3"],
            "stiffness must be a finite number >= 0",
        ),
        (["optimize", "--mode", "active", "--speed", "1", "--warm-start", "/no/such.npz"], "gait file not found"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    with pytest.raises(SystemExit) as exc_info:
        code = main(argv)
        raise SystemExit(code)
    assert exc_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 1 and message in err[-1]


@pytest.mark.slow
def test_free_stiffness_is_never_above_its_fixed_counterpart():
    """Nesting: the free-k problem contains the k = 0 problem, and is started from its optimum (at 1 m/s;
    tests/test_study.py holds the law over every speed of the committed study)."""
    speed = 1.0
    _, fixed = optimize(Multistart(arms="active", speed=speed, starts=1))
    free_problem, free = optimize(Multistart(arms=ArmConfig("active", free=True), speed=speed, starts=1))
    assert fixed.converged and free.converged
    assert free.criterion <= fixed.criterion * (1 + 1e-9)
    assert any(s["label"].startswith("fixed-k optimum") for s in free.starts)
    # a chain's next point: warm from the free optimum alone (its nesting was done)
    _, warm = optimize(
        Multistart(
            arms=ArmConfig("active", free=True), speed=1.1, starts=0, warm=[gait_from_result(free_problem, free)]
        )
    )
    assert warm.converged and not any(s["label"].startswith("fixed-k optimum") for s in warm.starts)


#: The command of a small multi-start (bound arms, 1 m/s, two starts, one worker), its --out to follow.
BOUND_TWO_STARTS = shlex.split("optimize --mode bound --speed 1.0 --starts 2 --workers 1 --quiet --out")


@pytest.mark.slow
def test_the_same_command_gives_the_same_optimum_with_1_and_2_blas_threads(tmp_path):
    variables = []
    for threads in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=threads, OMP_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
        out = tmp_path / threads
        subprocess.run(
            [sys.executable, "-m", "armswing_mj.cli", *BOUND_TWO_STARTS, str(out)],
            env=env,
            check=True,
            capture_output=True,
        )
        variables.append(np.array(load_gait(out / "bound_1.0.npz").meta.variables))
    assert np.abs(variables[0] - variables[1]).max() <= 1e-9


@pytest.mark.slow
def test_multistart_record_is_in_the_gait_file(tmp_path):
    out = tmp_path / "bound_1.0.npz"
    assert main([*BOUND_TWO_STARTS, str(tmp_path)]) == 0
    solver = load_gait(out).meta.solver
    assert solver["derivatives"].startswith("exact")
    assert [s["label"] for s in solver["starts"]] == ["guess", "sobol 1"]
    assert solver["spread"]["starts"] == 2 and solver["spread"]["best"] == min(
        s["criterion"] for s in solver["starts"] if s["status"] == "converged"
    )


@pytest.mark.slow
def test_a_branch_solve_starts_and_ends_on_its_arm_branch():
    """1 m/s, margins: asked for the opposite-phase branch, the optimiser starts only from seeds on
    it and returns its optimum (C 1190.5, below the in-phase local optimum 1199.6). IPOPT takes both
    opposite seeds to the in-phase optimum; the second round re-seeds that on the opposite branch."""
    problem, result = optimize(Multistart(arms="active", speed=1.0, problem="margins", starts=2, branch="opposite"))
    labels = [s["label"] for s in result.starts]
    assert labels[:2] == ["guess, arms opposite", "sobol 1, arms opposite"]
    assert len(labels) == 3 and labels[2].startswith("best start") and labels[2].endswith("arms opposite")
    assert result.converged and arm_swing(result.evaluation.motion.qpos[:, problem.biped.arm_dofs])[1] == "opposite"
    assert result.criterion == pytest.approx(1190.49, abs=0.01)


def test_a_seed_is_one_start_as_it_is_and_a_fixed_k_seed_is_nested_without_a_solve(monkeypatch):
    """A neighbour is a start as it is and re-seeded on the other arm branch; a seed (another chain's
    optimum) only as it is. A free k given the optimum of its own fixed-k problem (same k, speed, arms)
    nests it as it is: no fixed-k multi-start is solved again."""
    from armswing_mj.optim import pipeline, starts

    root = pathlib.Path(__file__).resolve().parents[1]
    gait = load_gait(root / "docs" / "study" / "gaits" / "active_1.0.npz")
    problem = GaitProblem("active", 1.0)
    assert [s.label for s in starts.warm_starts(problem, gait)] == [
        "warm 1 m/s, k 0",
        "warm 1 m/s, k 0, arms in phase",
    ]
    assert [s.label for s in starts.warm_starts(problem, gait, label="seed", reseed=False)] == ["seed"]
    assert [s.label for s in starts.warm_starts(problem, gait, label="seed", branch="in phase", reseed=False)] == [
        "seed, arms in phase"
    ]
    solved = []

    def record(spec, starts, workers, progress, options):
        solved.extend(starts)
        raise StopIteration

    monkeypatch.setattr(pipeline, "_run", record)
    with pytest.raises(StopIteration):
        optimize(Multistart(arms=ArmConfig("active", 0.0, True), speed=1.0, starts=0, seeds=[gait]))
    assert [s.label for s in solved] == ["seed 1 m/s, k 0", "fixed-k optimum (k = 0)"]
    assert np.allclose(solved[1].x0, solved[0].x0)


@pytest.mark.slow
def test_a_limit_set_on_the_command_line_is_solved_recorded_and_judged(tmp_path):
    """--limit KEY=VALUE: the solve's limits (mu 0.5; a clearance of its own makes the problem custom), the
    gait file records every limit and the problem's name, and MuJoCo's judges read the gait's own limits:
    the audit's laws and the replay's friction threshold (the gait's mu)."""
    from armswing_mj.walk.audit import audit
    from armswing_mj.walk.replay import replay
    from armswing_mj.walk.report import Report

    argv = ["optimize", "--mode", "bound", "--speed", "1.0", "--starts", "1", "--quiet"]
    assert main([*argv, "--limit", "mu=0.5", "--out", str(tmp_path / "mu")]) == 0
    assert main([*argv, "--limit", "clearance=0.01", "--limit", "ankle=-1.0:1.0", "--out", str(tmp_path / "c")]) == 0
    (mu_file,), (custom_file,) = (tmp_path / "mu").glob("*.npz"), (tmp_path / "c").glob("*.npz")
    assert re.fullmatch(r"bound_1\.0_paper-[0-9a-f]{8}\.npz", mu_file.name)  # another problem, another name
    assert re.fullmatch(r"bound_1\.0_custom-[0-9a-f]{8}\.npz", custom_file.name)
    mu, custom = load_gait(mu_file), load_gait(custom_file)
    assert (mu.meta.mu, mu.meta.limits["mu"], mu.meta.problem, mu.limits.mu) == (0.5, 0.5, "paper", 0.5)
    assert custom.meta.problem == "custom" and custom.meta.limits["clearance"] == 0.01
    assert (custom.limits.clearance, custom.limits.ankle.lower, custom.limits.ankle.upper) == (0.01, -1.0, 1.0)
    assert custom.limits.zmp_margin == 0.0 and custom.limits.mu == 0.7  # the paper's problem beneath
    for gait in (mu, custom):
        assert audit(gait).passed, audit(gait).failed()
    run, data = replay(mu, 2)
    friction = Report(data, run).checks["friction_ratio"]
    assert friction["threshold"] == 0.5


@pytest.mark.slow
def test_the_samples_are_a_named_option_in_the_file_s_name_and_meta(tmp_path):
    """--samples N_DS,N_SS: the solve's samples per phase, recorded in meta.samples and in the file's name
    (a file of the default samples keeps the plain name); its step holds N_DS + N_SS samples."""
    argv = ["optimize", "--mode", "bound", "--speed", "1.0", "--starts", "1", "--quiet", "--samples", "7,21"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    (path,) = tmp_path.glob("*.npz")
    assert path.name == "bound_1.0_s7-21.npz"
    gait = load_gait(path)
    assert tuple(gait.meta.samples) == (7, 21) and gait.t.size == 28 and gait.meta.solver["status"] == "converged"
