"""Speed of the optimiser, as ratios against references measured in the same run.

1. One evaluation of the transcription (criterion and every constraint, 42 samples) against
   the 42 ``mj_inverse`` calls (goal: ratio <= 10), and the verdict's cost: the step at its samples
   and MuJoCo's laws there (:func:`armswing_mj.optim.evaluation.evaluate`, ``judge``).
2. One exact Jacobian against one evaluation (goal: ratio <= 3), both evaluations.
   Both against the 42 ``mj_inverse`` calls too (the compiled formulation's goals: <= 3 and <= 10).
3. Cold solve of the 1 m/s active gait from the default guess, one start (goal <= 5 s), and
   the default multi-start; warm solve from the 0.9 m/s optimum, as it is and with its arms
   re-seeded on the other branch (goal <= 1 s; C equal to the cold one within 0.1%).
4. The same cold solve with forward differences of the evaluation (the earlier solver's
   derivatives) against the exact-derivative one (goal: speed-up >= 10x), with the C of each.
5. SLSQP against IPOPT (exact Hessian), cold, one start.
6. The first three default starts of the default study's cold points (bound and active arms at
   0.7 m/s, the ``paper`` problem: the arm seeds, or the guess and two Sobol starts) with each method: iterations, seconds and C per start, the median per method,
   IPOPT's time split between the problem's functions (Hessian of the Lagrangian, Jacobian) and the
   rest (its own linear algebra); and the wall time and C of the plain ``armswing optimize --mode active
   --speed 1.0`` (IPOPT, 8 starts and the second round) against the previous default (SLSQP, 3
   starts: ``--method slsqp --starts 3``; the second round, which came with the Sobol starts, runs for both) (the issue's goals: <= 100 iterations and <= 1 s a start;
   <= 3 s for the command, >= 10x faster).

7. IPOPT on the family's compiled C against CasADi's virtual machine (``--compiled``, alone; it builds the
   active family's library first if the cache lacks it, about 2 minutes).

Run: ``python benchmarks/bench_optimize.py`` (about 4 minutes on 2 cores for 1-5, 6 about 6 more);
``--cold`` runs 6 alone. Solves on both problem variants:
``margins`` is the problem the earlier solver was measured on.
"""

import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import mujoco
import numpy as np

from armswing_mj.optim.derivatives import ExactDerivatives, Family, compiled
from armswing_mj.optim.evaluation import evaluate, judge
from armswing_mj.optim.export import gait_from_result
from armswing_mj.optim.guess import initial_guess
from armswing_mj.optim.pipeline import Multistart, ProblemSpec, optimize, solve_start
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.starts import Start, guess_starts
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.params import problem_limits


class ForwardDifferences:
    """The earlier solver's derivatives: one-sided differences of the evaluation."""

    def __init__(self, problem: GaitProblem, step: float = 1e-6):
        self.problem, self.step = problem, step
        ev = evaluate(problem, initial_guess(problem.biped, problem.layout, problem.speed))
        self.n_ineq, self.n_eq = ev.constraints.size, ev.equalities.size

    def values(self, x):
        ev = evaluate(self.problem, x)
        return ev.criterion, ev.constraints, ev.equalities

    def jacobian(self, x):
        c0, g0, h0 = self.values(x)
        f0 = np.concatenate([[c0], g0, h0])
        jac = np.empty((f0.size, x.size))
        for i in range(x.size):
            h = self.step * max(1.0, abs(x[i]))
            xi = x.copy()
            xi[i] += h
            c, g, e = self.values(xi)
            jac[:, i] = (np.concatenate([[c], g, e]) - f0) / h
        return jac[0], jac[1 : 1 + self.n_ineq], jac[1 + self.n_ineq :]


def per_call(fn, repeat: int) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - start) / repeat


def report(label, result):
    print(
        f"  {label:40s} {result.status.value:10s} C {result.criterion:8.2f}  iterations {result.iterations:4d}  "
        f"evaluations {result.evaluations:5d}  {result.seconds:6.2f} s"
    )
    return result


def main() -> None:
    problem = GaitProblem("active", 1.0)
    start = time.perf_counter()
    compiled(Family.of(problem))
    print(f"transcription of the active family built in {time.perf_counter() - start:.2f} s (once per process)")
    exact = ExactDerivatives(problem)
    x = initial_guess(problem.biped, problem.layout, 1.0)
    motion = evaluate(problem, x).motion
    m, d = problem.biped.model, problem.biped.data
    n = len(motion.t)

    def inverse_calls():
        for i in range(n):
            d.qpos[:], d.qvel[:], d.qacc[:] = motion.qpos[i], motion.qvel[i], motion.qacc[i]
            mujoco.mj_inverse(m, d)

    t_inv = per_call(inverse_calls, 200)
    t_eval = per_call(lambda: exact.values(x), 200)
    t_mj = per_call(lambda: judge(problem, evaluate(problem, x)), 50)
    t_jac = per_call(lambda: exact.jacobian(x), 30)
    print(
        f"{n} mj_inverse calls {t_inv * 1e3:.3f} ms; transcription evaluation {t_eval * 1e3:.3f} ms "
        f"(ratio {t_eval / t_inv:.2f}, goal <= 10); the verdict (samples and MuJoCo's laws) "
        f"{t_mj * 1e3:.2f} ms (ratio {t_mj / t_inv:.1f})"
    )
    print(f"exact Jacobian {t_jac * 1e3:.2f} ms: {t_jac / t_eval:.1f}x the transcription evaluation")
    print(
        f"against the {n} mj_inverse calls: evaluation {t_eval / t_inv:.2f}x (goal <= 3), Jacobian "
        f"{t_jac / t_inv:.1f}x (goal <= 10)"
    )

    for variant in ("margins", "paper"):
        print(f"solves, active arms, 1 m/s, {variant} problem:")
        spec = ProblemSpec("active", 1.0, limits=problem_limits(variant))
        guess = guess_starts(spec.build(), 1)[0]
        cold = report(f"cold, one start ({guess.label!r}), SLSQP", solve_start(spec, guess, method="slsqp"))
        ipopt = report("cold, the same start, IPOPT", solve_start(spec, guess, method="ipopt"))
        multi = report(
            "cold, default multi-start (1 worker, IPOPT)",
            optimize(Multistart(arms="active", speed=1.0, problem=variant))[1],
        )
        p09, r09 = optimize(Multistart(arms="active", speed=0.9, problem=variant))
        report("0.9 m/s, default multi-start", r09)
        warm = report(
            "warm from the 0.9 m/s optimum",
            optimize(
                Multistart(arms="active", speed=1.0, problem=variant, starts=0, warm=[gait_from_result(p09, r09)])
            )[1],
        )
        for s in warm.starts:
            print(f"    start {s['label']:36s} C {s['criterion']:8.2f}  {s['iterations']:4d} it  {s['seconds']:5.2f} s")
        print(
            f"  warm against the multi-start cold: C differs by {abs(warm.criterion / multi.criterion - 1):.2e} "
            "(goal <= 1e-3)"
        )
        print(
            f"  cold one start {cold.seconds:.2f} s (goal <= 5 s); warm, as it is: {warm.starts[0]['seconds']:.2f} s, "
            f"with its arm re-seed: {warm.seconds:.2f} s (goal <= 1 s); IPOPT / SLSQP time "
            f"{ipopt.seconds / cold.seconds:.2f}, C {ipopt.criterion:.2f} vs {cold.criterion:.2f}"
        )
    fd = report(f"cold, one start, forward differences ({variant})", _fd_solve(spec, guess))
    print(
        f"  exact derivatives against forward differences: speed-up {fd.seconds / cold.seconds:.1f}x "
        f"(goal >= 10x); C {cold.criterion:.2f} vs {fd.criterion:.2f}"
    )


def cold_starts() -> None:
    """Section 6: the default study's cold points, every default start, both methods."""
    from armswing_mj.optim import solver as solver_module

    print("cold starts of the default study's cold points (paper problem), the first three default starts:")
    stats = {"slsqp": [], "ipopt": []}
    for mode in ("bound", "active"):
        spec = ProblemSpec(mode, 0.7, limits=problem_limits("paper"))
        problem = spec.build()
        for start in guess_starts(problem, 3):
            for method, results in stats.items():
                r = solve_start(spec, start, method=method)
                results.append(r)
                line = (
                    f"  {mode} 0.7 m/s {start.label!r:26s} {method:5s} {r.status.value:14s} C {r.criterion:9.3f}  "
                    f"{r.iterations:5d} it  {r.seconds:6.2f} s  {1e3 * r.seconds / max(r.iterations, 1):5.1f} ms/it"
                )
                if method == "ipopt":
                    family = Family.of(problem)
                    st = solver_module._ipopt(family, solver_module.MAX_ITERATIONS, 1e-9, False).solver.stats()
                    rest = r.seconds - sum(v for k, v in st.items() if k.startswith("t_wall_nlp"))
                    line += (
                        f"  (Hessian {st['t_wall_nlp_hess_l']:.2f} s, Jacobian {st['t_wall_nlp_jac_g']:.2f} s, "
                        f"the rest, IPOPT's linear algebra and the MuJoCo verdict, {rest:.2f} s)"
                    )
                print(line)
    for method, runs in stats.items():
        print(
            f"  {method}: median {statistics.median(r.iterations for r in runs):.0f} iterations, "
            f"{statistics.median(r.seconds for r in runs):.2f} s a start over {len(runs)} starts "
            f"(goal <= 100 iterations, <= 1 s)"
        )
    walls = {}
    for name, extra in (("previous default", ["--method", "slsqp", "--starts", "3"]), ("default", [])):
        with tempfile.TemporaryDirectory() as out:
            began = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "armswing_mj.cli",
                    "optimize",
                    "--mode",
                    "active",
                    "--speed",
                    "1.0",
                    *extra,
                    "--out",
                    out,
                    "--quiet",
                ],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            walls[name] = time.perf_counter() - began
            gait = load_gait(pathlib.Path(out) / "active_1.0.npz")
        print(
            f"  armswing optimize --mode active --speed 1.0 {' '.join(extra):26s} ({name}): {walls[name]:.1f} s "
            f"wall, {len(gait.meta.solver['starts'])} starts, C {gait.meta.criterion:.4f}"
        )
    print(
        f"  the default against the previous default: {walls['previous default'] / walls['default']:.2f}x faster "
        "(goal <= 3 s with >= 8 starts, >= 10x)"
    )


def _fd_solve(spec: ProblemSpec, start: Start):
    """The same start solved with forward-difference derivatives (the previous solver's)."""
    from armswing_mj.optim.solver import solve

    problem = spec.build()
    return solve(problem, start.x0, method="slsqp", derivatives=ForwardDifferences(problem), label=start.label)


def compiled_against_vm() -> None:
    """Section 7: IPOPT on the family's compiled C (armswing_mj.optim.compiled) against CasADi's virtual
    machine, active arms, 1 m/s, paper problem, from the default guess: the build (C size, generation and
    gcc seconds, if the cache lacks it), the solver's set-up, Hessian and Jacobian per call, the
    Jacobian's structural non-zeros, and the whole start."""
    import os

    from armswing_mj.optim import compiled
    from armswing_mj.optim import solver as solver_module

    problem = ProblemSpec("active", 1.0, limits=problem_limits("paper")).build()
    family = Family.of(problem)
    if compiled.library(family) is None:
        built = compiled.build(family)
        print(
            f"built {built.c_bytes / 1e6:.1f} MB of C in {built.generate_seconds:.1f} s, gcc "
            f"{compiled.OPTIMIZATION} {built.compile_seconds:.0f} s"
        )
    x0 = initial_guess(problem.biped, problem.layout, 1.0)
    rows = {}
    for name, flag in (("virtual machine", "0"), ("compiled C", "1")):
        os.environ["ARMSWING_COMPILED"] = flag
        solver_module._ipopt.cache_clear()
        began = time.perf_counter()
        nlp = solver_module._ipopt(family, solver_module.MAX_ITERATIONS, 1e-9, False)
        setup = time.perf_counter() - began
        r = solver_module.solve(problem, x0, method="ipopt")
        st = nlp.solver.stats()
        nnz = nlp.solver.get_function("nlp_jac_g").sparsity_out(1).nnz()
        rows[name] = r
        print(
            f"  {name:16s} set-up {setup:5.2f} s; {r.status.value} C {r.criterion:.6f} in {r.iterations} it, "
            f"{r.seconds:.2f} s ({1e3 * r.seconds / r.iterations:.1f} ms/it); Hessian "
            f"{1e3 * st['t_wall_nlp_hess_l'] / st['n_call_nlp_hess_l']:.2f} ms a call, Jacobian "
            f"{1e3 * st['t_wall_nlp_jac_g'] / st['n_call_nlp_jac_g']:.2f} ms ({nnz} non-zeros)"
        )
    os.environ.pop("ARMSWING_COMPILED")
    solver_module._ipopt.cache_clear()
    vm, c = rows["virtual machine"], rows["compiled C"]
    print(
        f"  compiled against the virtual machine: {vm.seconds / c.seconds:.2f}x a start; C differs by "
        f"{abs(c.criterion / vm.criterion - 1):.1e}"
    )


if __name__ == "__main__":
    if "--compiled" in sys.argv[1:]:
        compiled_against_vm()
        sys.exit()
    if "--cold" not in sys.argv[1:]:
        main()
    cold_starts()
