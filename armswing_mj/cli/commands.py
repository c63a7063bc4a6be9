"""The ``armswing`` commands: each reads its parsed arguments, calls the Python face
(:mod:`armswing_mj.api`), and prints what it wrote and found.

Results go to stdout; progress and errors to stderr through :mod:`logging`. A command returns its exit
code; bad input is a :class:`CliError` (or the face's ValueError) before any long work.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import tempfile
from collections.abc import Callable
from typing import Any

from armswing_mj import api
from armswing_mj.cli.parser import PUSH_PHASES
from armswing_mj.cli.progress import SolveProgress, StudyBar, log, per_gait


class CliError(Exception):
    """Bad input or a job that could not be done: one line, exit code ``code``."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


#: Suffixes of the files the commands write: an --out ending so is a file name typed for a folder.
FILE_SUFFIXES = (".npz", ".csv", ".json", ".md", ".png", ".mp4")


def _writable(path: str | os.PathLike[str]) -> pathlib.Path:
    """The output folder ``path``, made and probed (a file created in it) before any work; else CliError."""
    path = pathlib.Path(path)
    if path.exists() and not path.is_dir():
        raise CliError(f"--out {path}: expected a folder, got an existing file")
    if not path.exists() and path.suffix.lower() in FILE_SUFFIXES:
        raise CliError(f"--out {path}: expected a folder (the command names its files), got a {path.suffix} file name")
    try:  # a real probe (permission bits say nothing to root)
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise CliError(f"--out {path}: cannot write there ({exc.strerror or exc})", 1) from None
    return path


def _new_gait_file(path: pathlib.Path, force: bool) -> pathlib.Path:
    """``path``, the gait file a solve will write, unless it exists and ``force`` is not given: then CliError
    before any work, naming what the file holds (a solve of another problem writes the same name)."""
    if path.exists() and not force:
        try:
            gait = api.load_gait(path)
            held = f"the {gait.meta.problem or 'unrecorded'} problem's {gait.arms} gait, C {gait.meta.criterion:.2f}"
        except ValueError:
            held = "not a gait file"
        raise CliError(f"{path} exists ({held}): pass --force to replace it, or --out another folder")
    return path


def _plural(n: int) -> str:
    return "s" if n != 1 else ""


def _print(outputs: api.Outputs, *, findings_first: bool = False) -> None:
    lines = [f"wrote {p}" for p in outputs.paths]
    for line in [*outputs.findings, *lines] if findings_first else [*lines, *outputs.findings]:
        print(line)


def _solve(arms: api.ArmConfig, speed: float, **options) -> api.Gait:
    """The gait of ``armswing_mj.optimize`` with the solution printed; CliError (exit 1) if none converged."""
    progress = SolveProgress()
    try:
        gait = api.optimize(arms=arms, speed=speed, progress=progress, **options)
    except api.NotConverged as exc:
        progress.close()
        print("\n".join(exc.describe()))
        raise CliError(f"{exc}; no gait file written", 1) from None
    progress.close()
    print("\n".join(api.describe(gait)))
    return gait


def cmd_optimize(args: argparse.Namespace) -> int:
    try:
        arms = api.parse_arms(args.mode, args.stiffness)
    except ValueError as exc:
        raise CliError(f"--mode {args.mode} --stiffness {args.stiffness}: {exc}") from None
    try:
        api.structure_named(args.structure).check_arms(arms.mode)
    except ValueError as exc:
        raise CliError(f"--structure {args.structure}: {exc}") from None
    warm = [api.load_gait(path) for path in args.warm_start or ()]
    out = _writable(args.out)
    limits = dict(args.limit or ())
    name = api.gait_file_name(
        arms,
        args.speed,
        limits=api.solve_limits(args.problem, limits),
        samples=args.samples,
        structure=args.structure,
    )
    target = _new_gait_file(out / name, args.force)
    log.info(
        "optimizing %s at V = %s m/s (%s problem): %d guess starts%s, %s, %d worker%s",
        arms,
        args.speed,
        args.problem,
        args.starts,
        f" + {len(warm)} warm" if warm else "",
        args.method,
        args.workers,
        _plural(args.workers),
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
        limits=limits,
        samples=args.samples,
        structure=args.structure,
    )
    print(f"wrote {api.write_gait(target, gait)}")
    return 0


def _study(config: dict, out: pathlib.Path, label: str, **options) -> list[dict]:
    bar = StudyBar(label)
    try:
        return api.study(config, out, progress=bar, **options)
    finally:
        bar.close()


def cmd_scan_stiffness(args: argparse.Namespace) -> int:
    """Scan of the shoulder stiffness at one speed (paper Fig. 12): a one-chain study."""
    try:
        config = api.scan_config(
            mode=args.mode,
            speed=args.speed,
            stiffness=args.stiffness,
            problem=args.problem,
            replay_steps=args.replay_steps,
        )
    except ValueError as exc:
        raise CliError(f"--stiffness {args.stiffness}: {exc}") from None
    out = _writable(args.out)
    log.info("scanning the stiffness %s for %s arms at V = %s m/s into %s/", args.stiffness, args.mode, args.speed, out)
    rows = _study(config, out, "k scan", workers=1, restart=args.restart)
    for r in rows:
        print(
            f"  k = {r['stiffness']:7.2f}  {r['status']:14s} C = {r['criterion']:9.2f}  amplitude "
            f"{r['arm_amplitude']:6.2f} deg  {r['arm_phase']:9s} T = {r['step_time']:.3f} s  start {r['start']}"
        )
    print(f"wrote {out / 'results.csv'}")
    outputs = api.write_scan_outputs(out, rows, mode=args.mode)
    print(f"wrote {outputs.paths[0]}")
    for line in outputs.findings:
        print(f"  {line}")
    ok = sum(r["status"] == "converged" for r in rows)
    print(f"{ok}/{len(rows)} converged")
    return 0


def cmd_study(args: argparse.Namespace) -> int:
    """The paper's study: chains of warm-started solves, replayed, resumable, with a report."""
    config = api.load_study_config(args.config, quick=args.quick, limits=dict(args.limit or ()))
    out = _writable(args.out)
    log.info(
        "study into %s/ with the %s executor, %d worker%s (%s configuration)",
        out,
        args.executor,
        args.workers,
        _plural(args.workers),
        "config " + args.config if args.config else "quick" if args.quick else "default",
    )
    rows = _study(
        config,
        out,
        "study",
        executor=args.executor,
        workers=args.workers,
        scheduler=args.scheduler,
        restart=args.restart,
    )
    print(f"wrote {out / 'results.csv'} ({len(rows)} rows)")
    _print(api.write_study_report(out, rows))
    return 0


def _replay(
    gait: api.Gait,
    path: pathlib.Path,
    out: pathlib.Path,
    args: argparse.Namespace,
    *,
    video: bool,
    ghost: bool = True,
    gain_scale: float = 1.0,
    controller: str = "wholebody",
) -> api.Report:
    """Replay a gait (read from ``path``), print its report and write its outputs into ``out``."""
    log.info(
        "replaying %s for %d steps (consistency, then walkability)%s",
        path,
        args.steps,
        ", then rendering the video" if video else "",
    )
    report = api.replay(gait, steps=args.steps, gain_scale=gain_scale, controller=controller)
    report.data["gait"]["file"] = str(path)
    print(report)
    print(f"simulated {report.run.time[-1]:.2f} s in {report.data['wall_seconds']:.2f} s wall")
    _print(
        api.write_replay_outputs(
            gait,
            report,
            out / path.stem,
            video=video,
            ghost=ghost,
            video_options={"fps": args.fps, "slow_motion": args.slow_motion},
        )
    )
    return report


def cmd_replay(args: argparse.Namespace) -> int:
    path = pathlib.Path(args.file)
    gait = api.load_gait(path)
    api.check_rendering(video=args.video)  # the still (and the video): before the replay, not after it
    out = _writable(args.out)
    report = _replay(
        gait,
        path,
        out,
        args,
        video=args.video,
        ghost=not args.no_ghost,
        gain_scale=args.gain_scale,
        controller=args.controller,
    )
    if not report.passed:
        raise CliError(f"replay of {args.file} failed checks: {', '.join(report.failed)}", 1)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The README's main job: optimise one gait (margins problem), replay it, write report, plot, still, video."""
    arms = api.parse_arms(args.mode)
    api.check_rendering(video=True)  # the still and the video: before the solve, not after it
    out = _writable(args.out)
    name = api.gait_file_name(arms, args.speed, limits=api.solve_limits("margins"))
    target = _new_gait_file(out / name, args.force)
    log.info(
        "demo: optimizing the %s gait at %s m/s, margins problem (its replay needs them), about a minute",
        arms,
        args.speed,
    )
    gait = _solve(arms, args.speed, workers=os.cpu_count() or 1, problem="margins")
    path = api.write_gait(target, gait)
    print(f"wrote {path}")
    report = _replay(gait, path, out, args, video=True)
    verdict = "all replay checks pass" if report.passed else "some replay checks FAIL: " + ", ".join(report.failed)
    print(f"demo outputs in {out}/: gait, replay report, plot, still and video ({verdict})")
    return 0  # the demo's job is its outputs; the verdict is printed (``armswing replay`` exits 1 on a FAIL)


def cmd_figures(args: argparse.Namespace) -> int:
    """Figures to set beside the paper's: stick strips, torques over a stride, ground reactions."""
    if len(args.files) > 4:
        raise CliError(f"figures: expected at most 4 gait files (one line style each), got {len(args.files)}")
    gaits = [api.load_gait(path) for path in args.files]
    out = _writable(args.out)
    _print(api.figures(gaits, out, stems=[pathlib.Path(p).stem for p in args.files], frames=args.frames))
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


def _batch(args: argparse.Namespace, what: str) -> pathlib.Path:
    """Every gait file read before any work, the output folder probed, the job announced."""
    for path in args.files:
        api.load_gait(path)
    out = _writable(args.out)
    log.info(
        "%s %d gait file%s, %d worker%s, into %s/",
        what,
        len(args.files),
        _plural(len(args.files)),
        args.workers,
        _plural(args.workers),
        out,
    )
    return out


def _per_gait(args: argparse.Namespace, label: str, job: Callable[..., list[dict]], **options: Any) -> tuple:
    """``job(args.files, workers=args.workers, progress=..., **options)`` under a bar counting gait files:
    (its rows, wall s)."""
    return per_gait(label, lambda progress: job(args.files, workers=args.workers, progress=progress, **options))


def _batch_command(name: str, args: argparse.Namespace, *options: str) -> str:
    """The command line of a batch over gait files, as a report quotes it: the files as typed
    (:func:`_file_patterns`), ``options``, the workers and the output folder."""
    files = _file_patterns(args.files)
    return " ".join([f"armswing {name}", *files, *options, f"--workers {args.workers}", f"--out {args.out}"])


def cmd_push(args: argparse.Namespace) -> int:
    """Push robustness of gait files (beyond the paper): table, figure and report."""
    phases = [PUSH_PHASES[p] for p in dict.fromkeys(args.phase or PUSH_PHASES)]
    directions = list(dict.fromkeys(args.direction or api.PUSH_DIRECTIONS))
    out = _batch(
        args, f"pushing ({len(phases)} phases x {len(directions)} directions, arm feedback {args.arm_feedback})"
    )
    rows, seconds = _per_gait(
        args, "push", api.push, phases=phases, directions=directions, arm_feedback=args.arm_feedback
    )
    for r in rows:
        recovery = r["recovery"] if r["recovery"] is not None else "-"
        print(
            f"  {r['gait_file']:36s} {r['arm_feedback']:3s} {r['phase']:22s} {r['direction']:8s} largest "
            f"{r['max_impulse']:5g} N s  recovery {recovery}  {r['status']}"
        )
    command = _batch_command(
        "push",
        args,
        *(f"--phase {p}" for p in args.phase or ()),
        *(f"--direction {d}" for d in args.direction or ()),
        f"--arm-feedback {args.arm_feedback}",
    )
    for path in api.write_push_outputs(out, rows, wall_seconds=seconds, command=command).paths:
        print(f"wrote {path}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    """Replay gait files at several gain scales: table and report."""
    scales = list(dict.fromkeys(args.gain_scale or (0.8, 1.0, 1.25)))
    out = _batch(
        args, f"validating at gain scales {', '.join(f'{s:g}' for s in scales)}, {args.controller} controller,"
    )
    rows, seconds = _per_gait(
        args, "validate", api.validate, steps=args.steps, scales=scales, controller=args.controller
    )
    command = _batch_command(
        "validate",
        args,
        f"--steps {args.steps}",
        *(f"--gain-scale {s:g}" for s in scales),
        f"--controller {args.controller}",
    )
    outputs = api.write_validation_outputs(out, rows, wall_seconds=seconds, controller=args.controller, command=command)
    print(f"wrote {outputs.paths[0]}")
    for line in outputs.findings:
        print(line)
    print(f"wrote {outputs.paths[1]}")
    return 0


def cmd_consistency(args: argparse.Namespace) -> int:
    """The consistency check of many gait files: table and report."""
    out = _batch(args, "checking the consistency of")
    rows, seconds = _per_gait(args, "consistency", api.consistency)
    command = _batch_command("consistency", args)
    outputs = api.write_consistency_outputs(out, rows, wall_seconds=seconds, command=command)
    print(f"wrote {outputs.paths[0]}")
    for line in outputs.findings:
        print(line)
    print(f"wrote {outputs.paths[1]}")
    return 0 if all(r["consistent"] for r in rows) else 1


def cmd_check(args: argparse.Namespace) -> int:
    """Audit gait files against the laws from their samples alone; optionally write the manifest."""
    files = api.gait_files(args.paths)
    if args.manifest is not None:
        _writable(pathlib.Path(args.manifest).parent)
    log.info(
        "auditing %d gait file%s, %d worker%s", len(files), _plural(len(files)), args.workers, _plural(args.workers)
    )
    rows, seconds = per_gait("check", lambda progress: api.check(files, workers=args.workers, progress=progress))
    command = " ".join(["armswing check", *args.paths, f"--workers {args.workers}", f"--manifest {args.manifest}"])
    _print(api.write_check_outputs(rows, manifest=args.manifest, command=command), findings_first=True)
    print(f"{len(rows)} gait files audited in {seconds:.0f} s wall, {args.workers} worker{_plural(args.workers)}")
    return 0 if all(r["passed"] for r in rows) else 1


#: The command functions by their names on the command line.
COMMANDS = {
    "optimize": cmd_optimize,
    "scan-stiffness": cmd_scan_stiffness,
    "study": cmd_study,
    "replay": cmd_replay,
    "demo": cmd_demo,
    "figures": cmd_figures,
    "push": cmd_push,
    "validate": cmd_validate,
    "consistency": cmd_consistency,
    "check": cmd_check,
}
