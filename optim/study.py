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
rebuilt from the row files (atomically) after every chain and at the end. CSV,
because a table of a few hundred rows opens directly in a spreadsheet, pandas
or R, needs no extra dependency, and diffs well under version control.
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import hashlib
import io
import itertools
import json
import math
import os
import pathlib
import sys
import time
from collections.abc import Callable

import numpy as np

from armswing_mj.atomic import atomic_path
from armswing_mj.gaitfile import Gait, load_gait, speed_tag, write_gait
from armswing_mj.model import check_mode
from armswing_mj.params import check_problem
from optim.rows import parse_range, refinement, result_row

#: A stiffness scan refines at most this many amplitude peaks (the first in k), in at most
#: REFINE_ROUNDS rounds (each halves the spacing around a peak: 10 N m/rad to 0.2 takes 6).
REFINE_PEAKS = 3
REFINE_ROUNDS = 8

DEFAULT_CONFIG = {
    "speeds": "0.7:2.2:0.1",
    "replay_steps": 10,
    "chains": [
        {"name": "bound", "mode": "bound"},
        {"name": "active", "mode": "active"},
        {"name": "passive", "mode": "passive"},
        {"name": "passive_free_k", "mode": "passive", "stiffness": "free"},
        {"name": "active_free_k", "mode": "active", "stiffness": "free"},
        {"name": "passive_k_scan", "mode": "passive", "speeds": "1.0", "stiffness": "0:250:10"},
    ],
}

QUICK_CONFIG = {
    "speeds": "0.9,1.0,1.1",
    "replay_steps": 3,
    "chains": [{"name": "bound", "mode": "bound"}, {"name": "active", "mode": "active"}],
}

COLUMNS = ("chain", "index", "mode", "speed", "stiffness", "free_stiffness", "problem", "status", "criterion", "step_length",
           "step_time", "ds_ratio", "arm_amplitude", "arm_phase", "max_violation", "worst_constraint", "iterations",
           "evaluations", "seconds", "start", "starts", "starts_converged", "criterion_spread", "replay",
           "replay_failed", "gait_file", "branch", "config_hash")


@dataclasses.dataclass(frozen=True)
class Chain:
    """(speed m/s, stiffness N m/rad) points of one mode in solve order, each solved from its
    converged neighbours (:func:`neighbours`)."""

    name: str
    mode: str
    free_stiffness: bool
    points: tuple[tuple[float, float], ...]
    problem: str = "paper"
    refine: float = 0.0  # stiffness scans: resolution of the peaks' k, N m/rad (0: the grid only)
    branch: str | None = None  # arm modes: follow the "opposite" or the "in phase" arm branch only


def load_config(path: str | os.PathLike | None = None, *, quick: bool = False) -> dict:
    """The study configuration: a JSON file, or the default (paper) or quick one."""
    if path is None:
        return QUICK_CONFIG if quick else DEFAULT_CONFIG
    try:
        config = json.loads(pathlib.Path(path).read_text())
    except FileNotFoundError:
        raise ValueError(f"study config not found: expected an existing JSON file, got {str(path)!r}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"study config {path} is not valid JSON: {exc}") from None
    if not isinstance(config, dict) or not isinstance(config.get("chains"), list) or not config["chains"]:
        raise ValueError(f"study config {path} must be an object with a non-empty list 'chains'")
    return config


def plan(config: dict) -> list[Chain]:
    """The chains of a configuration, points in solve order; ValueError for a bad entry."""
    chains = []
    names = set()
    for entry in config["chains"]:
        name, mode = entry.get("name"), check_mode(entry.get("mode"))
        if not isinstance(name, str) or not name.isidentifier() or name in names:
            raise ValueError(f"each chain needs a unique identifier name; got {name!r}")
        names.add(name)
        speeds = sorted(set(parse_range(str(entry.get("speeds", config.get("speeds", "1.0")))).tolist()))
        if any(not (v > 0) for v in speeds):
            raise ValueError(f"chain {name}: speeds must be > 0 m/s, got {speeds}")
        stiffness = entry.get("stiffness", 0.0)
        free = stiffness == "free"
        ks = [0.0] if free else sorted(set(parse_range(str(stiffness)).tolist()))
        if mode == "bound" and (free or any(ks)):
            raise ValueError(f"chain {name}: bound arms have no shoulder spring")
        if any(k < 0 for k in ks):
            raise ValueError(f"chain {name}: stiffness must be >= 0 N m/rad, got {ks}")
        if len(ks) > 1 and len(speeds) > 1:
            raise ValueError(f"chain {name}: scan either speeds or stiffness values, not both")
        if len(ks) > 1:  # stiffness scan: in increasing k
            points = [(speeds[0], k) for k in ks]
        else:  # speed chain: anchor nearest 1 m/s, up from it, then down from it
            anchor = int(np.argmin(np.abs(np.array(speeds) - 1.0)))
            order = list(range(anchor, len(speeds))) + list(range(anchor - 1, -1, -1))
            points = [(speeds[i], ks[0]) for i in order]
        problem = check_problem(entry.get("problem", config.get("problem", "paper")))
        refine = entry.get("refine", 0.0)
        if not (isinstance(refine, (int, float)) and not isinstance(refine, bool) and refine >= 0):
            raise ValueError(f"chain {name}: refine must be a resolution >= 0 in N m/rad, got {refine!r}")
        if refine and len(ks) < 2:
            raise ValueError(f"chain {name}: refine applies to stiffness scans only")
        branch = entry.get("branch")
        if branch not in (None, "opposite", "in phase") or (branch and mode == "bound"):
            raise ValueError(f"chain {name}: branch must be 'opposite' or 'in phase' for arm modes; got {branch!r}")
        chains.append(Chain(name, mode, free, tuple(points), problem, float(refine), branch))
    return chains


def _row_path(out: pathlib.Path, chain: Chain, index: int) -> pathlib.Path:
    return out / "rows" / chain.name / f"{index:03d}.json"


def _draft_path(out: pathlib.Path, chain: Chain, index: int) -> pathlib.Path:
    return out / "drafts" / chain.name / f"{index:03d}.json"


def neighbours(chain: Chain) -> list[list[int]]:
    """For each point, the points next to it along the chain's scanned value (speed or stiffness)."""
    scanned = [k if len({p[1] for p in chain.points}) > 1 else v for v, k in chain.points]
    order = sorted(range(len(scanned)), key=lambda i: scanned[i])
    out: list[list[int]] = [[] for _ in scanned]
    for a, b in itertools.pairwise(order):
        out[a].append(b)
        out[b].append(a)
    return [sorted(n) for n in out]


def _solve_point(chain: Chain, speed: float, k: float, warm: list[Gait]):
    """Warm starts first; the default guess and its perturbations only if none of them converges (on
    the chain's arm branch, if it has one)."""
    from optim.pipeline import best_of, optimize

    options = {"stiffness": k, "free_stiffness": chain.free_stiffness, "problem": chain.problem,
               "branch": chain.branch}
    if warm:
        problem, result = optimize(chain.mode, speed, starts=0, warm=warm, **options)
        if result.converged and _on_branch(chain, problem, result):
            return problem, result
        problem, cold = optimize(chain.mode, speed, **options)
        return problem, best_of([result, cold], branch=chain.branch, arms=problem.biped.arms)
    return optimize(chain.mode, speed, **options)


def _on_branch(chain: Chain, problem, result) -> bool:
    """The result's arms swing on the chain's branch (always true without one)."""
    from optim.passive_arms import arm_swing

    return chain.branch is None or arm_swing(result.evaluation.motion.qpos[:, problem.biped.arms])[1] == chain.branch


def config_hash(config: dict) -> str:
    """First 12 hex digits of the SHA-256 of the configuration as canonical JSON."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:12]


def resonance_stiffness(step_time: float, k_max: float) -> list[float]:
    """k_j = Is (pi j / T)^2 - m g l for j = 1, 2, ... up to k_max (eq. 23 with To(k) of eq. 22, Is and
    m g l of the model's arm): the stiffnesses where the stride 2T is j natural periods."""
    from armswing_mj.model import load_model
    from optim.passive_arms import ArmPendulum

    arm = ArmPendulum.from_model(load_model("passive"))
    mgl = arm.mass * arm.gravity * arm.com
    out, j = [], 1
    while (k := arm.inertia * (math.pi * j / step_time) ** 2 - mgl) <= k_max:
        out.append(k)
        j += 1
    return out


def run_chain(chain: Chain, out_dir: str, replay_steps: int, digest: str = "") -> list[dict]:
    """Solve a chain (in a worker), writing each row as it completes; a stiffness scan with
    ``refine`` > 0 then adds points around its amplitude peaks and predicted resonances
    (:func:`optim.rows.refinement`) until each of its first REFINE_PEAKS peaks is known to ``refine``
    N m/rad. Refinement points follow the grid's indices, in the order they are found, so a
    resumed run finds the same ones."""
    rows = _run_points(chain, out_dir, replay_steps, digest)
    ks = [k for _, k in chain.points]
    for _ in range(REFINE_ROUNDS if chain.refine > 0 else 0):
        extra = [k for k in refinement(rows, resolution=chain.refine, peaks=REFINE_PEAKS,
                                       resonance_k=lambda t: resonance_stiffness(t, max(ks)))
                 if min(ks) <= k <= max(ks) and k not in {p[1] for p in chain.points}]
        if not extra:
            break
        chain = dataclasses.replace(chain, points=chain.points + tuple((chain.points[0][0], k) for k in extra))
        rows = _run_points(chain, out_dir, replay_steps, digest)
    return rows


def _run_points(chain: Chain, out_dir: str, replay_steps: int, digest: str) -> list[dict]:
    """Solve a chain's missing points, writing each row as it completes.

    Continuation from both sides: the first pass solves the points in the chain's order, each
    from its converged neighbours, and keeps the result as a draft (``DIR/drafts/``); the second
    pass, in reverse, solves each point again from every converged neighbour it was not yet
    started from, keeps the lower criterion, replays the gait and writes the point's final row.
    A final row is never rewritten; a resumed run continues from the drafts and final rows.
    """
    from armswing_mj import replay
    from optim.export import gait_from_result
    from optim.pipeline import optimize

    out = pathlib.Path(out_dir)
    gaits: dict[int, Gait] = {}
    rows: dict[int, dict] = {}
    drafts: dict[int, dict] = {}
    for i in range(len(chain.points)):
        for store, path in ((rows, _row_path(out, chain, i)), (drafts, _draft_path(out, chain, i))):
            if i not in rows and path.is_file():  # from an earlier run
                store[i] = json.loads(path.read_text())
                if store[i]["gait_file"]:
                    gaits[i] = load_gait(out / store[i]["gait_file"])
    near = neighbours(chain)

    def row_of(i: int, problem, result, warm_from: list[int]) -> dict:
        speed, k = chain.points[i]
        gait_file = ""
        if result.converged:
            gait = gait_from_result(problem, result)
            name = f"{chain.name}_{speed_tag(speed)}_k{k:.4g}.npz"
            gait_file = str(write_gait(out / "gaits" / name, gait).relative_to(out))  # relative: the folder may move
            gaits[i] = gait
        row = result_row(problem, result, gait_file)
        row.update(chain=chain.name, index=i, free_stiffness=chain.free_stiffness, problem=chain.problem,
                   branch=chain.branch or "", config_hash=digest, warm_from=sorted(warm_from))
        return row

    def write(path: pathlib.Path, row: dict) -> None:
        with atomic_path(path) as tmp, open(tmp, "w") as f:
            json.dump(row, f, default=float)

    for i, (speed, k) in enumerate(chain.points):
        if i not in rows and i not in drafts:
            sources = [j for j in near[i] if j in gaits]
            problem, result = _solve_point(chain, speed, k, [gaits[j] for j in sources])
            drafts[i] = row_of(i, problem, result, sources)
            write(_draft_path(out, chain, i), drafts[i])
    for i in reversed(range(len(chain.points))):
        if i in rows:
            continue
        speed, k = chain.points[i]
        row = drafts[i]
        fresh = [j for j in near[i] if j in gaits and j not in row["warm_from"]]
        if fresh:
            problem, result = optimize(chain.mode, speed, stiffness=k, free_stiffness=chain.free_stiffness,
                                       problem=chain.problem, branch=chain.branch, starts=0,
                                       warm=[gaits[j] for j in fresh])
            tried = row["warm_from"] + fresh
            better = result.converged and _on_branch(chain, problem, result) and (
                row["status"] != "converged" or (chain.branch is not None and row["arm_phase"] != chain.branch)
                or result.criterion < row["criterion"])
            if better:
                row = row_of(i, problem, result, tried)
            else:
                row = dict(row, warm_from=sorted(tried))
        verdict, failed = "skipped", ""
        if i in gaits and row["gait_file"]:
            report = replay.validate(gaits[i], replay.simulate(gaits[i], replay_steps), replay_steps)
            verdict = "pass" if report["passed"] else "fail"
            failed = " ".join(name for name, c in report["checks"].items() if not c["pass"])
        rows[i] = dict(row, replay=verdict, replay_failed=failed)
        write(_row_path(out, chain, i), rows[i])
        _draft_path(out, chain, i).unlink(missing_ok=True)
    for folder in (_draft_path(out, chain, 0).parent, out / "drafts"):
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    return [rows[i] for i in sorted(rows)]


def collect(out_dir: str | os.PathLike) -> list[dict]:
    """All finished rows of a study folder, by chain and index."""
    rows = [json.loads(p.read_text()) for p in sorted(pathlib.Path(out_dir).glob("rows/*/*.json"))]
    return sorted(rows, key=lambda r: (r["chain"], r["index"]))


def write_table(out_dir: str | os.PathLike) -> pathlib.Path:
    """Rebuild DIR/results.csv from the row files, atomically."""
    rows = collect(out_dir)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: ("" if isinstance(r.get(k), float) and math.isnan(r[k]) else r.get(k)) for k in COLUMNS})
    path = pathlib.Path(out_dir) / "results.csv"
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(buf.getvalue())
    return path


#: Single-threaded BLAS in every worker: the optimiser is chaotic enough that the rounding of a
#: multi-threaded reduction changes which local optimum SLSQP reaches, and the study must give the
#: same rows on any executor (dask's nanny sets the same variables in its workers).
WORKER_ENVIRONMENT = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def _executor(kind: str, workers: int, scheduler: str | None):
    if kind == "local":
        import multiprocessing

        # spawned (not forked) workers load numpy afresh and read WORKER_ENVIRONMENT
        context = multiprocessing.get_context("spawn")
        return concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=context), None
    if kind == "dask":
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ValueError("executor dask needs dask.distributed: pip install 'armswing-mj[dask]'") from None
        if scheduler:
            client = Client(scheduler)
        else:
            client = Client(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                         dashboard_address=None))
        return client, client
    raise ValueError(f"executor must be local or dask, got {kind!r}")


def run_study(config: dict, out_dir: str | os.PathLike, *, executor: str = "local", workers: int = 2,
              scheduler: str | None = None, progress: Callable[[str], None] | None = None) -> list[dict]:
    """Run (or resume) a study; returns all rows. Progress lines go to ``progress``."""
    if not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    chains = plan(config)
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(config, indent=2))
    digest = config_hash(config)
    total = sum(len(c.points) for c in chains)
    steps = int(config.get("replay_steps", 10))
    done_before = len(collect(out))
    saved = {k: os.environ.get(k) for k in WORKER_ENVIRONMENT}
    os.environ.update(WORKER_ENVIRONMENT)  # inherited by the workers spawned from here on
    pool, client = _executor(executor, workers, scheduler)
    start = time.perf_counter()
    seen: dict = {}
    try:
        if client is not None:
            futures = [client.submit(run_chain, c, str(out), steps, digest, pure=False) for c in chains]
            pending = set(futures)
            while pending:
                finished = {f for f in pending if f.done()}
                pending -= finished
                for f in finished:
                    f.result()
                _progress(out, total, done_before, start, progress, seen)
                time.sleep(1.0)
        else:
            futures = {pool.submit(run_chain, c, str(out), steps, digest) for c in chains}
            pending = set(futures)
            while pending:
                finished, pending = concurrent.futures.wait(pending, timeout=1.0)
                for f in finished:
                    f.result()
                    write_table(out)
                _progress(out, total, done_before, start, progress, seen)
    except KeyboardInterrupt:
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        if client is not None:
            cluster = client.cluster
            client.close()
            if cluster is not None:
                cluster.close()
        elif pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        write_table(out)
    return collect(out)


def _progress(out: pathlib.Path, total: int, before: int, start: float, sink, seen: dict) -> None:
    """Print a progress bar line when the count of finished points changes."""
    rows = collect(out)
    done = len(rows)
    drafts = len(list(out.glob("drafts/*/[0-9]*.json")))
    if sink is None or (done, drafts) == seen.get("done"):
        return
    seen["done"] = (done, drafts)
    failed = sum(r["status"] != "converged" for r in rows)
    elapsed = time.perf_counter() - start
    new = done - before
    eta = f"{elapsed / new * (total - done):.0f} s" if new > 0 else "?"
    width = 30
    bar = "#" * round(width * done / max(total, 1))
    sink(f"[{bar:<{width}}] {done}/{total} finished ({drafts} more solved from one side), {failed} failed, "
         f"{elapsed:.0f} s elapsed, ETA {eta}")


def print_progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)
