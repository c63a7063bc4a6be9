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
import datetime
import errno
import fcntl
import json
import logging
import os
import pathlib
import shutil
import time
from collections.abc import Callable

from armswing_mj.robot.atomic import atomic_path, remove_partials
from armswing_mj.robot.workers import Terminated, pool_options, stop
from armswing_mj.study.chain import run_chain
from armswing_mj.study.config import Chain, StudyConfig, config_hash, point_mismatch
from armswing_mj.study.machine import machine
from armswing_mj.study.progress import report_progress
from armswing_mj.study.storage import (
    TIMING_FILE,
    StudyRow,
    collect,
    draft_path,
    read_row,
    record_run,
    row_path,
    write_table,
)

log = logging.getLogger("armswing")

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
    config: dict | StudyConfig,
    out_dir: str | os.PathLike,
    *,
    executor: str = "local",
    workers: int = 2,
    scheduler: str | None = None,
    progress: Callable[[str], None] | None = None,
    restart: bool = False,
) -> list[StudyRow]:
    """Run (or resume) a study; returns its rows. Progress lines go to ``progress``.

    The configuration is validated whole before anything is written; the folder is locked for the
    run; a folder of another configuration is refused unless ``restart`` (which clears it). Ctrl-C
    stops the workers at once and raises :class:`StudyInterrupted` (the finished rows are kept). A chain
    that raises is logged at once and the others go on; :class:`StudyFailed` names it at the end."""
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    study = config if isinstance(config, StudyConfig) else StudyConfig.from_json(config, "study config")
    chains = list(study.chains)
    names = [c.name for c in chains]
    out = pathlib.Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"study folder {out} is a file: expected a folder (or a new path)")
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        _prepare(study.raw, out, chains, restart)
        return _run(study.raw, study.replay_steps, out, chains, names, executor, workers, scheduler, progress)
    finally:
        lock.close()


def _run(config, steps, out, chains, names, executor, workers, scheduler, progress) -> list[StudyRow]:
    total = sum(len(c.points) for c in chains)
    done_before = len(collect(out, names))
    saved = {k: os.environ.get(k) for k in WORKER_ENVIRONMENT}
    os.environ.update(WORKER_ENVIRONMENT)  # inherited by the workers spawned from here on
    pool, client = _executor(executor, workers, scheduler)
    start = time.perf_counter()
    started = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    seen: dict = {}
    failures: dict[str, str] = {}
    interrupted: BaseException | None = None
    schedule = _Schedule(chains, pool, client, workers, (str(out), steps, config_hash(config)))
    try:
        schedule.submit_ready()
        while schedule.running:
            for future, name in schedule.finished():
                _chain_result(future, name, failures)
                write_table(out, names)
            schedule.submit_ready()
            report_progress(out, total, done_before, start, progress, seen, names)
    except BaseException as exc:  # Ctrl-C, SIGTERM, or an error of this process: the workers stop at once
        interrupted = exc
        if pool is not None:
            stop(pool)
        if not isinstance(exc, KeyboardInterrupt):
            raise
    finally:
        _close(pool, client, interrupted is not None)
        _restore(saved)
        write_table(out, names)
        new_rows = len(collect(out, names)) - done_before
        if new_rows:
            entry = {"started": started, "wall_seconds": round(time.perf_counter() - start, 1), "executor": executor}
            record_run(out, {**entry, "workers": workers, "rows": new_rows, "machine": machine()})
    if interrupted is not None:
        raise StudyInterrupted(len(collect(out, names)), total, getattr(interrupted, "exit_code", 130))
    if failures:
        raise StudyFailed(failures, len(collect(out, names)), total)
    return collect(out, names)


class _Schedule:
    """The chains of one run: waiting (in the configuration's order, which is the order of priority),
    running (by future) and finished; a chain starts when its seeds are finished and a worker is free (a
    dask cluster queues every ready chain). ``task``: run_chain's arguments after the chain."""

    def __init__(self, chains: list[Chain], pool, client, workers: int, task: tuple):
        self.waiting, self.running, self.done = list(chains), {}, set()
        self.pool, self.client, self.workers, self.task = pool, client, workers, task

    def submit_ready(self) -> None:
        for chain in list(self.waiting):
            if self.client is None and len(self.running) >= self.workers:
                return
            if set(chain.seeds) <= self.done:
                self.waiting.remove(chain)
                future = (
                    self.client.submit(run_chain, chain, *self.task, pure=False)
                    if self.client is not None
                    else self.pool.submit(run_chain, chain, *self.task)
                )
                self.running[future] = chain.name

    def finished(self) -> list[tuple[object, str]]:
        """The chains finished within about a second, each taken off the running ones (a failed seed's
        finished rows still seed its dependants)."""
        if self.client is not None:
            ended = {f for f in self.running if f.done()}
            if not ended:
                time.sleep(1.0)
        else:
            ended, _ = concurrent.futures.wait(
                set(self.running), timeout=1.0, return_when=concurrent.futures.FIRST_COMPLETED
            )
        out = [(f, self.running.pop(f)) for f in ended]
        self.done.update(name for _, name in out)
        return out


def _close(pool, client, interrupted: bool) -> None:
    """Shut the executor down: a dask client and its cluster, or the pool (at once when interrupted)."""
    if client is not None:
        cluster = client.cluster
        client.close()
        if cluster is not None:
            cluster.close()
    elif pool is not None:
        pool.shutdown(wait=not interrupted, cancel_futures=True)


def _restore(saved: dict[str, str | None]) -> None:
    """The environment variables as they were before the run."""
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def _chain_result(future, name: str, failures: dict[str, str]) -> None:
    """A finished chain's outcome: an error is logged at once and kept in ``failures`` (the other chains
    go on; :class:`StudyFailed` is raised once they are done)."""
    try:
        future.result()
    except Exception as exc:  # noqa: BLE001 (any error of a chain's solves: reported, the study goes on)
        failures[name] = f"{type(exc).__name__}: {exc}"
        log.error("study: chain %s failed (%s); the other chains go on", name, failures[name])
