"""One chain of a study solved in a worker: its points in order with warm starts from both sides, each
converged gait replayed, every row written as it completes (docs/spec.md section 5).

:class:`ChainRun` holds one run's state (the rows, drafts and gaits found so far, the points the second
pass improved) and its steps; :func:`run_chain` is the worker's entry point, with a stiffness scan's
refinement around its amplitude peaks. The scheduling of chains over workers: :mod:`armswing_mj.study.execute`.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import pathlib
import time
from typing import TYPE_CHECKING, Any

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait, gait_file_name, load_gait, write_gait
from armswing_mj.robot.physics import Physics, resonance_phase
from armswing_mj.study.config import Chain
from armswing_mj.study.rows import refinement, result_row
from armswing_mj.study.storage import StudyRow, collect, draft_path, read_row, row_gait_path, row_path, write_row

if TYPE_CHECKING:  # the optimiser is imported where a point is solved: a chain's plan and rows need none of it
    from armswing_mj.optim.pipeline import Multistart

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
        branch=chain.branch,
        limits=chain.solved_limits,
        samples=chain.samples,
        method=chain.method,
        solver_options={"max_iterations": chain.max_iterations},
        **{"starts": chain.starts, **options},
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
    from armswing_mj.optim.pipeline import best_of, optimize

    arms = chain.arms_at(k)
    if warm or seeds:
        starts = chain.starts if any(abs(speed - v) <= 1e-9 for v in chain.cold) else 0
        problem, result = optimize(_multistart(chain, arms, speed, starts=starts, warm=tuple(warm), seeds=tuple(seeds)))
        if starts or last or (result.converged and _on_branch(chain, problem, result)):
            return problem, result, bool(starts)
        problem, cold = optimize(_multistart(chain, arms, speed))
        return problem, best_of([result, cold], branch=chain.branch, arm_dofs=problem.biped.arm_dofs), True
    return (*optimize(_multistart(chain, arms, speed)), True)


def _settled(chain: Chain, row: StudyRow) -> bool:
    """The row's gait converged on the chain's arm branch (any, without one)."""
    return row["status"] == "converged" and (chain.branch is None or row["arm_phase"] == chain.branch)


def _on_branch(chain: Chain, problem, result) -> bool:
    """The result's arms swing on the chain's branch (always true without one)."""
    from armswing_mj.optim.passive_arms import arm_swing

    return (
        chain.branch is None or arm_swing(result.evaluation.motion.qpos[:, problem.biped.arm_dofs])[1] == chain.branch
    )


def _seed_optima(chain: Chain, out: pathlib.Path) -> list[StudyRow]:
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


class ChainRun:
    """One run of a chain in ``out``: the rows, drafts and gaits of its points by index (from an earlier run
    first), and the steps that solve, replay and write them.

    Continuation from both sides (:meth:`first_pass`, :meth:`second_pass`): the first pass solves the points
    in the chain's order, each from its converged neighbours and its seed gaits (by speed), and keeps the
    result as a draft (``DIR/drafts/``); the second pass, in increasing speed (or k), solves each point
    again from every converged neighbour it was not yet started from or whose gait this pass improved (so
    a better optimum found at one end, e.g. by a ``cold`` start at the slowest speed, is carried along the
    whole chain), keeps the lower criterion, runs the default multi-start at the last point if it has
    still not converged (on the branch) and has not run it (:func:`_solve_point`), replays the gait and
    writes the point's final row. A final row is never rewritten; a resumed run continues from the drafts
    and final rows. A row's ``work_seconds`` is the worker's time on the point: both passes, every start,
    and the replay. A ``continuation`` is one pass along its direction instead (:meth:`continuation`).
    """

    def __init__(self, chain: Chain, out_dir: str, replay_steps: int, digest: str):
        self.chain, self.out, self.replay_steps, self.digest = chain, pathlib.Path(out_dir), replay_steps, digest
        self.gaits: dict[int, Gait] = {}
        self.rows: dict[int, dict] = {}
        self.drafts: dict[int, dict] = {}
        self.improved: set[int] = set()
        for i in range(len(chain.points)):
            for store, path in (
                (self.rows, row_path(self.out, chain, i)),
                (self.drafts, draft_path(self.out, chain, i)),
            ):
                if i not in self.rows and path.is_file():  # from an earlier run
                    store[i] = read_row(path)
                    if store[i].get("gait_file"):
                        self.gaits[i] = load_gait(row_gait_path(self.out, store[i]))

    def run(self, seeded: dict) -> list[StudyRow]:
        """Solve the missing points (``seeded``: the seed gaits by speed, or a continuation's ``start``)."""
        if self.chain.continuation:
            self.continuation(seeded["start"])
        else:
            self.first_pass(seeded)
            self.second_pass()
            for folder in (draft_path(self.out, self.chain, 0).parent, self.out / "drafts"):
                if folder.is_dir() and not any(folder.iterdir()):
                    folder.rmdir()
        return [self.rows[i] for i in sorted(self.rows)]

    def row_of(self, i: int, problem, result, warm_from: list[int]) -> StudyRow:
        """Point i's row of a solve started from ``warm_from``; its gait written (and kept) if it converged."""
        chain = self.chain
        speed, k = chain.points[i]
        gait_file = ""
        if result.converged:
            from armswing_mj.optim.export import gait_from_result

            gait = gait_from_result(problem, result)
            name = gait_file_name(chain.arms_at(k), speed, prefix=chain.name)
            gait_file = str(write_gait(self.out / "gaits" / name, gait).relative_to(self.out))  # the folder may move
            self.gaits[i] = gait
        row = result_row(problem, result, gait_file)
        row.update(
            chain=chain.name,
            index=i,
            free_stiffness=chain.arms.free,
            problem=chain.problem,
            branch=chain.branch or "",
            continuation=chain.continuation,
            config_hash=self.digest,
            warm_from=sorted(warm_from),
        )
        return row

    def finish(self, i: int, row: StudyRow, began: float) -> None:
        """Replay point i's gait (if it has one) and write its final row."""
        from armswing_mj.walk.replay import replay
        from armswing_mj.walk.report import Report

        verdict, failed = "skipped", ""
        if i in self.gaits and row["gait_file"]:
            run, data = replay(self.gaits[i], self.replay_steps)
            report = Report(data, run)
            verdict = "pass" if report.passed else "fail"
            failed = " ".join(report.failed)
        self.rows[i] = dict(
            row,
            replay=verdict,
            replay_failed=failed,
            work_seconds=round(row.get("work_seconds", 0.0) + time.perf_counter() - began, 3),
        )
        write_row(row_path(self.out, self.chain, i), self.rows[i])
        draft_path(self.out, self.chain, i).unlink(missing_ok=True)

    def first_pass(self, seeded: dict[float, list[Gait]]) -> None:
        """Each point without a row or draft from its converged neighbours and seeds, kept as a draft."""
        chain, near, last = self.chain, neighbours(self.chain), scan_order(self.chain)[-1]
        for i, (speed, k) in enumerate(chain.points):
            if i not in self.rows and i not in self.drafts:
                began = time.perf_counter()
                sources = [j for j in near[i] if j in self.gaits]
                seeds = seeded.get(round(speed, 9), [])
                problem, result, multistart = _solve_point(
                    chain, speed, k, [self.gaits[j] for j in sources], seeds, last=i == last
                )
                self.drafts[i] = dict(
                    self.row_of(i, problem, result, sources),
                    multistart=multistart,
                    work_seconds=round(time.perf_counter() - began, 3),
                )
                write_row(draft_path(self.out, chain, i), self.drafts[i])

    def kept(self, i: int, row: StudyRow, problem, result, tried: list[int]) -> StudyRow:
        """Point i's row after a second-pass solve started from ``tried``: the result's if it converged on
        the branch below the row's C (or the row has not), else the row (marked improved if replaced)."""
        chain = self.chain
        if (
            result.converged
            and _on_branch(chain, problem, result)
            and (not _settled(chain, row) or result.criterion < row["criterion"])
        ):
            self.improved.add(i)
            return dict(
                self.row_of(i, problem, result, tried),
                multistart=row.get("multistart", True),
                work_seconds=row.get("work_seconds", 0.0),
            )
        return dict(row, warm_from=tried)

    def second_pass(self) -> None:
        """In increasing speed (or k): each draft solved again from its fresh neighbours, replayed, written."""
        from armswing_mj.optim.pipeline import optimize

        chain, near = self.chain, neighbours(self.chain)
        for i in scan_order(chain):
            if i in self.rows:
                continue
            began = time.perf_counter()
            speed, k = chain.points[i]
            row = self.drafts[i]
            fresh = [j for j in near[i] if j in self.gaits and (j not in row["warm_from"] or j in self.improved)]
            if fresh:
                warm = tuple(self.gaits[j] for j in fresh)
                solved = optimize(_multistart(chain, chain.arms_at(k), speed, starts=0, warm=warm))
                row = self.kept(i, row, *solved, sorted(set(row["warm_from"]) | set(fresh)))
            # (a draft without the flag is of an earlier version, which ran the multi-start in the first pass)
            if not row.get("multistart", True) and not _settled(chain, row):
                solved = optimize(_multistart(chain, chain.arms_at(k), speed))
                row = dict(self.kept(i, row, *solved, row["warm_from"]), multistart=True)
            self.finish(i, row, began)

    def continuation(self, start: Gait | None) -> None:
        """Solve a continuation's missing points in its direction (decreasing k, continued down), each
        from the nearest converged point before it in that order, the first from ``start`` (its seeds'
        optimum there; the default multi-start if there is none): one branch followed as far as it goes,
        as the paper scans k "starting from optimal variables corresponding to an optimal solution"
        (Sect. 4.3). A point where the branch ends keeps its failed row; the next starts from the last
        converged one. No second pass and no multi-start: a lower optimum elsewhere is not this branch's."""
        from armswing_mj.optim.pipeline import optimize

        chain = self.chain
        sign = -1 if chain.continuation == "down" else 1
        order = sorted(range(len(chain.points)), key=lambda i: sign * chain.points[i][1])
        for n, i in enumerate(order):
            if i in self.rows:
                continue
            began = time.perf_counter()
            speed, k = chain.points[i]
            before = [j for j in order[:n] if j in self.gaits]
            warm = [self.gaits[before[-1]]] if before else [start] if start is not None else []
            problem, result = optimize(
                _multistart(chain, chain.arms_at(k), speed, starts=0 if warm else chain.starts, warm=tuple(warm))
            )
            row = dict(
                self.row_of(i, problem, result, before[-1:]),
                multistart=not warm,
                work_seconds=round(time.perf_counter() - began, 3),
            )
            self.finish(i, row, time.perf_counter())


def run_chain(chain: Chain, out_dir: str, replay_steps: int, digest: str = "") -> list[StudyRow]:
    """Solve a chain (in a worker), writing each row as it completes; a stiffness scan with
    ``refine`` > 0 then adds points around its amplitude peaks and predicted resonances
    (:func:`armswing_mj.study.rows.refinement`) until each of its first REFINE_PEAKS peaks is known to ``refine``
    N m/rad. Refinement points follow the grid's indices, in the order they are found, so a
    resumed run finds the same ones. The chain's seeds (:func:`seed_gaits`) must be finished."""
    seeded = {"start": continuation_start(chain, out_dir)} if chain.continuation else seed_gaits(chain, out_dir)
    rows = ChainRun(chain, out_dir, replay_steps, digest).run(seeded)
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
        rows = ChainRun(chain, out_dir, replay_steps, digest).run(seeded)
    return rows
