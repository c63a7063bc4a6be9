"""The ``armswing`` command line: optimize gaits, replay them in MuJoCo, render them, run the demo."""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile

import numpy as np

from armswing_mj.robot.arms import ARM_MODES, ArmConfig
from armswing_mj.robot.params import PROBLEMS, check_speed


def _writable(path: str | os.PathLike, *, suffix: str | None = None, folder: bool = False) -> pathlib.Path:
    """``path`` if it can be written (a file of ``suffix``, or a folder), checked before any work;
    else CliError naming it."""
    path = pathlib.Path(path)
    if folder:
        if path.exists() and not path.is_dir():
            raise CliError(f"{path}: expected a folder, got an existing file")
    else:
        if path.is_dir():
            raise CliError(f"{path}: expected a file name, got an existing folder")
        if suffix and path.suffix != suffix:
            raise CliError(f"{path}: expected a {suffix} file name, got suffix {path.suffix or 'none'!r}")
    where = path if folder else path.parent
    try:  # a real probe (permission bits say nothing to root): the folder made, a file created in it
        where.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=where):
            pass
    except OSError as exc:
        raise CliError(f"{path}: cannot write there ({exc.strerror or exc})", 1) from None
    return path


class CliError(Exception):
    """Bad input or a job that could not be done: one line, exit code ``code``."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


def _speed(text: str) -> float:
    try:
        return check_speed(float(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _arms(args: argparse.Namespace) -> ArmConfig:
    """The one parse of the command line's arms (``--mode``, ``--stiffness``: N m/rad or "free")."""
    try:
        return ArmConfig.parse(args.mode, args.stiffness)
    except ValueError as exc:
        raise CliError(f"--mode {args.mode} --stiffness {args.stiffness}: {exc}") from None


class _Progress:
    """Progress of a multi-start solve on stderr: a line when a start or stage begins, every
    ``every`` iterations, and when it ends (label, iteration, C, violation, elapsed time)."""

    def __init__(self, every: int = 25):
        self.every, self.label = every, None

    def __call__(self, row) -> None:
        first = row.label != self.label
        self.label = row.label
        if first or row.iteration % self.every == 0:
            print(f"  {row.label:34s} iter {row.iteration:4d}  C {row.criterion:10.2f} N^2 m s  "
                  f"violation {row.violation:.1e}  {row.seconds:6.1f} s", file=sys.stderr, flush=True)


def _print_solution(problem, result) -> None:
    from armswing_mj.optim.passive_arms import arm_swing

    m = result.evaluation.motion
    print(f"status {result.status.value}: {result.message} (best of {len(result.starts) or 1} starts: {result.label})")
    print(f"  C = {result.criterion:.2f} N^2 m s   d = {m.step_length:.4f} m   T = {m.step_time:.4f} s   "
          f"Tds/T = {m.ds_time / m.step_time:.4f}")
    if problem.biped.arm_dofs.size:
        amplitude, phase = arm_swing(problem.biped.arm_coordinates(m.qpos))
        print(f"  arms: k = {m.stiffness:.3f} N m/rad, max amplitude {amplitude:.2f} deg, {phase}")
    for s in result.starts:
        print(f"  start {s['label']:34s} {s['status']:14s} C {s['criterion']:10.2f}  violation "
              f"{s['max_violation']:.1e}  {s['iterations']:4d} it  {s['seconds']:6.1f} s")
    print(f"  max violation {result.max_violation:.2e}   iterations {result.iterations}   "
          f"evaluations {result.evaluations}   {result.seconds:.1f} s of solves")


def cmd_optimize(args: argparse.Namespace) -> int:
    from armswing_mj.optim.export import gait_from_result
    from armswing_mj.optim.pipeline import optimize
    from armswing_mj.robot.gaitfile import gait_file_name, load_gait, write_gait

    arms = _arms(args)
    out = _writable(args.out or gait_file_name(arms, args.speed), suffix=".npz")
    warm = [load_gait(path) for path in args.warm_start or ()]
    print(f"optimizing {arms} at V = {args.speed} m/s ({args.problem} problem): "
          f"{args.starts} guess starts{f' + {len(warm)} warm' if warm else ''}, {args.method}, "
          f"{args.workers} worker{'s' if args.workers > 1 else ''}", file=sys.stderr)
    problem, result = optimize(arms, args.speed, warm=warm, problem=args.problem,
                               starts=args.starts, seed=args.seed, workers=args.workers, method=args.method,
                               progress=None if args.quiet else _Progress(), max_iterations=args.max_iterations)
    _print_solution(problem, result)
    if not result.converged:
        worst = max(result.violations, key=result.violations.get)
        raise CliError(f"no converged {args.mode} gait at V = {args.speed} m/s: {result.status.value} "
                       f"(worst constraint group {worst}, violation {result.max_violation:.2e}); no gait file written", 1)
    write_gait(out, gait_from_result(problem, result))
    print(f"wrote {out}")
    return 0


def cmd_scan_stiffness(args: argparse.Namespace) -> int:
    """Scan of the shoulder stiffness at one speed (paper Fig. 12): a one-chain study."""
    import time

    from armswing_mj.robot.physics import Physics
    from armswing_mj.study.config import parse_range
    from armswing_mj.study.execute import run_study
    from armswing_mj.study.progress import print_progress
    from armswing_mj.study.report import peak_lines
    from armswing_mj.walk.plots import plot_stiffness_scan

    ks = parse_range(args.k)
    if np.any(ks < 0):
        raise CliError(f"--k values must be >= 0 N m/rad, got {args.k!r}")
    out = _writable(args.out, folder=True)
    start = time.perf_counter()
    print(f"scanning {len(ks)} stiffness values for {args.mode} arms at V = {args.speed} m/s into {out}/",
          file=sys.stderr)
    config = {"replay_steps": args.replay_steps, "chains": [
        {"name": f"{args.mode}_k_scan", "mode": args.mode, "speeds": str(args.speed), "stiffness": args.k}]}
    rows = run_study(config, out, workers=1, progress=print_progress, restart=args.restart)
    for r in rows:
        print(f"  k = {r['stiffness']:7.2f}  {r['status']:14s} C = {r['criterion']:9.2f}  amplitude "
              f"{r['arm_amplitude']:6.2f} deg  {r['arm_phase']:9s} T = {r['step_time']:.3f} s  start {r['start']}")
    print(f"wrote {out / 'results.csv'}")
    print(f"wrote {plot_stiffness_scan(out / 'scan.png', rows, period=Physics.of(args.mode).arm.period)}")
    for line in peak_lines(rows):
        print(f"  {line}")
    ok = sum(r["status"] == "converged" for r in rows)
    print(f"{ok}/{len(rows)} converged in {time.perf_counter() - start:.0f} s")
    return 0


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return n


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _steps(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"steps must be a positive integer, got {text!r}")
    return n


def run_replay(gait_path, *, steps: int, video=None, report=None, plot=None, still=None, ghost: bool = True,
               gain_scale: float = 1.0) -> dict:
    """Replay a gait file, print the validation table, write the requested outputs; returns the report."""
    from armswing_mj.robot.gaitfile import load_gait
    from armswing_mj.walk.replay import replay, write_outputs
    from armswing_mj.walk.report import format_report

    for path, suffix in ((video, ".mp4"), (report, ".json"), (plot, ".png"), (still, ".png")):
        if path:
            _writable(path, suffix=suffix)
    gait = load_gait(gait_path)
    run, result = replay(gait, steps, gain_scale=gain_scale)
    result["gait"]["file"] = str(gait_path)
    print(format_report(result))
    print(f"simulated {run.time[-1]:.2f} s in {result['wall_seconds']:.2f} s wall")
    for path in write_outputs(gait, run, result, report_path=report, plot=plot, video=video, still=still, ghost=ghost):
        print(f"wrote {path}")
    return result


def cmd_replay(args: argparse.Namespace) -> int:
    result = run_replay(args.file, steps=args.steps, video=args.video, report=args.report, plot=args.plot,
                        still=args.still, ghost=not args.no_ghost, gain_scale=args.gain_scale)
    if not result["passed"]:
        failed = [f"consistency {k}" for k, c in result["consistency"]["checks"].items() if not c["pass"]]
        failed += [k for k, c in result["checks"].items() if not c["pass"]]
        raise CliError(f"replay of {args.file} failed checks: {', '.join(failed)}", 1)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The README's main job: optimise the 1 m/s active gait, replay it, write report, plot, video."""
    from armswing_mj.optim.export import gait_from_result
    from armswing_mj.optim.pipeline import optimize
    from armswing_mj.robot.gaitfile import gait_file_name, write_gait

    out = _writable(args.out, folder=True)
    print(f"demo: optimizing the active-arm gait at {args.speed} m/s, margins problem (its replay needs "
          "them), about 20 s", file=sys.stderr)
    problem, result = optimize("active", args.speed, workers=os.cpu_count() or 1, problem="margins",
                               progress=None if args.quiet else _Progress())
    _print_solution(problem, result)
    if not result.converged:
        raise CliError(f"demo: no converged active gait at {args.speed} m/s ({result.status.value}); nothing written", 1)
    gait_path = write_gait(out / gait_file_name(ArmConfig("active"), args.speed), gait_from_result(problem, result))
    stem = gait_path.with_suffix("")
    print(f"wrote {gait_path}")
    report = run_replay(gait_path, steps=args.steps, video=f"{stem}.mp4", report=f"{stem}_replay.json",
                        plot=f"{stem}_replay.png", still=f"{stem}_still.png")
    print(f"demo outputs in {out}/: gait, replay report, plot, still and video "
          f"({'all replay checks pass' if report['passed'] else 'some replay checks FAIL'})")
    return 0 if report["passed"] else 1


def cmd_study(args: argparse.Namespace) -> int:
    """The paper's study: chains of warm-started solves, replayed, resumable, with a report."""
    import time

    from armswing_mj.study.config import load_config
    from armswing_mj.study.execute import run_study
    from armswing_mj.study.progress import print_progress
    from armswing_mj.study.report import write_report

    config = load_config(args.config, quick=args.quick)
    out = _writable(args.out, folder=True)
    start = time.perf_counter()
    print(f"study into {out}/ with the {args.executor} executor, {args.workers} workers "
          f"({'config ' + args.config if args.config else 'quick' if args.quick else 'default'} configuration)",
          file=sys.stderr)
    rows = run_study(config, out, executor=args.executor, workers=args.workers, scheduler=args.scheduler,
                     progress=print_progress, restart=args.restart)
    seconds = time.perf_counter() - start
    print(f"wrote {out / 'results.csv'} ({len(rows)} rows)")
    print(f"wrote {write_report(out, rows, wall_seconds=seconds)}")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage dump) and exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    from armswing_mj.optim.pipeline import DEFAULT_STARTS
    from armswing_mj.optim.solver import MAX_ITERATIONS

    parser = _Parser(prog="armswing", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("optimize", help="optimal cyclic gait of one arm mode at one speed")
    p.add_argument("--mode", required=True, choices=ARM_MODES, help="arm mode")
    p.add_argument("--speed", required=True, type=_speed, help="walking speed V, m/s")
    p.add_argument("--stiffness", default="0",
                   help="shoulder spring k, N m/rad (default 0), or 'free' to optimise it in [0, 250]")
    p.add_argument("--out", default=None, help="gait file to write (default MODE_V.npz, MODE_V_kK.npz with a spring)")
    p.add_argument("--warm-start", action="append", default=None,
                   help="gait file of a neighbouring solution to start from (repeatable)")
    p.add_argument("--starts", type=_count, default=DEFAULT_STARTS,
                   help=f"starts from the default guess and its seeded perturbations (default {DEFAULT_STARTS})")
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbed starts (default 0)")
    p.add_argument("--workers", type=_steps, default=os.cpu_count() or 1,
                   help="processes for the starts (default: the number of cores)")
    p.add_argument("--method", choices=("slsqp", "ipopt"), default="slsqp", help="local solver (default slsqp)")
    p.add_argument("--problem", choices=tuple(PROBLEMS), default="paper",
                   help="problem variant: the paper's constraints, or with the replay margins (default paper)")
    p.add_argument("--max-iterations", type=_steps, default=MAX_ITERATIONS,
                   help=f"iteration cap of each solve (default {MAX_ITERATIONS})")
    p.add_argument("--quiet", action="store_true", help="no per-iteration progress")
    p.set_defaults(func=cmd_optimize)

    p = sub.add_parser("scan-stiffness", help="optimal gaits over a range of shoulder stiffness (paper Fig. 12)")
    p.add_argument("--speed", required=True, type=_speed, help="walking speed V, m/s")
    p.add_argument("--k", required=True, help="stiffness values START:STOP:STEP (N m/rad, STOP included) or a list")
    p.add_argument("--mode", choices=("passive", "active"), default="passive", help="arm mode (default passive)")
    p.add_argument("--out", required=True, help="output folder: results.csv, scan.png, gait files; re-running resumes")
    p.add_argument("--replay-steps", type=_steps, default=10, help="replay steps of each gait (default 10)")
    p.add_argument("--restart", action="store_true", help="clear the folder's earlier scan and start afresh")
    p.set_defaults(func=cmd_scan_stiffness)

    p = sub.add_parser("study", help="the paper's study: speed and stiffness sweeps, replayed, with a report")
    p.add_argument("--config", default=None, help="study configuration (JSON; default: the paper's study)")
    p.add_argument("--quick", action="store_true", help="a small study: 3 speeds, bound and active arms")
    p.add_argument("--out", default="study", help="output folder (default study/); re-running resumes it")
    p.add_argument("--executor", choices=("local", "dask"), default="local", help="process pool or dask.distributed")
    p.add_argument("--scheduler", default=None, help="dask scheduler address (default: a LocalCluster)")
    p.add_argument("--workers", type=_steps, default=2, help="parallel workers (default 2)")
    p.add_argument("--restart", action="store_true",
                   help="clear the folder's earlier study (of any configuration) and start afresh")
    p.set_defaults(func=cmd_study)

    p = sub.add_parser("replay", help="replay a gait file in MuJoCo and validate it")
    p.add_argument("file", help="gait file (.npz)")
    p.add_argument("--steps", type=_steps, default=10, help="steps to walk (default 10)")
    p.add_argument("--video", default=None, help="mp4 to render (off-screen, MUJOCO_GL=egl)")
    p.add_argument("--report", default=None, help="validation report to write (JSON)")
    p.add_argument("--plot", default=None, help="torque/angle plot of replay vs reference (PNG)")
    p.add_argument("--still", default=None, help="side-view still (PNG)")
    p.add_argument("--no-ghost", action="store_true", help="do not draw the reference as a ghost")
    p.add_argument("--gain-scale", type=_positive, default=1.0,
                   help="multiply every feedback gain of the walking replay (default 1)")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("demo", help="optimize the 1 m/s active gait, replay it, write report, plot and video")
    p.add_argument("--out", default="out", help="output folder (default out/, ignored by git)")
    p.add_argument("--speed", type=_speed, default=1.0, help="walking speed, m/s (default 1.0)")
    p.add_argument("--steps", type=_steps, default=10, help="replay steps (default 10)")
    p.add_argument("--quiet", action="store_true", help="no per-iteration progress")
    p.set_defaults(func=cmd_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from armswing_mj.study.execute import StudyInterrupted

    try:
        return args.func(args)
    except CliError as exc:
        print(f"armswing: error: {exc}", file=sys.stderr)
        return exc.code
    except ValueError as exc:
        print(f"armswing: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or folder that could not be read or written: one line naming it
        where = exc.filename or ""
        print(f"armswing: error: {where + ': ' if where else ''}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except StudyInterrupted as exc:
        print(f"armswing: {exc}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("armswing: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
