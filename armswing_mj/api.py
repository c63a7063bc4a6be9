"""The Python face of armswing-mj: optimise a gait, replay and judge it, render it, walk it in the env.

Each function is one call of a lower layer with the defaults of the ``armswing`` command::

    import armswing_mj as am

    gait = am.optimize(mode="active", speed=1.0, problem="margins")   # -> Gait; NotConverged if none
    report = am.replay(gait, steps=10)                                # -> Report (consistency, walkability)
    print(report.passed, report.failed)
    am.render_video(gait, "out/active_1.0.mp4", report=report)
    env = am.make_env(gait=gait)                                      # gymnasium env walking that gait

The gait file is docs/spec.md section 6; the problem variants, section 4; the replay's checks, section 5.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Callable, Sequence

import mujoco

from armswing_mj.optim.export import gait_from_result
from armswing_mj.optim.pipeline import DEFAULT_STARTS
from armswing_mj.optim.pipeline import optimize as _optimize
from armswing_mj.optim.solver import DEFAULT_METHOD, MAX_ITERATIONS, SolveResult, TraceRow
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait, load_gait, write_gait
from armswing_mj.robot.model import load_model as _load_model
from armswing_mj.walk.report import Report

__all__ = [
    "Gait",
    "NotConverged",
    "Report",
    "check",
    "gait_files",
    "load_gait",
    "load_model",
    "make_env",
    "optimize",
    "render_video",
    "replay",
    "write_gait",
]


class NotConverged(RuntimeError):
    """No start of a multi-start converged; ``result`` is the best attempt's record (status, violation)."""

    def __init__(self, message: str, result: SolveResult):
        super().__init__(message)
        self.result = result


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
) -> Gait:
    """The optimal gait of one arm mode at one speed: the multi-start of ``armswing optimize``.

    Args:
      mode: ``bound``, ``active`` or ``passive``. speed: V in m/s (0 < V <= 2.88).
      stiffness: shoulder spring k in N m/rad, or ``"free"`` to optimise it (arm modes).
      problem: ``paper`` (the paper's constraints) or ``margins`` (with the replay margins).
      starts, seed: the default guess and its seeded perturbations. workers: processes.
      method: ``ipopt`` (default) or ``slsqp``. warm: neighbouring gaits to start from.
      progress: called with each iteration's :class:`TraceRow` (label, iteration, C, violation, s).

    Returns the :class:`Gait`; ``gait.meta["solver"]`` is the solver's record (status, iterations,
    violation, and every start's). Raises :class:`NotConverged` when no start converges (no gait is
    returned as if optimal) and ValueError for bad input, before any solve.
    """
    arms = ArmConfig.parse(mode, stiffness)
    solved, result = _optimize(
        arms,
        speed,
        problem=problem,
        starts=starts,
        seed=seed,
        workers=workers,
        method=method,
        warm=list(warm),
        max_iterations=max_iterations,
        progress=progress,
    )
    if not result.converged:
        worst = max(result.violations, key=result.violations.get)
        raise NotConverged(
            f"no converged {arms} gait at V = {speed} m/s: {result.status.value} (worst constraint "
            f"group {worst}, violation {result.max_violation:.2e})",
            result,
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
    :func:`armswing_mj.walk.render.write_video` (fps, slow_motion, width, height, overlay)."""
    from armswing_mj.walk.render import write_video

    gait = _gait(gait)
    run = report.run if report is not None else replay(gait, steps=steps).run
    return write_video(path, gait, run.time, run.qpos, run.qpos_ref if ghost else None, **options)


def make_env(gait: Gait | str | os.PathLike | None = None, **options):
    """The gymnasium env ``armswing_mj/ArmSwingWalker-v0`` (README, "The gymnasium environment"), walking
    ``gait`` as its reference (its arm mode and stiffness taken from the gait) if given; ``options`` are the
    env's keyword arguments."""
    import gymnasium

    from armswing_mj.walk.env import ENV_ID

    if gait is not None:
        options["reference_gait"] = _gait(gait)
    return gymnasium.make(ENV_ID, **options)


def gait_files(paths: Sequence[str | os.PathLike]) -> list[pathlib.Path]:
    """The gait files that ``paths`` name (a folder: every ``.npz`` under it, hidden ones skipped); ValueError
    for a missing path or a folder without gaits."""
    from armswing_mj.study.corpus import gait_files as _gait_files

    return _gait_files(paths)


def check(
    paths: Sequence[str | os.PathLike], *, workers: int = 1, progress: Callable[[int, int], None] | None = None
) -> list[dict]:
    """Audit gait files from their samples alone (:mod:`armswing_mj.walk.audit`: the solver's recorded
    verdict, every law of :mod:`armswing_mj.robot.laws` with MuJoCo's read-outs, the criterion, the
    derivatives, the consistency); a folder in ``paths`` stands for every ``.npz`` under it.

    Returns one row per file (gait_file, sha256, passed, failed, criterion, figures), in order;
    ``progress(done, total)`` after each gait. ValueError for a missing path or a bad file, before any audit."""
    from armswing_mj.study.corpus import check_gaits

    return check_gaits(paths, workers=workers, progress=progress)
