"""The Python face of armswing-mj: optimise a gait, replay and judge it, render it, walk it in the env,
and the jobs over many gaits (audit, consistency, validation, pushes, figures) and studies.

Each function is one call of a lower layer with the defaults of the ``armswing`` command, which calls
nothing else (``armswing_mj/cli/``)::

    import armswing_mj as am

    gait = am.optimize(mode="active", speed=1.0, problem="margins")   # -> Gait; NotConverged if none
    report = am.replay(gait, steps=10)                                # -> Report (consistency, walkability)
    print(report.passed, report.failed)
    am.render_video(gait, "out/active_1.0.mp4", report=report)
    env = am.make_env(gait=gait)                                      # gymnasium env walking that gait
    rows = am.check(["gaits"], workers=2)                             # every law of every gait file

The gait file is docs/spec.md section 6; the problem variants, section 4; the replay's checks, section 5.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Callable, Sequence
from typing import Any

import mujoco

from armswing_mj.batches import (
    Outputs,
    check,
    consistency,
    figures,
    gait_files,
    load_study_config,
    push,
    scan_config,
    study,
    validate,
    write_check_outputs,
    write_consistency_outputs,
    write_push_outputs,
    write_scan_outputs,
    write_study_report,
    write_validation_outputs,
)
from armswing_mj.optim.evaluation import Motion
from armswing_mj.optim.export import gait_from_result
from armswing_mj.optim.pipeline import DEFAULT_STARTS, Multistart
from armswing_mj.optim.pipeline import optimize as _optimize
from armswing_mj.optim.result import DEFAULT_METHOD, SolveResult, TraceRow
from armswing_mj.optim.solver import MAX_ITERATIONS
from armswing_mj.robot.arms import ARM_MODES, ArmConfig
from armswing_mj.robot.gaitfile import Gait, gait_file_name, load_gait, write_gait
from armswing_mj.robot.model import load_model as _load_model
from armswing_mj.robot.params import (
    DEFAULT_SAMPLES,
    MAX_WALKING_SPEED,
    OPEN_LIMITS,
    PROBLEMS,
    check_samples,
    check_speed,
    parse_limit,
    solve_limits,
)
from armswing_mj.robot.phases import STRUCTURES, Phase, structure_named
from armswing_mj.robot.workers import Terminated, sigterm_as_interrupt
from armswing_mj.study.execute import StudyFailed, StudyInterrupted
from armswing_mj.viz.render import FPS_RANGE, SLOW_MOTION_RANGE, VIDEO_FPS, check_rendering
from armswing_mj.walk.push import DIRECTIONS as PUSH_DIRECTIONS
from armswing_mj.walk.push import PHASES as PUSH_PHASES
from armswing_mj.walk.replay import CONTROLLERS
from armswing_mj.walk.report import Report

__all__ = [
    "ARM_MODES",
    "CONTROLLERS",
    "DEFAULT_METHOD",
    "DEFAULT_SAMPLES",
    "DEFAULT_STARTS",
    "FPS_RANGE",
    "MAX_ITERATIONS",
    "MAX_WALKING_SPEED",
    "OPEN_LIMITS",
    "PROBLEMS",
    "PUSH_DIRECTIONS",
    "PUSH_PHASES",
    "SLOW_MOTION_RANGE",
    "STRUCTURES",
    "VIDEO_FPS",
    "ArmConfig",
    "Gait",
    "NotConverged",
    "Outputs",
    "Report",
    "StudyFailed",
    "StudyInterrupted",
    "Terminated",
    "check",
    "check_rendering",
    "check_samples",
    "check_speed",
    "consistency",
    "describe",
    "figures",
    "gait_file_name",
    "gait_files",
    "load_gait",
    "load_model",
    "load_study_config",
    "make_env",
    "optimize",
    "parse_arms",
    "parse_limit",
    "push",
    "render_video",
    "replay",
    "scan_config",
    "sigterm_as_interrupt",
    "solve_limits",
    "structure_named",
    "study",
    "validate",
    "write_check_outputs",
    "write_consistency_outputs",
    "write_gait",
    "write_push_outputs",
    "write_replay_outputs",
    "write_scan_outputs",
    "write_study_report",
    "write_validation_outputs",
]


def parse_arms(mode: str, stiffness: float | str = 0.0) -> ArmConfig:
    """The arm configuration of a mode (``bound``, ``active``, ``passive``) and a shoulder spring (N m/rad,
    or ``"free"`` to optimise it): the one parse of both; ValueError naming what was expected."""
    return ArmConfig.parse(mode, stiffness)


def _solution_lines(solver: dict, criterion: float, step: Gait | Motion, arms: ArmConfig) -> list[str]:
    """A solve's record (``meta.solver``): its status, C and step, the arms' swing, every start, the totals."""
    from armswing_mj.optim.passive_arms import arm_swing
    from armswing_mj.robot.physics import Physics

    starts = solver.get("starts", ())
    lines = [
        f"status {solver['status']}: {solver['message']} (best of {len(starts) or 1} starts: {solver['start']})",
        f"  C = {criterion:.2f} N^2 m s   d = {step.step_length:.4f} m   T = {step.step_time:.4f} s   Tds/T = "
        + f"{step.ds_time / step.step_time:.4f}",
    ]
    toe = step.phase == Phase.TOE
    if toe.any():  # heel-off: when the heel rises, and how far foot 1 turns about its toe
        heel_off, single = float(step.t[toe][0]), step.step_time - step.ds_time
        lines.append(
            f"  heel-off at t = {heel_off:.4f} s: toe support {(step.step_time - heel_off) / single:.3f} of single "
            f"support, foot 1 turned {_foot_turn(step, arms):.2f} deg about its toe at T"
        )
    physics = Physics.of(arms)
    if physics.arm_dofs.size:
        angles = physics.arm_coordinates(step.qpos)
        amplitude, phase = arm_swing(angles)
        lines.append(
            f"  arms: k = {step.stiffness:.3f} N m/rad, {phase}, {_arm_range(angles)} (max |angle| {amplitude:.2f} deg)"
        )
    lines += [
        f"  start {s['label']:34s} {s['status']:14s} C {s['criterion']:10.2f}  violation "
        f"{s['max_violation']:.1e}  {s['iterations']:4d} it  {s['seconds']:6.1f} s"
        for s in starts
    ]
    lines.append(
        f"  max violation {solver['max_violation']:.2e}   iterations {solver['iterations']}   "
        f"evaluations {solver['evaluations']}   {solver['seconds']:.1f} s of solves"
    )
    return lines


def _foot_turn(step: Gait | Motion, arms: ArmConfig) -> float:
    """Foot 1's pitch at T, deg (> 0: its heel up)."""
    import numpy as np

    from armswing_mj.robot.physics import Physics

    return float(np.degrees(Physics.of(arms).foot_pitch(step.qpos[-1], 1)))


def _arm_range(angles) -> str:
    """The arms' angles (N, 2) rad over a step, as a reader pictures them: their range, each arm's swing
    (half its range) and where it swings about (deg; a shoulder angle < 0 is the arm forward)."""
    import numpy as np

    deg = np.degrees(angles)
    low, high = deg.min(axis=0), deg.max(axis=0)
    swing, centre = float((high - low).max() / 2), float((high + low).mean() / 2)
    return f"angles {deg.min():.1f} to {deg.max():.1f} deg, swing +-{swing:.1f} deg about {centre:.1f}"


def describe(gait: Gait) -> list[str]:
    """The solver's record of a gait, as lines: status, C, step, the arms' swing, every start, the totals."""
    return _solution_lines(gait.meta.solver, gait.meta.criterion, gait, gait.arms)


class NotConverged(RuntimeError):
    """No start of a multi-start converged; ``result`` is the best attempt's record (status, violation)."""

    def __init__(self, message: str, result: SolveResult, arms: ArmConfig):
        super().__init__(message)
        self.result, self.arms = result, arms

    def describe(self) -> list[str]:
        """The best attempt's record, as :func:`describe` gives a gait's."""
        return _solution_lines(self.result.summary(), self.result.criterion, self.result.evaluation.motion, self.arms)


def load_model(mode: str = "active", stiffness: float = 0.0) -> mujoco.MjModel:
    """The MuJoCo model of ``models/biped2d.xml`` for an arm mode, a fresh copy the caller may edit.

    Args:
      mode: ``bound`` (nq = nv = 9, nu = 6), ``active`` (11, 11, 8) or ``passive`` (11, 11, 6).
      stiffness: the shoulder springs' k in N m/rad (>= 0; arm modes only).

    Raises ValueError for an unknown mode or a bad stiffness.
    """
    if isinstance(stiffness, bool) or not isinstance(stiffness, (int, float)):
        raise ValueError(f"stiffness must be a number of N m/rad, got {stiffness!r}")
    return _load_model(ArmConfig.parse(mode, float(stiffness)))


def optimize(
    *,
    mode: str = "active",
    speed: float = 1.0,
    stiffness: float | str = 0.0,
    problem: str = "paper",
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
    workers: int = 1,
    method: str = DEFAULT_METHOD.value,
    warm: Sequence[Gait] = (),
    max_iterations: int = MAX_ITERATIONS,
    progress: Callable[[TraceRow], None] | None = None,
    arms: ArmConfig | None = None,
    limits: dict[str, Any] | None = None,
    samples: tuple[int, int] = DEFAULT_SAMPLES,
    structure: str = "walk",
) -> Gait:
    """The optimal gait of one arm mode at one speed: the multi-start of ``armswing optimize``.

    Args:
      mode: ``bound``, ``active`` or ``passive``. speed: V in m/s (0 < V <= 2.88).
      stiffness: shoulder spring k in N m/rad, or ``"free"`` to optimise it (arm modes).
      problem: ``paper`` (the paper's constraints) or ``margins`` (with the replay margins).
      starts, seed: the default guess and its seeded perturbations. workers: processes.
      method: ``ipopt`` (default) or ``slsqp``. warm: neighbouring gaits to start from.
      progress: called with each iteration's :class:`TraceRow` (label, iteration, C, violation, s).
      arms: the arm configuration, parsed already (:func:`parse_arms`), instead of ``mode`` and ``stiffness``.
      limits: limits set on top of the problem's (the keys of :data:`OPEN_LIMITS` with their units, e.g.
        ``{"mu": 0.5}``; a margin of its own makes the problem ``custom``); the gait file records every limit.
      samples: (n_ds, n_ss), the samples of double and single support (odd, 3-101; default (11, 31)).
      structure: the gait's phases: ``walk`` (the paper's) or ``heel_off`` (single support ends on the stance
        toe, foot 1 turning freely about it; bound and active arms; solved from the walk's optimum, which
        it contains: toe support of no duration).

    Returns the :class:`Gait`; ``gait.meta.solver`` is the solver's record (status, iterations,
    violation, and every start's). Raises :class:`NotConverged` when no start converges (no gait is
    returned as if optimal) and ValueError for bad input, before any solve.
    """
    arms = arms if arms is not None else parse_arms(mode, stiffness)
    spec = Multistart(
        arms=arms,
        speed=speed,
        limits=solve_limits(problem, limits),
        samples=check_samples(samples),
        structure=structure_named(structure).name,
        starts=starts,
        seed=seed,
        workers=workers,
        method=method,
        warm=tuple(warm),
        solver_options={"max_iterations": max_iterations},
    )
    solved, result = _optimize(spec, progress=progress)
    if not result.converged:
        worst = max(result.violations, key=result.violations.get)
        raise NotConverged(
            f"no converged {arms} gait at V = {speed} m/s: {result.status.value} (worst constraint "
            f"group {worst}, violation {result.max_violation:.2e})",
            result,
            arms,
        )
    return gait_from_result(solved, result)


def _gait(gait: Gait | str | os.PathLike) -> Gait:
    return gait if isinstance(gait, Gait) else load_gait(gait)


def replay(
    gait: Gait | str | os.PathLike, *, steps: int = 10, gain_scale: float = 1.0, controller: str = "wholebody"
) -> Report:
    """Consistency and walkability of a gait (or gait file) over ``steps`` steps under ``controller``
    ("wholebody", the default, or "joint-pd", the first validator's), every feedback gain times
    ``gain_scale``: the :class:`Report` of ``armswing replay``, with the run for plots and videos."""
    from armswing_mj.walk.replay import replay as _replay

    gait = _gait(gait)
    run, data = _replay(gait, steps, gain_scale=gain_scale, controller=controller)
    return Report(data, run)


def render_video(
    gait: Gait | str | os.PathLike,
    path: str | os.PathLike,
    *,
    report: Report | None = None,
    steps: int = 4,
    ghost: bool = True,
    **options,
) -> pathlib.Path:
    """An mp4 of the gait walking in MuJoCo (off-screen, EGL), the reference drawn as a ghost.

    The run is ``report``'s if given, else a replay of ``steps`` steps. ``options`` go to
    :func:`armswing_mj.viz.render.write_video` (fps, slow_motion, width, height, overlay)."""
    from armswing_mj.viz.render import write_video

    gait = _gait(gait)
    run = report.run if report is not None else replay(gait, steps=steps).run
    return write_video(path, gait, run.time, run.qpos, run.qpos_ref if ghost else None, **options)


def make_env(gait: Gait | str | os.PathLike | None = None, **options):
    """The gymnasium env ``armswing_mj/ArmSwingWalkerControl-v1`` (docs/env.md: 1 ms control period, 20 s
    episodes), walking ``gait`` as its reference (its arm mode and stiffness taken from the gait) if given;
    ``options`` are the env's keyword arguments. For RL, ``gymnasium.make`` the RL ids
    (``armswing_mj/ArmSwingWalker-v1``, ``armswing_mj/ArmSwingWalkerResidual-v1``: 10 ms, 1,000 steps)."""
    import gymnasium

    from armswing_mj.walk.env import CONTROL_ENV_ID as ENV_ID

    if gait is not None:
        options["reference_gait"] = _gait(gait)
    return gymnasium.make(ENV_ID, **options)


def write_replay_outputs(
    gait: Gait,
    report: Report,
    stem: str | os.PathLike[str],
    *,
    video: bool = False,
    ghost: bool = True,
    video_options: dict | None = None,
) -> Outputs:
    """A replay's ``STEM_replay.json``, ``STEM_replay.png``, ``STEM_still.png`` and, with ``video``,
    ``STEM.mp4`` (``video_options``: fps, slow_motion)."""
    from armswing_mj.walk.replay import write_outputs

    stem = str(stem)
    paths = write_outputs(
        gait,
        report.run,
        report.data,
        report_path=f"{stem}_replay.json",
        plot=f"{stem}_replay.png",
        still=f"{stem}_still.png",
        video=f"{stem}.mp4" if video else None,
        ghost=ghost,
        video_options=video_options,
    )
    return Outputs([pathlib.Path(p) for p in paths], [])
