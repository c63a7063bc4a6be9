"""The paper's study as one declarative, resumable, parallel job (docs/spec.md section 5).

A study is a list of *chains*: an arm mode (with a fixed or free shoulder
stiffness) over a list of speeds, or over a list of stiffness values at one
speed. A chain is solved in order with warm starts (speed chains from their
anchor, the speed nearest 1 m/s, upwards, then downwards from the anchor again),
each converged gait replayed by the validator. Chains run in parallel on a
process pool (``local``) or a dask.distributed cluster (``dask``).

Every finished point is written at once as its own row file
``DIR/rows/<chain>/<index>.json`` (atomically), so a crash or Ctrl-C loses at
most the points being solved; a re-run skips the points that have a row and
warm-starts from their gait files. The results table ``DIR/results.csv`` is
rebuilt from the row files (atomically) after every chain and at the end (:mod:`armswing_mj.study.storage`).
Each run that finishes rows adds its wall time and workers to ``DIR/timing.json`` (the report's wall
time and core efficiency).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import datetime
import errno
import fcntl
import itertools
import json
import logging
import os
import pathlib
import shutil
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.atomic import atomic_path, remove_partials
from armswing_mj.robot.gaitfile import Gait, gait_file_name, load_gait, write_gait
from armswing_mj.robot.physics import Physics, resonance_phase
from armswing_mj.robot.workers import Terminated, pool_options, stop
from armswing_mj.study.config import Chain, config_hash, plan, point_mismatch, validate_config
from armswing_mj.study.machine import machine
from armswing_mj.study.progress import report_progress
from armswing_mj.study.rows import refinement, result_row
from armswing_mj.study.storage import (
    TIMING_FILE,
    collect,
    draft_path,
    read_row,
    record_run,
    row_gait_path,
    row_path,
    write_row,
    write_table,
)

if TYPE_CHECKING:  # the optimiser is imported where a point is solved: a study's plan and rows need none of it
    from armswing_mj.optim.pipeline import Multistart

log = logging.getLogger("armswing")

#: A stiffness scan refines at most this many amplitude peaks (the first in k), in at most
#: REFINE_ROUNDS rounds (each halves the spacing around a peak: 10 N m/rad to 0.2 takes 6).
REFINE_PEAKS = 3
REFINE_ROUNDS = 8


def scan_order(chain: Chain) -> list[int]:
    """The chain's point indices in increasing scanned value (speed, or stiffness for a k scan)."""
    scanned = [k if len({p[1] for p in chain.points}) > 1 else v for v, k in chain.points]
    return sorted(range(len(scanned)), key=lambda i: scanned[i])


def neighbours(chain: Chain) -> list[list[int]]:
    """For each point, the points next to it along the chain's scanned value (speed or stiffness)."""
    order = scan_order(chain)
    out: list[list[int]] = [[] for _ in order]
    for a, b in itertools.pairwise(order):
        out[a].append(b)
        out[b].append(a)
    return [sorted(n) for n in out]


def _multistart(chain: Chain, arms: ArmConfig, speed: float, **options: Any) -> Multistart:
    """The multi-start of one of a chain's points: the chain's problem, branch, limits, samples, method and
    iteration cap, with ``options`` (starts, warm, seeds)."""
    from armswing_mj.optim.pipeline import Multistart

    return Multistart(
        arms=arms,
        speed=speed,
        problem=chain.problem,
        branch=chain.branch,
        limits=chain.limits,
        samples=chain.samples,
        method=chain.method,
        solver_options={"max_iterations": chain.max_iterations},
        **options,
    )


def _solve_point(chain: Chain, speed: float, k: float, warm: list[Gait], seeds: list[Gait], *, last: bool):
    """(problem, result, multistart) of a point's first pass: from the converged neighbours ``warm``
    (re-seeded on the other arm branch too) and the seed gaits (optima of other chains, themselves
    multi-start results, as they are), with the default guess, its Sobol starts and the second round at the chain's
    ``cold`` speeds; those alone if there are none, or none of them converges (on the chain's arm
    branch, if it has one), unless the point is the ``last`` of the second pass (the chain's highest
    speed or k), whose draft no later point of that pass starts from: there it waits for the second
    pass, after its other neighbour's start. ``multistart``: whether the default multi-start ran.

    Measured in docs/study/: the active chain's 2.2 m/s point took 160 s of work with the multi-start
    at once (112 s of it, measured alone), 42 s waiting (its row the same). Waiting at an inner point
    costs its lower neighbour, which the second pass solves first, the start from it: at k = 2 of the
    opposite-phase scan that left k = 0 on the other branch."""
    from armswing_mj.optim.pipeline import DEFAULT_STARTS, best_of, optimize

    arms = chain.arms_at(k)
    if warm or seeds:
        starts = DEFAULT_STARTS if any(abs(speed - v) <= 1e-9 for v in chain.cold) else 0
        problem, result = optimize(_multistart(chain, arms, speed, starts=starts, warm=tuple(warm), seeds=tuple(seeds)))
        if starts or last or (result.converged and _on_branch(chain, problem, result)):
            return problem, result, bool(starts)
        problem, cold = optimize(_multistart(chain, arms, speed))
        return problem, best_of([result, cold], branch=chain.branch, arm_dofs=problem.biped.arm_dofs), True
    return (*optimize(_multistart(chain, arms, speed)), True)


def _settled(chain: Chain, row: dict) -> bool:
    """The row's gait converged on the chain's arm branch (any, without one)."""
    return row["status"] == "converged" and (chain.branch is None or row["arm_phase"] == chain.branch)


def _on_branch(chain: Chain, problem, result) -> bool:
    """The result's arms swing on the chain's branch (always true without one)."""
    from armswing_mj.optim.passive_arms import arm_swing

    return (
        chain.branch is None or arm_swing(result.evaluation.motion.qpos[:, problem.biped.arm_dofs])[1] == chain.branch
    )


def _seed_optima(chain: Chain, out: pathlib.Path) -> list[dict]:
    """The converged rows, with a gait file, of a chain's ``seeds``."""
    return [r for r in collect(out, list(chain.seeds)) if r["status"] == "converged" and r["gait_file"]]


def seed_gaits(chain: Chain, out_dir: str | os.PathLike) -> dict[float, list[Gait]]:
    """By speed (m/s), the starts a chain takes from its ``seeds``: of each seed chain, the converged
    gait of least criterion at that speed (of a stiffness scan: its best k; its arms on either branch)."""
    out = pathlib.Path(out_dir)
    best: dict[tuple[str, float], dict] = {}
    for row in _seed_optima(chain, out):
        key = (row["chain"], round(float(row["speed"]), 9))
        if key not in best or row["criterion"] < best[key]["criterion"]:
            best[key] = row
    seeded: dict[float, list[Gait]] = {}
    for (_, speed), row in sorted(best.items()):
        seeded.setdefault(speed, []).append(load_gait(row_gait_path(out, row)))
    return seeded


def continuation_start(chain: Chain, out_dir: str | os.PathLike) -> Gait | None:
    """A continuation's start: of its seeds' converged rows at its first point (speed and k), the gait
    of least criterion; None if none converged there."""
    out = pathlib.Path(out_dir)
    speed, k = chain.points[0]
    at = [r for r in _seed_optima(chain, out) if abs(r["speed"] - speed) <= 1e-9 and abs(r["stiffness"] - k) <= 1e-9]
    if not at:
        return None
    return load_gait(row_gait_path(out, min(at, key=lambda r: r["criterion"])))


def branch_resonances(branch: str | None, step_time: float, k_max: float) -> list[float]:
    """The predicted resonances k_j(T) up to ``k_max`` (eq. 23) that an arm branch can show: odd j on
    the opposite-phase branch, even j on the in-phase one (eq. 23's parity), every j without a branch."""
    ks = Physics.of("passive").arm.resonance_stiffness(step_time, k_max)
    return [k for j, k in enumerate(ks, 1) if branch is None or resonance_phase(j) == branch]


def run_chain(chain: Chain, out_dir: str, replay_steps: int, digest: str = "") -> list[dict]:
    """Solve a chain (in a worker), writing each row as it completes; a stiffness scan with
    ``refine`` > 0 then adds points around its amplitude peaks and predicted resonances
    (:func:`armswing_mj.study.rows.refinement`) until each of its first REFINE_PEAKS peaks is known to ``refine``
    N m/rad. Refinement points follow the grid's indices, in the order they are found, so a
    resumed run finds the same ones. The chain's seeds (:func:`seed_gaits`) must be finished."""
    seeded = {"start": continuation_start(chain, out_dir)} if chain.continuation else seed_gaits(chain, out_dir)
    rows = _run_points(chain, out_dir, replay_steps, digest, seeded)
    ks = [k for _, k in chain.points]
    branch = chain.branch
    for _ in range(REFINE_ROUNDS if chain.refine > 0 else 0):
        extra = [
            k
            for k in refinement(
                rows,
                resolution=chain.refine,
                peaks=REFINE_PEAKS,
                resonance_k=lambda t: branch_resonances(branch, t, max(ks)),
            )
            if min(ks) <= k <= max(ks) and k not in {p[1] for p in chain.points}
        ]
        if not extra:
            break
        chain = dataclasses.replace(chain, points=chain.points + tuple((chain.points[0][0], k) for k in extra))
        rows = _run_points(chain, out_dir, replay_steps, digest, seeded)
    return rows


def _run_points(
    chain: Chain, out_dir: str, replay_steps: int, digest: str, seeded: dict[float, list[Gait]]
) -> list[dict]:
    """Solve a chain's missing points, writing each row as it completes.

    Continuation from both sides: the first pass solves the points in the chain's order, each
    from its converged neighbours and its seed gaits (``seeded``, by speed), and keeps the result
    as a draft (``DIR/drafts/``); the second pass, in increasing speed (or k), solves each point
    again from every converged neighbour it was not yet started from or whose gait this pass
    improved (so a better optimum found at one end, e.g. by a ``cold`` start at the slowest speed,
    is carried along the whole chain), keeps the lower criterion, runs the default multi-start at the
    last point if it has still not converged (on the branch) and has not run it (:func:`_solve_point`),
    replays the gait and writes the point's final row.
    A final row is never rewritten; a resumed run continues from the drafts and final rows. A row's
    ``work_seconds`` is the worker's time on the point: both passes, every start, and the replay.

    A ``continuation`` is one pass along its direction instead (:func:`_continue`).
    """
    from armswing_mj.optim.export import gait_from_result
    from armswing_mj.optim.pipeline import optimize
    from armswing_mj.walk.replay import replay
    from armswing_mj.walk.report import Report

    out = pathlib.Path(out_dir)
    gaits: dict[int, Gait] = {}
    rows: dict[int, dict] = {}
    drafts: dict[int, dict] = {}
    for i in range(len(chain.points)):
        for store, path in ((rows, row_path(out, chain, i)), (drafts, draft_path(out, chain, i))):
            if i not in rows and path.is_file():  # from an earlier run
                store[i] = read_row(path)
                if store[i].get("gait_file"):
                    gaits[i] = load_gait(row_gait_path(out, store[i]))
    near = neighbours(chain)
    last = scan_order(chain)[-1]  # the second pass's last point (see _solve_point)

    def row_of(i: int, problem, result, warm_from: list[int]) -> dict:
        speed, k = chain.points[i]
        gait_file = ""
        if result.converged:
            gait = gait_from_result(problem, result)
            name = gait_file_name(chain.arms_at(k), speed, prefix=chain.name)
            gait_file = str(write_gait(out / "gaits" / name, gait).relative_to(out))  # relative: the folder may move
            gaits[i] = gait
        row = result_row(problem, result, gait_file)
        row.update(
            chain=chain.name,
            index=i,
            free_stiffness=chain.arms.free,
            problem=chain.problem,
            branch=chain.branch or "",
            continuation=chain.continuation,
            config_hash=digest,
            warm_from=sorted(warm_from),
        )
        return row

    def finish(i: int, row: dict, began: float) -> None:
        """Replay point i's gait (if it has one) and write its final row."""
        verdict, failed = "skipped", ""
        if i in gaits and row["gait_file"]:
            run, data = replay(gaits[i], replay_steps)
            report = Report(data, run)
            verdict = "pass" if report.passed else "fail"
            failed = " ".join(report.failed)
        rows[i] = dict(
            row,
            replay=verdict,
            replay_failed=failed,
            work_seconds=round(row.get("work_seconds", 0.0) + time.perf_counter() - began, 3),
        )
        write_row(row_path(out, chain, i), rows[i])
        draft_path(out, chain, i).unlink(missing_ok=True)

    if chain.continuation:
        _continue(chain, rows, gaits, seeded["start"], row_of, finish)
        return [rows[i] for i in sorted(rows)]
    for i, (speed, k) in enumerate(chain.points):
        if i not in rows and i not in drafts:
            began = time.perf_counter()
            sources = [j for j in near[i] if j in gaits]
            seeds = seeded.get(round(speed, 9), [])
            problem, result, multistart = _solve_point(
                chain, speed, k, [gaits[j] for j in sources], seeds, last=i == last
            )
            drafts[i] = dict(
                row_of(i, problem, result, sources),
                multistart=multistart,
                work_seconds=round(time.perf_counter() - began, 3),
            )
            write_row(draft_path(out, chain, i), drafts[i])
    improved: set[int] = set()

    def kept(i: int, row: dict, problem, result, tried: list[int]) -> dict:
        """Point i's row after a second-pass solve started from ``tried``: the result's if it converged on
        the branch below the row's C (or the row has not), else the row (marked improved if replaced)."""
        if (
            result.converged
            and _on_branch(chain, problem, result)
            and (not _settled(chain, row) or result.criterion < row["criterion"])
        ):
            improved.add(i)
            return dict(
                row_of(i, problem, result, tried),
                multistart=row.get("multistart", True),
                work_seconds=row.get("work_seconds", 0.0),
            )
        return dict(row, warm_from=tried)

    for i in scan_order(chain):
        if i in rows:
            continue
        began = time.perf_counter()
        speed, k = chain.points[i]
        row = drafts[i]
        fresh = [j for j in near[i] if j in gaits and (j not in row["warm_from"] or j in improved)]
        if fresh:
            row = kept(
                i,
                row,
                *optimize(_multistart(chain, chain.arms_at(k), speed, starts=0, warm=tuple(gaits[j] for j in fresh))),
                sorted(set(row["warm_from"]) | set(fresh)),
            )
        # (a draft without the flag is of an earlier version, which ran the multi-start in the first pass)
        if not row.get("multistart", True) and not _settled(chain, row):
            row = dict(
                kept(i, row, *optimize(_multistart(chain, chain.arms_at(k), speed)), row["warm_from"]), multistart=True
            )
        finish(i, row, began)
    for folder in (draft_path(out, chain, 0).parent, out / "drafts"):
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    return [rows[i] for i in sorted(rows)]


def _continue(chain: Chain, rows: dict[int, dict], gaits: dict[int, Gait], start: Gait | None, row_of, finish) -> None:
    """Solve a continuation's missing points in its direction (decreasing k, continued down), each
    from the nearest converged point before it in that order, the first from ``start`` (its seeds'
    optimum there; the default multi-start if there is none): one branch followed as far as it goes,
    as the paper scans k "starting from optimal variables corresponding to an optimal solution"
    (Sect. 4.3). A point where the branch ends keeps its failed row; the next starts from the last
    converged one. No second pass and no multi-start: a lower optimum elsewhere is not this branch's.
    ``rows``, ``gaits``: the finished rows and their gaits by index, filled in place."""
    from armswing_mj.optim.pipeline import DEFAULT_STARTS, optimize

    sign = -1 if chain.continuation == "down" else 1
    order = sorted(range(len(chain.points)), key=lambda i: sign * chain.points[i][1])
    for n, i in enumerate(order):
        if i in rows:
            continue
        began = time.perf_counter()
        speed, k = chain.points[i]
        before = [j for j in order[:n] if j in gaits]
        warm = [gaits[before[-1]]] if before else [start] if start is not None else []
        problem, result = optimize(
            _multistart(chain, chain.arms_at(k), speed, starts=0 if warm else DEFAULT_STARTS, warm=tuple(warm))
        )
        row = dict(
            row_of(i, problem, result, before[-1:]),
            multistart=not warm,
            work_seconds=round(time.perf_counter() - began, 3),
        )
        finish(i, row, time.perf_counter())


#: Single-threaded BLAS in every worker: the optimiser is chaotic enough that the rounding of a
#: multi-threaded reduction changes which local optimum SLSQP reaches, and the study must give the
#: same rows on any executor (dask's nanny sets the same variables in its workers).
WORKER_ENVIRONMENT = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _executor(kind: str, workers: int, scheduler: str | None):
    if kind == "local":
        # spawned (not forked) workers load numpy afresh and read WORKER_ENVIRONMENT; they die with this process
        return concurrent.futures.ProcessPoolExecutor(max_workers=workers, **pool_options()), None
    if kind == "dask":
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ValueError("executor dask needs dask.distributed: pip install 'armswing-mj[dask]'") from None
        if scheduler:
            client = Client(scheduler)
        else:
            client = Client(
                LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
            )
        return client, client
    raise ValueError(f"executor must be local or dask, got {kind!r}")


class StudyFailed(Exception):
    """One or more chains raised: their finished rows and the other chains' rows are kept."""

    def __init__(self, failures: dict[str, str], kept: int, total: int):
        chains = "; ".join(f"{name}: {error}" for name, error in failures.items())
        super().__init__(
            f"{len(failures)} chain{'s' * (len(failures) > 1)} failed ({chains}); {kept} of {total} "
            "rows kept; re-running the same command resumes"
        )
        self.failures, self.kept, self.total = failures, kept, total


class StudyInterrupted(Exception):
    """Ctrl-C (or SIGTERM) during a study: the workers are stopped, the finished rows kept; ``exit_code``
    130 for Ctrl-C, 143 for SIGTERM."""

    def __init__(self, kept: int, total: int, exit_code: int = 130):
        what = "terminated" if exit_code == Terminated.exit_code else "interrupted"
        super().__init__(f"{what}: {kept} of {total} rows kept; re-run the same command to resume")
        self.kept, self.total, self.exit_code = kept, total, exit_code


def _lock(out: pathlib.Path):
    """An exclusive lock on the study folder (``DIR/.lock``), held while the returned file is open. The
    lock file is opened without following a link and without truncating it (a ``.lock`` that is a link
    is refused: it could point anywhere)."""
    path = out / ".lock"
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ValueError(
                f"{path} is a symbolic link: expected the study's own lock file; remove the link "
                "or choose another --out"
            ) from None
        raise
    handle = os.fdopen(fd, "r+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise ValueError(
            f"study folder {out} is in use by another run (its lock {path} is held); "
            "wait for that run to end or choose another --out"
        ) from None
    return handle


#: The file a study run writes into its folder: ``--restart`` clears only a folder that holds it.
MARKER = ".armswing-study"


def _inside(out: pathlib.Path, chains: list[Chain]) -> None:
    """Refuse a study folder whose rows, drafts or gaits (or a chain's folder of them) is a symbolic
    link: a study writes only inside its folder."""
    for name in ("rows", "drafts", "gaits"):
        for path in (out / name, *(out / name / c.name for c in chains)):
            if path.is_symlink():
                raise ValueError(
                    f"{path} is a symbolic link: a study writes only inside its folder; remove the "
                    "link or choose another --out"
                )
            if path.exists() and not path.is_dir():
                raise ValueError(
                    f"{path} is a file: expected the study's folder of {name} (or nothing); remove it "
                    "or choose another --out"
                )


def _prepare(config: dict, out: pathlib.Path, chains: list[Chain], restart: bool) -> None:
    """Under the lock: clear the folder on ``restart``; store the configuration once, or hold the stored
    one against it; sweep a killed run's temporaries; refuse rows of other points. ``restart`` clears only
    a folder a study run made (its :data:`MARKER`) or one with nothing but the lock in it."""
    _inside(out, chains)
    marked = (out / MARKER).is_file()
    if restart and not marked and any(p.name != ".lock" for p in out.iterdir()):
        raise ValueError(
            f"--restart clears only a folder a study run made; {out} holds other files and no "
            f"{MARKER}: choose another --out, or empty the folder yourself"
        )
    if restart:
        for name in ("rows", "drafts", "gaits"):
            shutil.rmtree(out / name, ignore_errors=True)
        for name in ("results.csv", "config.json", TIMING_FILE):
            (out / name).unlink(missing_ok=True)
    stored = out / "config.json"
    if stored.is_file():
        try:
            before = json.loads(stored.read_text())
        except json.JSONDecodeError:
            before = None
        if before is None or config_hash(before) != config_hash(config):
            differs = (
                [k for k in sorted(set(before) | set(config)) if before.get(k) != config.get(k)]
                if isinstance(before, dict)
                else ["config.json"]
            )
            raise ValueError(
                f"study folder {out} holds a study of another configuration (differs in "
                f"{', '.join(differs)}); re-run with --restart to replace it, or choose another --out"
            )
    else:
        with atomic_path(stored) as tmp, open(tmp, "w") as f:
            json.dump(config, f, indent=2)
    if not marked:
        (out / MARKER).write_text("a study folder of armswing-mj: --restart may clear it\n")
    remove_partials(out)
    for chain in (c for c in chains if not c.refine):  # a refined scan adds points as it goes
        for path in (out / "rows" / chain.name).glob("[0-9]*.json"):
            if not (path.stem.isdigit() and int(path.stem) < len(chain.points)):
                raise ValueError(
                    f"{path}: a row at an index chain {chain.name} does not plan (it has "
                    f"{len(chain.points)} points); re-run with --restart, or remove the file"
                )
    for chain in chains:
        for i in range(len(chain.points)):
            for path in (row_path(out, chain, i), draft_path(out, chain, i)):
                if path.is_file():
                    differs = point_mismatch(chain, i, read_row(path))
                    if differs:
                        raise ValueError(
                            f"{path}: a row of another point ({differs}); re-run with --restart "
                            "to replace the study, or choose another --out"
                        )


def run_study(
    config: dict,
    out_dir: str | os.PathLike,
    *,
    executor: str = "local",
    workers: int = 2,
    scheduler: str | None = None,
    progress: Callable[[str], None] | None = None,
    restart: bool = False,
) -> list[dict]:
    """Run (or resume) a study; returns its rows. Progress lines go to ``progress``.

    The configuration is validated whole before anything is written; the folder is locked for the
    run; a folder of another configuration is refused unless ``restart`` (which clears it). Ctrl-C
    stops the workers at once and raises :class:`StudyInterrupted` (the finished rows are kept). A chain
    that raises is logged at once and the others go on; :class:`StudyFailed` names it at the end."""
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    validate_config(config)
    chains = plan(config)
    names = [c.name for c in chains]
    out = pathlib.Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"study folder {out} is a file: expected a folder (or a new path)")
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        _prepare(config, out, chains, restart)
        return _run(config, out, chains, names, executor, workers, scheduler, progress)
    finally:
        lock.close()


def _run(config, out, chains, names, executor, workers, scheduler, progress) -> list[dict]:
    digest = config_hash(config)
    total = sum(len(c.points) for c in chains)
    steps = int(config.get("replay_steps", 10))
    done_before = len(collect(out, names))
    saved = {k: os.environ.get(k) for k in WORKER_ENVIRONMENT}
    os.environ.update(WORKER_ENVIRONMENT)  # inherited by the workers spawned from here on
    pool, client = _executor(executor, workers, scheduler)
    start = time.perf_counter()
    started = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    seen: dict = {}
    failures: dict[str, str] = {}
    interrupted: BaseException | None = None
    waiting = list(chains)  # in the configuration's order, which is the order of priority
    running: dict = {}
    finished_chains: set[str] = set()

    def submit_ready() -> None:
        """Start the waiting chains whose seeds are finished, in order, while workers are free (a dask
        cluster queues every ready chain)."""
        for chain in list(waiting):
            if client is None and len(running) >= workers:
                return
            if set(chain.seeds) <= finished_chains:
                waiting.remove(chain)
                future = (
                    client.submit(run_chain, chain, str(out), steps, digest, pure=False)
                    if client is not None
                    else pool.submit(run_chain, chain, str(out), steps, digest)
                )
                running[future] = chain.name

    try:
        submit_ready()
        while running:
            if client is not None:
                finished = {f for f in running if f.done()}
                if not finished:
                    time.sleep(1.0)
            else:
                finished, _ = concurrent.futures.wait(
                    set(running), timeout=1.0, return_when=concurrent.futures.FIRST_COMPLETED
                )
            for f in finished:
                name = running.pop(f)
                _chain_result(f, name, failures)
                finished_chains.add(name)  # a failed seed's finished rows still seed its dependants
                write_table(out, names)
            submit_ready()
            report_progress(out, total, done_before, start, progress, seen, names)
    except BaseException as exc:  # Ctrl-C, SIGTERM, or an error of this process: the workers stop at once
        interrupted = exc
        if pool is not None:
            stop(pool)
        if not isinstance(exc, KeyboardInterrupt):
            raise
    finally:
        if client is not None:
            cluster = client.cluster
            client.close()
            if cluster is not None:
                cluster.close()
        elif pool is not None:
            pool.shutdown(wait=not interrupted, cancel_futures=True)
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        write_table(out, names)
        new_rows = len(collect(out, names)) - done_before
        if new_rows:
            record_run(
                out,
                {
                    "started": started,
                    "wall_seconds": round(time.perf_counter() - start, 1),
                    "executor": executor,
                    "workers": workers,
                    "rows": new_rows,
                    "machine": machine(),
                },
            )
    if interrupted is not None:
        raise StudyInterrupted(len(collect(out, names)), total, getattr(interrupted, "exit_code", 130))
    if failures:
        raise StudyFailed(failures, len(collect(out, names)), total)
    return collect(out, names)


def _chain_result(future, name: str, failures: dict[str, str]) -> None:
    """A finished chain's outcome: an error is logged at once and kept in ``failures`` (the other chains
    go on; :class:`StudyFailed` is raised once they are done)."""
    try:
        future.result()
    except Exception as exc:  # noqa: BLE001 (any error of a chain's solves: reported, the study goes on)
        failures[name] = f"{type(exc).__name__}: {exc}"
        log.error("study: chain %s failed (%s); the other chains go on", name, failures[name])
