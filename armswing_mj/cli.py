"""The ``armswing`` command line: optimise gaits, replay and judge them in MuJoCo, scan and study them.

Every command writes into a folder (``--out``, default under ``out/``, which git ignores), its files
named by one scheme: ``MODE_V[_kK].npz`` for a gait, then ``STEM_replay.json``, ``STEM_replay.png``,
``STEM_still.png`` and ``STEM.mp4`` for its replay (STEM the gait file's name without ``.npz``).
Results go to stdout; progress and errors to stderr through :mod:`logging` (``-q``: errors only;
``-v``: every solver iteration).
"""

from __future__ import annotations

import argparse
import logging
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

from armswing_mj.robot.arms import ARM_MODES, ArmConfig
from armswing_mj.robot.params import MAX_WALKING_SPEED, PROBLEMS, check_speed

log = logging.getLogger("armswing")

#: Solver iterations between two progress lines when stderr is not a terminal (no bar).
LINE_EVERY = 25


class CliError(Exception):
    """Bad input or a job that could not be done: one line, exit code ``code``."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


def _writable(path: str | os.PathLike) -> pathlib.Path:
    """The output folder ``path``, made and probed (a file created in it) before any work; else CliError."""
    path = pathlib.Path(path)
    if path.exists() and not path.is_dir():
        raise CliError(f"--out {path}: expected a folder, got an existing file")
    try:  # a real probe (permission bits say nothing to root)
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise CliError(f"--out {path}: cannot write there ({exc.strerror or exc})", 1) from None
    return path


def _speed(text: str) -> float:
    try:
        return check_speed(float(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _integer(minimum: int):
    """An argparse type: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = minimum - 1
        if n < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}")
        return n

    return parse


_count, _positive_int = _integer(0), _integer(1)


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _arms(args: argparse.Namespace) -> ArmConfig:
    """The one parse of the command line's arms (``--mode``, ``--stiffness``: N m/rad or "free")."""
    try:
        return ArmConfig.parse(args.mode, args.stiffness)
    except ValueError as exc:
        raise CliError(f"--mode {args.mode} --stiffness {args.stiffness}: {exc}") from None


def _bars() -> bool:
    """Progress as live bars: stderr is a terminal and INFO is shown (else progress is logged as lines)."""
    return sys.stderr.isatty() and log.isEnabledFor(logging.INFO) and not log.isEnabledFor(logging.DEBUG)


class SolveProgress:
    """Progress of a multi-start solve: one bar (or, off a terminal, a line every :data:`LINE_EVERY`
    iterations) per start and stage, labelled with it, counting its iterations with C and the violation."""

    def __init__(self):
        self.label, self.bar = None, None

    def __call__(self, row) -> None:
        fresh = row.label != self.label
        self.label = row.label
        text = f"C {row.criterion:9.2f} N^2 m s, violation {row.violation:.1e}"
        if _bars():
            from tqdm import tqdm

            if fresh:
                self.close()
                self.bar = tqdm(desc=row.label, unit=" it", file=sys.stderr, leave=False)
            self.bar.update(row.iteration - self.bar.n)
            self.bar.set_postfix_str(text, refresh=False)
        elif fresh or row.iteration % LINE_EVERY == 0 or log.isEnabledFor(logging.DEBUG):
            log.info("  %-34s iteration %4d  %s  %6.1f s", row.label, row.iteration, text, row.seconds)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class StudyBar:
    """Progress of a study or scan in points of the plan: a point is finished once solved from both its
    neighbours, so a point solved from one side counts half. The ETA is tqdm's, from the rate of this
    run's progress (a live bar on a terminal, else a line at each change)."""

    def __init__(self, label: str, unit: str = " point"):
        self.label, self.unit, self.bar = label, unit, None

    def __call__(self, p) -> None:
        from tqdm import tqdm

        done = p.done + p.one_sided / 2
        postfix = (
            f"{p.done} finished, {p.one_sided} solved from one side, {p.failed} failed"
            if self.unit == " point"
            else f"{p.done} done"
        )
        if _bars():
            if self.bar is None:
                self.bar = tqdm(
                    desc=self.label,
                    total=p.total,
                    initial=p.resumed,
                    unit=self.unit,
                    file=sys.stderr,
                    bar_format="{l_bar}{bar}| {n:.1f}/{total} [{elapsed}<{remaining}{postfix}]",
                )
            self.bar.update(done - self.bar.n)
            self.bar.set_postfix_str(postfix)
        else:
            log.info(
                tqdm.format_meter(
                    done - p.resumed,
                    p.total - p.resumed,
                    p.elapsed,
                    prefix=self.label,
                    unit=self.unit,
                    postfix=postfix,
                    ncols=110,
                    bar_format="{l_bar}{bar}| {n:.1f}/{total} [{elapsed}<{remaining}{postfix}]",
                )
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _print_solution(
    solver: dict,
    *,
    criterion: float,
    step_length: float,
    step_time: float,
    ds_time: float,
    stiffness: float,
    qpos,
    physics,
) -> None:
    """A solve's record (``meta.solver``, :meth:`SolveResult.summary`): its status, C and step, the arms'
    swing, every start's status, and the totals."""
    from armswing_mj.optim.passive_arms import arm_swing

    starts = solver.get("starts", ())
    print(f"status {solver['status']}: {solver['message']} (best of {len(starts) or 1} starts: {solver['start']})")
    print(
        f"  C = {criterion:.2f} N^2 m s   d = {step_length:.4f} m   T = {step_time:.4f} s   "
        f"Tds/T = {ds_time / step_time:.4f}"
    )
    if physics.arm_dofs.size:
        amplitude, phase = arm_swing(physics.arm_coordinates(qpos))
        print(f"  arms: k = {stiffness:.3f} N m/rad, max amplitude {amplitude:.2f} deg, {phase}")
    for start in starts:
        print(
            f"  start {start['label']:34s} {start['status']:14s} C {start['criterion']:10.2f}  violation "
            f"{start['max_violation']:.1e}  {start['iterations']:4d} it  {start['seconds']:6.1f} s"
        )
    print(
        f"  max violation {solver['max_violation']:.2e}   iterations {solver['iterations']}   "
        f"evaluations {solver['evaluations']}   {solver['seconds']:.1f} s of solves"
    )


def _solve(arms: ArmConfig, speed: float, **options):
    """The gait of ``armswing_mj.optimize`` with the solution printed; CliError (exit 1) if none converged."""
    from armswing_mj.api import NotConverged, optimize
    from armswing_mj.robot.physics import Physics

    progress = SolveProgress()
    try:
        gait = optimize(mode=arms.mode, stiffness=arms.stiffness_text, speed=speed, progress=progress, **options)
    except NotConverged as exc:
        progress.close()
        m = exc.result.evaluation.motion
        _print_solution(
            exc.result.summary(),
            criterion=exc.result.criterion,
            step_length=m.step_length,
            step_time=m.step_time,
            ds_time=m.ds_time,
            stiffness=m.stiffness,
            qpos=m.qpos,
            physics=Physics.of(arms),
        )
        raise CliError(f"{exc}; no gait file written", 1) from None
    progress.close()
    return gait


def _print_gait(gait) -> None:
    """The solver's record on a converged gait (:func:`_print_solution`)."""
    from armswing_mj.robot.physics import Physics

    m = gait.meta
    _print_solution(
        m["solver"],
        criterion=m["criterion"],
        step_length=m["step_length"],
        step_time=m["step_time"],
        ds_time=m["ds_time"],
        stiffness=gait.stiffness,
        qpos=gait.qpos,
        physics=Physics.of(gait.arms),
    )


def cmd_optimize(args: argparse.Namespace) -> int:
    from armswing_mj.robot.gaitfile import gait_file_name, load_gait, write_gait

    arms = _arms(args)
    warm = [load_gait(path) for path in args.warm_start or ()]
    out = _writable(args.out)
    log.info(
        "optimizing %s at V = %s m/s (%s problem): %d guess starts%s, %s, %d worker%s",
        arms,
        args.speed,
        args.problem,
        args.starts,
        f" + {len(warm)} warm" if warm else "",
        args.method,
        args.workers,
        "s" if args.workers > 1 else "",
    )
    gait = _solve(
        arms,
        args.speed,
        warm=warm,
        problem=args.problem,
        starts=args.starts,
        seed=args.seed,
        workers=args.workers,
        method=args.method,
        max_iterations=args.max_iterations,
    )
    _print_gait(gait)
    print(f"wrote {write_gait(out / gait_file_name(arms, args.speed), gait)}")
    return 0


def _study(config: dict, out: pathlib.Path, label: str, **options) -> tuple[list[dict], float]:
    from armswing_mj.study.execute import run_study

    bar = StudyBar(label)
    start = time.perf_counter()
    try:
        rows = run_study(config, out, progress=bar, **options)
    finally:
        bar.close()
    return rows, time.perf_counter() - start


def cmd_scan_stiffness(args: argparse.Namespace) -> int:
    """Scan of the shoulder stiffness at one speed (paper Fig. 12): a one-chain study."""
    from armswing_mj.robot.physics import Physics
    from armswing_mj.study.config import parse_range
    from armswing_mj.study.findings import peak_lines
    from armswing_mj.walk.plots import plot_stiffness_scan

    ks = parse_range(args.stiffness)
    if np.any(ks < 0):
        raise CliError(f"--stiffness values must be >= 0 N m/rad, got {args.stiffness!r}")
    out = _writable(args.out)
    log.info("scanning %d stiffness values for %s arms at V = %s m/s into %s/", len(ks), args.mode, args.speed, out)
    config = {
        "replay_steps": args.replay_steps,
        "problem": args.problem,
        "chains": [
            {"name": f"{args.mode}_k_scan", "mode": args.mode, "speeds": str(args.speed), "stiffness": args.stiffness}
        ],
    }
    rows, seconds = _study(config, out, "k scan", workers=1, restart=args.restart)
    for r in rows:
        print(
            f"  k = {r['stiffness']:7.2f}  {r['status']:14s} C = {r['criterion']:9.2f}  amplitude "
            f"{r['arm_amplitude']:6.2f} deg  {r['arm_phase']:9s} T = {r['step_time']:.3f} s  start {r['start']}"
        )
    print(f"wrote {out / 'results.csv'}")
    print(f"wrote {plot_stiffness_scan(out / 'scan.png', rows, period=Physics.of(args.mode).arm.period)}")
    for line in peak_lines(rows):
        print(f"  {line}")
    ok = sum(r["status"] == "converged" for r in rows)
    print(f"{ok}/{len(rows)} converged in {seconds:.0f} s")
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    """The paper's study: chains of warm-started solves, replayed, resumable, with a report."""
    from armswing_mj.study.config import load_config
    from armswing_mj.study.report import write_report

    config = load_config(args.config, quick=args.quick)
    out = _writable(args.out)
    log.info(
        "study into %s/ with the %s executor, %d worker%s (%s configuration)",
        out,
        args.executor,
        args.workers,
        "s" * (args.workers != 1),
        "config " + args.config if args.config else "quick" if args.quick else "default",
    )
    rows, _ = _study(
        config,
        out,
        "study",
        executor=args.executor,
        workers=args.workers,
        scheduler=args.scheduler,
        restart=args.restart,
    )
    print(f"wrote {out / 'results.csv'} ({len(rows)} rows)")
    print(f"wrote {write_report(out, rows)}")
    return 0


def _video_options(args: argparse.Namespace) -> dict:
    return {"fps": args.fps, "slow_motion": args.slow_motion}


def run_replay(
    gait,
    gait_path: pathlib.Path,
    out: pathlib.Path,
    *,
    steps: int,
    video: bool = False,
    ghost: bool = True,
    gain_scale: float = 1.0,
    controller: str = "wholebody",
    video_options: dict | None = None,
):
    """Replay a gait (read from ``gait_path``), print its report, write ``STEM_replay.json``, ``STEM_replay.png``,
    ``STEM_still.png`` (and ``STEM.mp4`` if ``video``) into ``out``; returns the
    :class:`~armswing_mj.walk.report.Report`."""
    from armswing_mj.api import replay
    from armswing_mj.walk.replay import write_outputs

    log.info(
        "replaying %s for %d steps (consistency, then walkability)%s",
        gait_path,
        steps,
        ", then rendering the video" if video else "",
    )
    report = replay(gait, steps=steps, gain_scale=gain_scale, controller=controller)
    report.data["gait"]["file"] = str(gait_path)
    print(report)
    print(f"simulated {report.run.time[-1]:.2f} s in {report.data['wall_seconds']:.2f} s wall")
    stem = out / gait_path.stem
    for path in write_outputs(
        gait,
        report.run,
        report.data,
        report_path=f"{stem}_replay.json",
        plot=f"{stem}_replay.png",
        still=f"{stem}_still.png",
        video=f"{stem}.mp4" if video else None,
        ghost=ghost,
        video_options=video_options,
    ):
        print(f"wrote {path}")
    return report


def cmd_replay(args: argparse.Namespace) -> int:
    from armswing_mj.robot.gaitfile import load_gait
    from armswing_mj.walk.render import check_rendering

    path = pathlib.Path(args.file)
    gait = load_gait(path)
    check_rendering(video=args.video)  # the still (and the video): before the replay, not after it
    out = _writable(args.out)
    report = run_replay(
        gait,
        path,
        out,
        steps=args.steps,
        video=args.video,
        ghost=not args.no_ghost,
        gain_scale=args.gain_scale,
        controller=args.controller,
        video_options=_video_options(args),
    )
    if not report.passed:
        raise CliError(f"replay of {args.file} failed checks: {', '.join(report.failed)}", 1)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The README's main job: optimise one gait (margins problem), replay it, write report, plot, still, video."""
    from armswing_mj.robot.gaitfile import gait_file_name, write_gait
    from armswing_mj.walk.render import check_rendering

    arms = ArmConfig(args.mode)
    check_rendering(video=True)  # the still and the video: before the solve, not after it
    out = _writable(args.out)
    log.info(
        "demo: optimizing the %s gait at %s m/s, margins problem (its replay needs them), about a minute",
        arms,
        args.speed,
    )
    gait = _solve(arms, args.speed, workers=os.cpu_count() or 1, problem="margins")
    _print_gait(gait)
    gait_path = write_gait(out / gait_file_name(arms, args.speed), gait)
    print(f"wrote {gait_path}")
    report = run_replay(gait, gait_path, out, steps=args.steps, video=True, video_options=_video_options(args))
    print(
        f"demo outputs in {out}/: gait, replay report, plot, still and video "
        f"({'all replay checks pass' if report.passed else 'some replay checks FAIL: ' + ', '.join(report.failed)})"
    )
    return 0  # the demo's job is its outputs; the verdict is printed (``armswing replay`` exits 1 on a FAIL)


def cmd_figures(args: argparse.Namespace) -> int:
    """Figures to set beside the paper's: stick strips, torques over a stride, ground reactions."""
    from armswing_mj.robot.gaitfile import load_gait
    from armswing_mj.walk.plots import plot_ground_reactions, plot_step_strip, plot_torque_comparison

    if len(args.files) > 4:
        raise CliError(f"figures: expected at most 4 gait files (one line style each), got {len(args.files)}")
    gaits = [load_gait(path) for path in args.files]
    out = _writable(args.out)
    stems = [pathlib.Path(path).stem for path in args.files]
    name = "_".join(stems)
    print(f"wrote {plot_step_strip(out / f'step_strip_{name}.png', gaits, frames=args.frames)}")
    print(f"wrote {plot_torque_comparison(out / f'torques_{name}.png', gaits)}")
    for stem, gait in zip(stems, gaits):
        print(f"wrote {plot_ground_reactions(out / f'ground_reactions_{stem}.png', gait)}")
    return 0


#: The push phases by their command-line names.
PUSH_PHASES = {
    "double": "double support",
    "early": "early single support",
    "mid": "mid single support",
    "late": "late single support",
}


def _per_gait(label: str, run):
    """``run(progress)`` under a bar that counts gait files (``progress(done, total)``); (its result, wall s)."""
    from armswing_mj.study.progress import StudyProgress

    bar = StudyBar(label, unit=" gait")
    start = time.perf_counter()
    try:
        result = run(lambda done, total: bar(StudyProgress(done, total, 0, 0, 0, time.perf_counter() - start)))
    finally:
        bar.close()
    return result, time.perf_counter() - start


def cmd_push(args: argparse.Namespace) -> int:
    """Push robustness of gait files (beyond the paper): table, figure and report."""
    from armswing_mj.robot.gaitfile import load_gait
    from armswing_mj.study.push import plot_push, run_push_study, write_push_report, write_push_table

    for path in args.files:
        load_gait(path)  # every file checked before any walk
    out = _writable(args.out)
    phases = [PUSH_PHASES[p] for p in dict.fromkeys(args.phase or PUSH_PHASES)]
    directions = list(dict.fromkeys(args.direction or ("forward", "backward")))
    log.info(
        "pushing %d gait file%s at %d phases x %d directions, arm feedback %s, %d worker%s, into %s/",
        len(args.files),
        "s" if len(args.files) > 1 else "",
        len(phases),
        len(directions),
        args.arm_feedback,
        args.workers,
        "s" if args.workers > 1 else "",
        out,
    )
    rows, seconds = _per_gait(
        "push",
        lambda progress: run_push_study(
            args.files,
            phases=phases,
            directions=directions,
            arm_feedback=args.arm_feedback,
            workers=args.workers,
            progress=progress,
        ),
    )
    for r in rows:
        print(
            f"  {r['gait_file']:36s} {r['arm_feedback']:3s} {r['phase']:22s} {r['direction']:8s} largest "
            f"{r['max_impulse']:5g} N s  recovery {r['recovery'] if r['recovery'] is not None else '-'}  {r['status']}"
        )
    print(f"wrote {write_push_table(out / 'push.csv', rows)}")
    print(f"wrote {plot_push(out / 'push.png', rows)}")
    command = " ".join(
        [
            "armswing push",
            *args.files,
            *(f"--phase {p}" for p in args.phase or ()),
            *(f"--direction {d}" for d in args.direction or ()),
            f"--arm-feedback {args.arm_feedback}",
            f"--workers {args.workers}",
            f"--out {args.out}",
        ]
    )
    print(f"wrote {write_push_report(out, rows, wall_seconds=seconds, command=command)}")
    return 0


def _file_patterns(files: list[str]) -> list[str]:
    """The files as the shell would have them typed: ``DIR/*.npz`` for a folder whose every .npz is among
    them, the file itself otherwise (in first-seen order)."""
    given = [pathlib.Path(f) for f in files]
    out: list[str] = []
    for folder in dict.fromkeys(p.parent for p in given):
        mine = [p for p in given if p.parent == folder]
        every = sorted(q for q in folder.glob("*.npz") if not q.name.startswith("."))
        out += [f"{folder}/*.npz"] if sorted(mine) == every else [str(p) for p in mine]
    return out


def cmd_validate(args: argparse.Namespace) -> int:
    """Replay gait files at several gain scales: table and report."""
    from armswing_mj.robot.gaitfile import load_gait
    from armswing_mj.study.validation import findings, run_validation, write_validation_report, write_validation_table

    for path in args.files:
        load_gait(path)  # every file checked before any walk
    scales = list(dict.fromkeys(args.gain_scale or (0.8, 1.0, 1.25)))
    out = _writable(args.out)
    log.info(
        "validating %d gait file%s at gain scales %s, %s controller, %d worker%s, into %s/",
        len(args.files),
        "s" if len(args.files) > 1 else "",
        ", ".join(f"{s:g}" for s in scales),
        args.controller,
        args.workers,
        "s" if args.workers > 1 else "",
        out,
    )
    rows, seconds = _per_gait(
        "validate",
        lambda progress: run_validation(
            args.files,
            steps=args.steps,
            scales=scales,
            controller=args.controller,
            workers=args.workers,
            progress=progress,
        ),
    )
    print(f"wrote {write_validation_table(out / 'validation.csv', rows)}")
    command = " ".join(
        [
            "armswing validate",
            *_file_patterns(args.files),
            f"--steps {args.steps}",
            *(f"--gain-scale {s:g}" for s in scales),
            f"--controller {args.controller}",
            f"--workers {args.workers}",
            f"--out {args.out}",
        ]
    )
    report = write_validation_report(out, rows, wall_seconds=seconds, controller=args.controller, command=command)
    for line in findings(rows):
        print(line)
    print(f"wrote {report}")
    return 0


def cmd_consistency(args: argparse.Namespace) -> int:
    """The consistency check of many gait files: table and report."""
    from armswing_mj.robot.gaitfile import load_gait
    from armswing_mj.study.consistency_table import (
        consistency_findings,
        run_consistency,
        write_consistency_report,
        write_consistency_table,
    )

    for path in args.files:
        load_gait(path)  # every file checked before any run
    out = _writable(args.out)
    log.info(
        "checking the consistency of %d gait file%s, %d worker%s, into %s/",
        len(args.files),
        "s" if len(args.files) > 1 else "",
        args.workers,
        "s" if args.workers > 1 else "",
        out,
    )
    rows, seconds = _per_gait(
        "consistency", lambda progress: run_consistency(args.files, workers=args.workers, progress=progress)
    )
    print(f"wrote {write_consistency_table(out / 'consistency.csv', rows)}")
    command = " ".join(
        ["armswing consistency", *_file_patterns(args.files), f"--workers {args.workers}", f"--out {args.out}"]
    )
    report = write_consistency_report(out, rows, wall_seconds=seconds, command=command)
    for line in consistency_findings(rows):
        print(line)
    print(f"wrote {report}")
    return 0 if all(r["consistent"] for r in rows) else 1


def cmd_check(args: argparse.Namespace) -> int:
    """Audit gait files against the laws from their samples alone; optionally write the manifest."""
    from armswing_mj import api
    from armswing_mj.study.corpus import findings, write_manifest

    files = api.gait_files(args.paths)
    if args.manifest is not None:
        _writable(pathlib.Path(args.manifest).parent)
    log.info(
        "auditing %d gait file%s, %d worker%s",
        len(files),
        "s" if len(files) > 1 else "",
        args.workers,
        "s" if args.workers > 1 else "",
    )
    rows, seconds = _per_gait("check", lambda progress: api.check(files, workers=args.workers, progress=progress))
    for line in findings(rows):
        print(line)
    print(
        f"{len(rows)} gait files audited in {seconds:.0f} s wall, {args.workers} worker{'s' if args.workers > 1 else ''}"
    )
    if args.manifest is not None:
        command = " ".join(["armswing check", *args.paths, f"--workers {args.workers}", f"--manifest {args.manifest}"])
        print(f"wrote {write_manifest(args.manifest, rows, command=command)}")
    return 0 if all(r["passed"] for r in rows) else 1


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error (no usage dump) and exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _verbosity(dest: str) -> argparse.ArgumentParser:
    """-q/-v, before the command (``dest`` "top_level") or after it ("level": a subparser's own default
    would otherwise overwrite the one given before the command)."""
    common = argparse.ArgumentParser(add_help=False)
    group = common.add_mutually_exclusive_group()
    group.add_argument(
        "-q", "--quiet", action="store_const", const=logging.ERROR, dest=dest, help="errors only: no progress"
    )
    group.add_argument(
        "-v", "--verbose", action="store_const", const=logging.DEBUG, dest=dest, help="every solver iteration, as lines"
    )
    return common


def _in_range(low: float, high: float, kind=float):
    """An argparse type: a number of ``kind`` in [low, high]."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected a number in [{low:g}, {high:g}], got {text!r}")
        return value

    return parse


def _video_flags(p: argparse.ArgumentParser) -> None:
    import inspect

    from armswing_mj.walk.render import FPS_RANGE, SLOW_MOTION_RANGE, write_video

    fps = inspect.signature(write_video).parameters["fps"].default  # the renderer's default, not a copy
    p.add_argument(
        "--fps",
        type=_in_range(*FPS_RANGE, kind=int),
        default=fps,
        help=f"video frame rate in [{FPS_RANGE[0]:g}, {FPS_RANGE[1]:g}] (default {fps})",
    )
    p.add_argument(
        "--slow-motion",
        type=_in_range(*SLOW_MOTION_RANGE),
        default=1.0,
        help="play the video this many times slower than real time (default 1: real time; 2: half speed)",
    )


EXAMPLES = {
    "optimize": "armswing optimize --mode active --speed 1.0\n"
    "  armswing optimize --mode passive --speed 1.0 --stiffness free --problem margins --out out/free",
    "scan-stiffness": "armswing scan-stiffness --speed 1.0 --stiffness 0:24:2 --out out/scan\n"
    "  armswing scan-stiffness --speed 0.8 --stiffness 0:250:50 --problem margins --out out/scan_0.8",
    "study": "armswing study --quick\n  armswing study --config my_study.json --out out/my_study --workers 2",
    "replay": "armswing replay gaits/active_1.0.npz --steps 10\n"
    "  armswing replay gaits/passive_1.0.npz --video --slow-motion 2 --out out/passive",
    "demo": "armswing demo\n  armswing demo --mode passive --speed 0.8",
    "figures": "armswing figures gaits/bound_1.0.npz gaits/active_1.0.npz --out out/figures",
    "push": "armswing push gaits/active_1.0.npz --phase mid --direction backward\n"
    "  armswing push gaits/bound_1.0.npz gaits/active_1.0.npz --arm-feedback both --workers 2 --out out/push",
    "validate": "armswing validate gaits/*.npz gaits/paper/*.npz --workers 2\n"
    "  armswing validate docs/paper_speeds/gaits/*.npz --gain-scale 1 --out out/validation",
    "check": "armswing check gaits/active_1.0.npz\n  armswing check gaits docs --workers 2 --manifest gaits/manifest.json",
    "consistency": "armswing consistency gaits/*.npz gaits/paper/*.npz\n"
    "  armswing consistency docs/*/gaits/*.npz --workers 2 --out out/consistency",
}


def _command(sub, name: str, summary: str, description: str, common) -> argparse.ArgumentParser:
    return sub.add_parser(
        name,
        help=summary,
        description=f"{summary[0].upper()}{summary[1:]}.\n\n{description}",
        parents=[common],
        epilog=f"example:\n  {EXAMPLES[name]}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def build_parser() -> argparse.ArgumentParser:
    from armswing_mj import __version__
    from armswing_mj.optim.pipeline import DEFAULT_STARTS
    from armswing_mj.optim.solver import DEFAULT_METHOD, MAX_ITERATIONS

    common = _verbosity("level")
    parser = _Parser(
        prog="armswing",
        parents=[_verbosity("top_level")],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Arm swing in optimal planar biped walking (Kaddar, Aoustin, Chevallereau 2015), "
        "on MuJoCo:\noptimise gaits, replay and judge them, scan the shoulder stiffness, "
        "run the paper's study.",
        epilog="Outputs go into --out folders (default under out/), named MODE_V[_kK].npz, "
        "STEM_replay.json,\nSTEM_replay.png, STEM_still.png, STEM.mp4. "
        "'armswing COMMAND --help' explains each command.\n\nexample:\n  armswing demo",
    )
    parser.add_argument("--version", action="version", version=f"armswing {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    p = _command(
        sub,
        "optimize",
        "optimal cyclic gait of one arm mode at one speed",
        "A seeded multi-start of the paper's optimisation (criterion eq. 14, constraints of Sect. 3), every\n"
        "result re-evaluated with MuJoCo; the gait file is written only if it converged.",
        common,
    )
    p.add_argument("--mode", required=True, choices=ARM_MODES, help="arm mode")
    p.add_argument("--speed", required=True, type=_speed, help=f"walking speed V, m/s (0 < V <= {MAX_WALKING_SPEED})")
    p.add_argument(
        "--stiffness", default="0", help="shoulder spring k, N m/rad (default 0), or 'free' to optimise it in [0, 250]"
    )
    p.add_argument(
        "--problem",
        choices=tuple(PROBLEMS),
        default="paper",
        help="problem variant: the paper's constraints, or with the replay margins (default paper)",
    )
    p.add_argument("--out", default="out", help="output folder (default out/): MODE_V[_kK].npz")
    p.add_argument(
        "--warm-start",
        action="append",
        default=None,
        help="gait file of a neighbouring solution to start from (repeatable)",
    )
    p.add_argument(
        "--starts",
        type=_count,
        default=DEFAULT_STARTS,
        help=f"cold starts: the default guess's arm seeds, then seeded Sobol points about them (default {DEFAULT_STARTS})",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbed starts (default 0)")
    p.add_argument(
        "--workers",
        type=_positive_int,
        default=os.cpu_count() or 1,
        help="processes for the starts (default: the number of cores)",
    )
    p.add_argument(
        "--method",
        choices=("ipopt", "slsqp"),
        default=DEFAULT_METHOD.value,
        help=f"local solver (default {DEFAULT_METHOD.value}: IPOPT, exact Hessian; slsqp: SLSQP, "
        "the earlier default, to compare)",
    )
    p.add_argument(
        "--max-iterations",
        type=_positive_int,
        default=MAX_ITERATIONS,
        help=f"iteration cap of each solve (default {MAX_ITERATIONS})",
    )
    p.set_defaults(func=cmd_optimize)

    p = _command(
        sub,
        "scan-stiffness",
        "optimal gaits over a range of shoulder stiffness (paper Fig. 12)",
        "A one-chain study over k at one speed: results.csv, scan.png, the gait files and the amplitude\n"
        "peaks with 2T/To(k) and j; re-running resumes.",
        common,
    )
    p.add_argument("--speed", required=True, type=_speed, help="walking speed V, m/s")
    p.add_argument(
        "--stiffness",
        required=True,
        help="shoulder stiffness values START:STOP:STEP (N m/rad, STOP included) or a list a,b,c",
    )
    p.add_argument("--mode", choices=("passive", "active"), default="passive", help="arm mode (default passive)")
    p.add_argument(
        "--problem",
        choices=tuple(PROBLEMS),
        default="paper",
        help="problem variant: the paper's constraints, or with the replay margins (default paper)",
    )
    p.add_argument("--out", default="out/scan", help="output folder (default out/scan/)")
    p.add_argument("--replay-steps", type=_positive_int, default=10, help="replay steps of each gait (default 10)")
    p.add_argument("--restart", action="store_true", help="clear the folder's earlier scan and start afresh")
    p.set_defaults(func=cmd_scan_stiffness)

    p = _command(
        sub,
        "study",
        "the paper's study: speed and stiffness sweeps, replayed, with a report",
        "Chains of warm-started solves (README, 'Commands'), every gait replayed; resumable; results.csv,\n"
        "report.md and figures in the folder.",
        common,
    )
    p.add_argument("--config", default=None, help="study configuration (JSON; default: the paper's study)")
    p.add_argument("--quick", action="store_true", help="a small study: 3 speeds, bound and active arms")
    p.add_argument("--out", default="out/study", help="output folder (default out/study/); re-running resumes it")
    p.add_argument("--executor", choices=("local", "dask"), default="local", help="process pool or dask.distributed")
    p.add_argument("--scheduler", default=None, help="dask scheduler address (default: a LocalCluster)")
    p.add_argument("--workers", type=_positive_int, default=2, help="parallel workers (default 2)")
    p.add_argument(
        "--restart",
        action="store_true",
        help="clear the folder's earlier study (of any configuration) and start afresh",
    )
    p.set_defaults(func=cmd_study)

    p = _command(
        sub,
        "replay",
        "replay a gait file in MuJoCo and validate it",
        "Two questions answered apart: consistency (open loop, the phase's contacts as equality\n"
        "constraints, no gains) and walkability (N steps in MuJoCo's soft contacts under a whole-body QP\n"
        "controller on a phase clock, or --controller joint-pd, the first validator's time-indexed joint\n"
        "PD). Writes STEM_replay.json, STEM_replay.png, STEM_still.png (and STEM.mp4 with --video);\n"
        "exit 1 if a check fails.",
        common,
    )
    p.add_argument("file", help="gait file (.npz)")
    p.add_argument("--steps", type=_positive_int, default=10, help="steps to walk (default 10)")
    p.add_argument(
        "--gain-scale",
        type=_positive,
        default=1.0,
        help="multiply every feedback gain of the walking replay (default 1)",
    )
    p.add_argument(
        "--controller",
        choices=("wholebody", "joint-pd"),
        default="wholebody",
        help="walkability controller (default wholebody)",
    )
    p.add_argument("--out", default="out", help="output folder (default out/)")
    p.add_argument("--video", action="store_true", help="also render STEM.mp4 (off-screen, MUJOCO_GL=egl)")
    _video_flags(p)
    p.add_argument("--no-ghost", action="store_true", help="do not draw the reference as a ghost")
    p.set_defaults(func=cmd_replay)

    p = _command(
        sub,
        "demo",
        "optimise one gait, replay it, write report, plot, still and video",
        "The README's main job (margins problem: its replay needs them). It exits 0 once its outputs are\n"
        "written and prints the replay's verdict; 'armswing replay' exits 1 when a check fails.",
        common,
    )
    p.add_argument("--mode", choices=ARM_MODES, default="active", help="arm mode (default active)")
    p.add_argument("--speed", type=_speed, default=1.0, help="walking speed, m/s (default 1.0)")
    p.add_argument("--steps", type=_positive_int, default=10, help="replay steps (default 10)")
    p.add_argument("--out", default="out", help="output folder (default out/, ignored by git)")
    _video_flags(p)
    p.set_defaults(func=cmd_demo)

    p = _command(
        sub,
        "figures",
        "figures of gait files to set beside the paper's",
        "A stick-figure strip of one step per gait (Figs. 4, 5, 15), their torques over a stride (Figs. 7,\n"
        "16), and each gait's ground reactions and ZMP over a step: step_strip_STEMS.png, torques_STEMS.png,\n"
        "ground_reactions_STEM.png.",
        common,
    )
    p.add_argument("files", nargs="+", help="gait files (.npz), at most 4")
    p.add_argument("--frames", type=_in_range(3, 40, kind=int), default=8, help="stick figures per step (default 8)")
    p.add_argument("--out", default="out/figures", help="output folder (default out/figures/)")
    p.set_defaults(func=cmd_figures)

    p = _command(
        sub,
        "push",
        "push robustness of gait files (beyond the paper)",
        "Horizontal 50 ms impulses on the torso at the centre of mass height while each gait walks under\n"
        "the phase-synchronised controller; the largest impulse after which it walks 10 more steps, by\n"
        "bisection to 1 N s, and the steps to recover: push.csv, push.png and report.md.",
        common,
    )
    _batch_arguments(p, "out/push")
    p.add_argument(
        "--phase",
        action="append",
        choices=tuple(PUSH_PHASES),
        help="when in the step (repeatable; default all): mid double support, 20/50/80%% into single",
    )
    p.add_argument(
        "--direction",
        action="append",
        choices=("forward", "backward"),
        help="push direction (repeatable; default both)",
    )
    p.add_argument(
        "--arm-feedback",
        choices=("on", "off", "both"),
        default="on",
        help="the shoulders' PD for active arms: on, off (feedforward only) or both (default on)",
    )
    p.set_defaults(func=cmd_push)

    p = _command(
        sub,
        "validate",
        "replay many gait files at several gain scales (the validator's own test)",
        "Consistency once and walkability (whole-body controller) once per gain scale for each gait file;\n"
        "validation.csv and report.md with the walkable share, the failures by check and the share whose\n"
        "verdict is the same at every gain scale.",
        common,
    )
    _batch_arguments(p, "out/validation")
    p.add_argument("--steps", type=_positive_int, default=10, help="steps to walk (default 10)")
    p.add_argument(
        "--gain-scale",
        type=_positive,
        action="append",
        help="feedback gain scale (repeatable; default 0.8, 1 and 1.25)",
    )
    p.add_argument(
        "--controller",
        choices=("wholebody", "joint-pd"),
        default="wholebody",
        help="walkability controller (default wholebody)",
    )
    p.set_defaults(func=cmd_validate)

    p = _command(
        sub,
        "consistency",
        "check many gait files' consistency (open loop, no controller, no gains)",
        "Per gait file and phase, MuJoCo's forward dynamics with the phase's contacts as equality\n"
        "constraints, driven by the file's torques; consistency.csv and report.md with the verdicts,\n"
        "the failures by check and every gait's figures; exit 1 if a gait fails.",
        common,
    )
    _batch_arguments(p, "out/consistency")
    p.set_defaults(func=cmd_consistency)

    p = _command(
        sub,
        "check",
        "audit gait files against the laws, from their samples alone",
        "Per gait file: the solver's recorded verdict, every equality law (contacts, landing, periodicity,\n"
        "impact, eq. 1) and inequality row with MuJoCo's read-outs, the criterion, the derivatives and the\n"
        "consistency; a folder stands for every .npz under it. Exit 1 if a gait fails a check.",
        common,
    )
    p.add_argument("paths", nargs="+", help="gait files (.npz) or folders of them")
    p.add_argument(
        "--workers", type=_positive_int, default=os.cpu_count() or 1, help="processes (default: the number of cores)"
    )
    p.add_argument(
        "--manifest",
        default=None,
        help="also write this manifest: every file's sha256 and verdict (gaits/manifest.json for the corpus)",
    )
    p.set_defaults(func=cmd_check)
    return parser


def _batch_arguments(p: argparse.ArgumentParser, out: str) -> None:
    """The arguments of a command over many gait files: the files, its process pool and its output folder."""
    p.add_argument("files", nargs="+", help="gait files (.npz)")
    p.add_argument("--workers", type=_positive_int, default=1, help="processes, one gait at a time each (default 1)")
    p.add_argument("--out", default=out, help=f"output folder (default {out}/)")


def _logging(level: int) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False


def main(argv: list[str] | None = None) -> int:
    try:
        import mujoco  # noqa: F401 (it checks MUJOCO_GL when imported, and refuses a value it does not know)
    except RuntimeError as exc:
        print(
            f"armswing: error: {exc}; expected egl (off-screen: Debian's libegl1 and libegl-mesa0), osmesa "
            "(libosmesa6) or glfw (a display)",
            file=sys.stderr,
        )
        return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    _logging(args.level or args.top_level or logging.INFO)
    from armswing_mj.robot.workers import Terminated, sigterm_as_interrupt
    from armswing_mj.study.execute import StudyFailed, StudyInterrupted

    try:
        with sigterm_as_interrupt():  # SIGTERM stops the workers as Ctrl-C does (exit 143)
            return args.func(args)
    except CliError as exc:
        log.error("armswing: error: %s", exc)
        return exc.code
    except ValueError as exc:
        log.error("armswing: error: %s", exc)
        return 2
    except OSError as exc:  # a file or folder that could not be read or written: one line naming it
        where = exc.filename or ""
        log.error("armswing: error: %s%s", f"{where}: " if where else "", exc.strerror or exc)
        return 1
    except StudyInterrupted as exc:
        log.error("armswing: %s", exc)
        return exc.exit_code
    except StudyFailed as exc:
        log.error("armswing: error: %s", exc)
        return 1
    except Terminated:
        log.error("armswing: terminated")
        return Terminated.exit_code
    except KeyboardInterrupt:
        log.error("armswing: interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
