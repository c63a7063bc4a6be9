"""Is an optimum a property of the problem or of the machine? The default study's cold points and up to
10 points of each of its k scans solved again from their committed starts, under this machine's
floating point and under an emulated AVX2 machine on the same host, and a table of the two.

Points: the first start of each cold chain (bound and active arms at 0.7 m/s from the default
guess); each k scan's points (passive arms at 1 m/s, the ``paper`` problem) whose start it rebuilds, each from the committed
optimum its row says it was warm-started from (``warm 1 m/s, k 24``, re-seeded on a branch where
the label says so), on the scan's branch. Every point is solved once per numeric setting, in a
process of its own with one BLAS thread:

- ``native``: this machine as it is.
- ``avx2``: numpy's AVX-512 kernels switched off (``NPY_DISABLE_CPU_FEATURES``) and OpenBLAS's
  Haswell kernels (``OPENBLAS_CORETYPE``): what an AVX2-only CPU computes, on this one.
- ``--python PATH``: each further interpreter (e.g. a virtual environment with another CasADi
  release installed beside this checkout) is one more column, with this machine's settings.

Only this script sets those variables; tests and CI never do. It prints, per point: C each way,
the arm branch each way and whether they agree (C to ``--rtol``, default 1e-6 relative, and the
same branch), and the machine. A cold point takes 10-60 s a setting; ``--points cold`` runs only
those (about 2 minutes), the default all 22 (about 15 minutes on 2 cores).

Run: ``python scripts/probe_reproducibility.py [--method slsqp|ipopt] [--points cold|all]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pathlib
import re
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
STUDY = ROOT / "docs" / "study"
COLD = (("bound", 0.7), ("active", 0.7))
SCANS = ("passive_k_in_phase", "passive_k_opposite")
PER_SCAN = 10
#: the numeric settings: name -> environment variables over this machine's
SETTINGS = {
    "native": {},
    "avx2": {"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR", "OPENBLAS_CORETYPE": "Haswell"},
}


def points(which: str) -> list[dict]:
    """The probe's points: name, mode, speed, k, branch and where its start comes from."""
    from armswing_mj.robot.gaitfile import load_gait

    out = [
        {
            "name": f"{mode} {speed} m/s cold",
            "mode": mode,
            "speed": speed,
            "k": 0.0,
            "branch": None,
            "start": "guess",
            "committed": _first_guess(load_gait(STUDY / "gaits" / f"{mode}_{speed}.npz"))["criterion"],
        }
        for mode, speed in COLD
    ]
    if which == "cold":
        return out
    config = json.loads((STUDY / "config.json").read_text())
    branches = {c["name"]: c.get("branch") for c in config["chains"]}
    with open(STUDY / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for scan in SCANS:
        mine = [
            r
            for r in rows
            if r["chain"] == scan and r["status"] == "converged" and r["start"].startswith(REBUILT_STARTS)
        ]
        for r in mine[:PER_SCAN]:
            out.append(
                {
                    "name": f"{scan} k {float(r['stiffness']):g}",
                    "mode": r["mode"],
                    "speed": float(r["speed"]),
                    "k": float(r["stiffness"]),
                    "branch": branches[scan],
                    "start": r["start"],
                    "chain": scan,
                    "committed": float(r["criterion"]),
                }
            )
    return out


#: The row starts the probe rebuilds (a default start's, a committed neighbour's); rows of other starts
#: (a seed chain's optimum, the bound-arm optimum, the second round's branch swap) are left out.
REBUILT_STARTS = ("guess", "sobol", "warm")


def _first_guess(gait) -> dict:
    """The start record of a committed gait's first default-guess start (a cold point's first start)."""
    return next(s for s in gait.meta.solver["starts"] if s["label"].startswith("guess"))


def solve_point(point: dict, method: str) -> dict:
    """Solve one point from its start (in this process) and return its record."""
    import numpy as np

    from armswing_mj.optim.passive_arms import arm_swing
    from armswing_mj.optim.pipeline import DEFAULT_STARTS, ProblemSpec, solve_start
    from armswing_mj.optim.starts import guess_starts, warm_starts
    from armswing_mj.robot.arms import ArmConfig
    from armswing_mj.robot.params import problem_limits

    spec = ProblemSpec(ArmConfig(point["mode"], point["k"]), point["speed"], limits=problem_limits("paper"))
    problem = spec.build()
    if point["start"] == "guess":  # a cold point: the first default start
        start = guess_starts(problem, 1)[0]
    elif point["start"].startswith(("guess", "sobol")):  # a scan's row started from a default start
        start = next(
            s for s in guess_starts(problem, DEFAULT_STARTS, branch=point["branch"]) if s.label == point["start"]
        )
    else:
        m = re.fullmatch(r"warm ([\d.]+) m/s, k ([\d.e+-]+)(, arms (opposite|in phase))?", point["start"])
        if m is None:
            raise ValueError(f"{point['name']}: start {point['start']!r} is not a committed warm start")
        gait = _gait_of(point["chain"], float(m[2]))
        start = next(s for s in warm_starts(problem, gait, branch=point["branch"]) if s.label == point["start"])
    began = time.perf_counter()
    result = solve_start(spec, start, method=method)
    branch = "-"
    if problem.layout.arms.has_shoulders:
        branch = arm_swing(result.evaluation.motion.qpos[:, problem.biped.arm_dofs])[1]
    return {
        "name": point["name"],
        "status": result.status.value,
        "criterion": result.criterion,
        "branch": branch,
        "iterations": result.iterations,
        "seconds": time.perf_counter() - began,
        "max_violation": result.max_violation,
        "x": np.asarray(result.x).tolist(),
    }


def _gait_of(chain: str, k: float):
    """The committed gait of a chain's row at stiffness k (its results.csv names the file)."""
    from armswing_mj.robot.gaitfile import load_gait

    with open(STUDY / "results.csv", newline="") as f:
        for r in csv.DictReader(f):
            if r["chain"] == chain and float(r["stiffness"]) == k and r["gait_file"]:
                return load_gait(ROOT / r["gait_file"])
    raise ValueError(f"no committed gait of chain {chain!r} at k = {k:g}")


def worker(args) -> None:
    """Solve the points named on stdin (JSON lines), one record a line on stdout."""
    from armswing_mj.study.machine import machine, machine_text

    print(json.dumps({"machine": machine_text(machine())}), flush=True)
    for line in sys.stdin:
        print(json.dumps(solve_point(json.loads(line), args.method)), flush=True)


def table(
    todo: list[dict], results: dict[str, dict[str, dict]], names: list[str], method: str, rtol: float
) -> list[str]:
    """The probe's table: a line a point (C, branch and iterations under each setting, the committed C,
    same or DIFFERENT) and a last line counting the points that agree under every setting."""
    lines = [
        f"method {method}; same: converged, C within {rtol:g} relative and the same branch in every column",
        f"{'point':28s} {'committed C':>12s} "
        + " ".join(f"{'C ' + n:>13s} {'branch':>8s} {'it':>5s}" for n in names)
        + "  verdict",
    ]
    agree = 0
    for pt in todo:
        recs = [results[n][pt["name"]] for n in names]
        ref = recs[0]
        same = all(r["status"] == "converged" for r in recs) and all(
            abs(r["criterion"] - ref["criterion"]) <= rtol * abs(ref["criterion"]) and r["branch"] == ref["branch"]
            for r in recs[1:]
        )
        agree += same
        cells = " ".join(
            f"{r['criterion']:13.6f} {r['branch']:>8s} {r['iterations']:5d}"
            + ("" if r["status"] == "converged" else "*")
            for r in recs
        )
        lines.append(f"{pt['name']:28s} {pt['committed']:12.6f} {cells}  {'same' if same else 'DIFFERENT'}")
    lines.append(f"{agree} of {len(todo)} points the same under every setting (* not converged)")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--method", choices=("slsqp", "ipopt"), default="ipopt")
    parser.add_argument("--points", choices=("cold", "all"), default="all")
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument(
        "--python",
        action="append",
        default=[],
        metavar="PATH",
        help="another interpreter (another CasADi release): one more column",
    )
    parser.add_argument("--json", type=pathlib.Path, help="also write every record to this file")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return worker(args)
    todo = points(args.points)
    columns = [(name, sys.executable, env) for name, env in SETTINGS.items()]
    columns += [(pathlib.Path(p).parent.parent.name or p, p, {}) for p in args.python]
    for _, exe, _ in columns[2:]:
        if not os.access(exe, os.X_OK):
            raise SystemExit(f"--python: expected an executable interpreter; got {exe!r}")
    procs = []
    for name, exe, extra in columns:
        env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(ROOT), **extra)
        p = subprocess.Popen(
            [exe, str(pathlib.Path(__file__).resolve()), "--worker", "--method", args.method],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
            text=True,
        )
        p.stdin.write("".join(json.dumps(pt) + "\n" for pt in todo))
        p.stdin.close()
        procs.append((name, p))
    results: dict[str, dict[str, dict]] = {}
    for name, p in procs:
        lines = [json.loads(line) for line in p.stdout]
        if p.wait() != 0 or not lines:
            raise SystemExit(f"the {name} worker failed (exit {p.returncode})")
        extra = dict(next(c[2] for c in columns if c[0] == name))
        print(f"{name}: {lines[0]['machine']}" + "".join(f", {k}={v}" for k, v in extra.items()))
        results[name] = {r["name"]: r for r in lines[1:]}
    names = [c[0] for c in columns]
    print()
    print("\n".join(table(todo, results, names, args.method, args.rtol)))
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
