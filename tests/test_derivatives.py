"""Exact derivatives: the CasADi transcription's step obeys MuJoCo's laws, and its Jacobian is the
derivative of it (central differences of the same functions, per constraint group)."""

import pathlib
import zlib

import casadi as ca
import mujoco
import numpy as np
import pytest

from armswing_mj.optim.derivatives import ExactDerivatives, Family, free_split
from armswing_mj.optim.evaluation import evaluate, judge
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.symbolic import SymbolicBiped
from armswing_mj.optim.transcription import parameter_values
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.biped import Biped
from armswing_mj.robot.gaitfile import load_gait

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"

#: margin of the feasible test points inside every inequality (scaled units)
INTERIOR = 1e-3
#: (label, mode, committed gait to start from, fixed stiffness, free stiffness)
CASES = [
    ("bound", "bound", "bound_1.0", 0.0, False),
    ("active", "active", "active_1.0", 0.0, False),
    ("active free k", "active", "active_1.0", 0.0, True),
    ("passive", "passive", "passive_1.0", 0.0, False),
    ("passive free k", "passive", "passive_1.0", 0.0, True),
]


def _problem(mode, k, free):
    return GaitProblem(ArmConfig(mode, k, free), 1.0)


def _anchor(problem, gait_name, rng):
    meta = load_gait(GAITS / f"{gait_name}.npz").meta
    values = dict(zip(meta.variable_names, meta.variables))
    values["stiffness"] = 2.0 + 3.0 * rng.random()
    return np.array([values[n] for n in problem.layout.names])


def _perturb(problem, x, rng, scale):
    lo, hi = problem.layout.bounds()
    return np.clip(x + scale * rng.normal(size=x.size) * np.maximum(0.05, 0.1 * np.abs(x)), lo, hi)


#: A projection needs feasibility, not the nearest point: rows held to 1e-9 (the equalities to the rows'
#: 1e-6 and far inside INTERIOR), optimality loose; and at most 80 iterations (the max_iter above): the
#: projections that converge take 20-55, one that does not took 300 in 55 s (passive arms, restoration).
PROJECTION_TOLERANCES = {
    "ipopt.tol": 1e-2,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.dual_inf_tol": 1e3,
    "ipopt.compl_inf_tol": 1e-2,
}
#: Projections tried for the 10 feasible points at most.
MAX_PROJECTIONS = 100


def _projection(exact):
    """IPOPT (limited-memory Hessian: the exact one of every constraint takes longer to build than the
    projections take) on min |x - target|^2 over the bounds and the rows tightened by INTERIOR; p is the
    problem's parameters then the target."""
    tr = exact.compiled.transcription
    target = ca.MX.sym("target", exact.problem.size)
    nlp = {
        "x": tr.x,
        "p": ca.vertcat(tr.p, target),
        "f": ca.sumsqr(tr.x - target),
        "g": ca.vertcat(tr.inequalities, tr.equalities),
    }
    solver = ca.nlpsol(
        "projection",
        "ipopt",
        nlp,
        {
            "expand": True,
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": 80,
            "ipopt.hessian_approximation": "limited-memory",
            **PROJECTION_TOLERANCES,
        },
    )
    lo, hi = exact.problem.layout.bounds()
    lbg = np.concatenate([np.full(exact.n_ineq, INTERIOR), np.zeros(exact.n_eq)])
    ubg = np.concatenate([np.full(exact.n_ineq, np.inf), np.zeros(exact.n_eq)])
    p = parameter_values(exact.problem)

    def project(x):
        result = solver(x0=x, p=np.concatenate([p, x]), lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
        return np.clip(np.array(result["x"]).ravel(), lo, hi) if solver.stats()["success"] else None

    return project


def _points(problem, gait_name, seed):
    """10 feasible points and 10 infeasible ones (large perturbations of an optimum whose loops
    close: out of reach the step is not defined, its velocities come from singular loop equations).

    A feasible point is a perturbation of the optimum projected (least distance) on the set where
    every inequality holds with a margin INTERIOR: on the feasible set's boundary the Appendix A
    choice of r2x switches between its branches (r2x_opt meets a cone), a kink of the torques
    where no derivative exists; inside the margin the friction clamp is inactive."""
    rng = np.random.default_rng(seed)
    x_star = _anchor(problem, gait_name, rng)
    exact = ExactDerivatives(problem)
    feasible, infeasible = [], []
    while len(infeasible) < 10:
        x = _perturb(problem, x_star, rng, 0.5)
        ev = evaluate(problem, x)
        if ev.violation() > 1e-3 and ev.motion.reach.min() >= 0:
            infeasible.append(x)
    project = _projection(exact)
    attempts = 0
    # a projection converges or not by the machine's rounding (docs/reproducibility.md): 10 of the first
    # 10-13 did on one machine; the loop stops at 10, and a point counts only if MuJoCo's rows agree
    while len(feasible) < 10 and attempts < MAX_PROJECTIONS:
        attempts += 1
        x = project(_perturb(problem, x_star, rng, 0.1))
        if x is not None and evaluate(problem, x).violation() <= 1e-6:
            feasible.append(x)
    assert len(feasible) == 10, f"only {len(feasible)} feasible projections in {attempts} attempts"
    return feasible, infeasible


def _central(exact, x, h=1e-6):
    n = x.size
    cols = []
    for i in range(n):
        step = h * max(1.0, abs(x[i]))
        up, down = x.copy(), x.copy()
        up[i] += step
        down[i] -= step
        (cu, *gu), (cd, *gd) = exact.values(up), exact.values(down)
        cols.append((np.concatenate([[cu], *gu]) - np.concatenate([[cd], *gd])) / (2 * step))
    return np.array(cols).T


def _clamped_samples(problem, x):
    """(DS samples where the friction clamp moves r2x off its unconstrained optimum, samples where it
    does not): the clamp puts Appendix A's r2x on a cone's edge, a friction row at 0 (or, with no
    admissible r2x, below it); the unconstrained optimum meets an edge on a set of measure zero."""
    ev = evaluate(problem, x)
    rows = ev.constraints[dict(ev.groups)["friction_ds"]].reshape(6, problem.n_ds)[[1, 2, 4, 5]]
    moved = rows.min(axis=0) <= 1e-9
    return int(moved.sum()), int((~moved).sum())


@pytest.mark.slow
@pytest.mark.parametrize("label, mode, gait_name, k, free", CASES, ids=[c[0] for c in CASES])
def test_jacobian_is_central_differences_per_group(label, mode, gait_name, k, free):
    problem = _problem(mode, k, free)
    exact = ExactDerivatives(problem)
    feasible, infeasible = _points(problem, gait_name, seed=zlib.crc32(label.encode()))
    clamped = free_r2x = 0
    for kind, points in (("feasible", feasible), ("infeasible", infeasible)):
        for x in points:
            ev = evaluate(problem, x)
            assert (ev.violation() <= 1e-6) == (kind == "feasible")
            dc, dg, dh = exact.jacobian(x)
            analytic = np.vstack([dc[None], dg, dh])
            numeric = _central(exact, x)
            rows = [("criterion", slice(0, 1))] + [(g, slice(s.start + 1, s.stop + 1)) for g, s in ev.groups]
            if dh.size:
                rows.append(("arm_periodicity", slice(1 + dg.shape[0], analytic.shape[0])))
            for group, s in rows:
                if s.stop == s.start:
                    continue
                scale = max(1.0, np.abs(analytic[s]).max())
                error = np.abs(analytic[s] - numeric[s]).max() / scale
                assert error < 1e-5, f"{label}, {kind} point, group {group}: relative error {error:.2e}"
            a, b = _clamped_samples(problem, x)
            clamped, free_r2x = clamped + a, free_r2x + b
    assert clamped > 0 and free_r2x > 0, (
        "the points must include DS samples with the friction clamp active and inactive"
    )


@pytest.mark.parametrize("label, mode, gait_name, k, free", CASES, ids=[c[0] for c in CASES])
def test_transcription_step_obeys_mujocos_laws_and_its_rows_are_mujocos(label, mode, gait_name, k, free):
    """At an optimum and at perturbations of it (loops closed), the transcription's step keeps its
    contacts, solves eq. 1 (mj_inverse) and eq. 5 (mj_fullM) and repeats after the leg swap, by MuJoCo's
    read-outs (robot/laws.py, to its tolerances; passive arms repeat only where eq. 10's rows hold, so
    their periodicity is the rows' to judge); every row group's worst violation computed from MuJoCo's
    read-outs is the transcription's (1e-8 scaled, rounding), and so is C (1e-9 relative)."""
    problem = _problem(mode, k, free)
    rng = np.random.default_rng(1)
    x_star = _anchor(problem, gait_name, rng)
    points = [x_star]
    while len(points) < 6:  # perturbed, with closed loops (out of reach the loop equations are singular)
        x = _perturb(problem, x_star, rng, 0.3)
        if evaluate(problem, x).motion.reach.min() >= 0:
            points.append(x)
    for x in points:
        ev = evaluate(problem, x)
        laws = judge(problem, ev)
        failed = laws.failed()
        if mode == "passive":
            failed = {k: v for k, v in failed.items() if not k.startswith("periodicity")}
        assert not failed
        assert laws.criterion == pytest.approx(ev.criterion, rel=1e-9)
        rows = ev.violations_by_group()
        for group, violation in laws.violations.items():
            assert violation == pytest.approx(rows[group], abs=1e-8), group


@pytest.mark.parametrize("label, mode, gait_name, k, free", CASES[::2], ids=[c[0] for c in CASES[::2]])
def test_a_free_split_at_appendix_a_is_the_problem_and_elsewhere_no_lower(label, mode, gait_name, k, free):
    """The free-split transcription (r2x of each DS sample a variable, IPOPT's problem) with r2x set to
    Appendix A's choice gives the criterion and every row of the problem (1e-9); with r2x moved off it,
    the criterion never drops (Appendix A's r2x is the per-sample least torque norm inside the friction
    cones, and Simpson's weights are positive) whenever the moved r2x stays inside those cones."""
    problem = _problem(mode, k, free)
    exact = ExactDerivatives(problem)
    tr = free_split(Family.of(problem))
    fn = ca.Function("free", [tr.x, tr.split, tr.p], [tr.criterion, tr.inequalities, tr.equalities])
    appendix_a = ca.Function("appendix_a", [tr.x, tr.p], [tr.appendix_a])
    p = parameter_values(problem)
    rng = np.random.default_rng(3)
    x_star = _anchor(problem, gait_name, rng)
    n_ds = problem.n_ds
    cones = dict(evaluate(problem, x_star).groups)["friction_ds"]
    moved = 0
    for x in [x_star] + [_perturb(problem, x_star, rng, 0.1) for _ in range(3)]:
        r = np.array(appendix_a(x, p)).ravel()
        assert r.shape == (n_ds,)
        c, g, h = (np.array(v).ravel() for v in fn(x, r, p))
        c0, g0, h0 = exact.values(x)
        assert c[0] == pytest.approx(c0, rel=1e-9)
        assert np.abs(g - g0).max() <= 1e-9 * max(1.0, np.abs(g0).max())
        assert np.abs(h - h0).max(initial=0.0) <= 1e-9
        for _ in range(20):
            r_off = r + rng.normal(size=n_ds) * 0.02 * problem.weight
            c_off, g_off, _ = (np.array(v).ravel() for v in fn(x, r_off, p))
            if g_off[cones].min() >= 0 and g0[cones].min() >= 0:
                moved += 1
                assert c_off[0] >= c0 * (1 - 1e-12)
    assert moved > 0, "some moved r2x must stay inside the friction cones"


@pytest.mark.parametrize("label, mode, gait_name, k, free", CASES[::2], ids=[c[0] for c in CASES[::2]])
def test_ranged_rows_are_the_two_sided_limits(label, mode, gait_name, k, free):
    """Each pair of rows the transcription names (torque, joint rate, joint range: e - lo >= 0 and
    hi - e >= 0, scaled) sums to its width at any point (the law that lets IPOPT take the pair as one
    row 0 <= a <= width), to 1e-12 of the width (rounding of one subtraction): so the ranged rows'
    worst violation is the one-sided rows' to 1e-12. The ranged rows are the kept rows themselves, and the pairs cover the three
    limit groups (at least one torque, rate and range row each sample)."""
    problem = _problem(mode, k, free)
    tr = free_split(Family.of(problem))
    rows, upper = tr.ranged()
    fn = ca.Function("rows", [tr.x, tr.split, tr.p], [tr.inequalities, rows])
    p = parameter_values(problem)
    rng = np.random.default_rng(5)
    x_star = _anchor(problem, gait_name, rng)
    n_samples = problem.n_ds + problem.n_ss
    assert len(tr.pairs) == 3
    assert sum(w.size for _, w in tr.pairs) >= 3 * n_samples
    assert rows.numel() == tr.n_ineq - sum(w.size for _, w in tr.pairs)
    assert np.all(upper[np.isfinite(upper)] > 0)
    points = [x_star]
    while len(points) < 4:  # loops that close: out of reach the torques are 1e21 and a + b is rounding
        x = _perturb(problem, x_star, rng, 0.5)
        if evaluate(problem, x).motion.reach.min() >= 0:
            points.append(x)
    for x in points:
        r = rng.normal(size=problem.n_ds) * problem.weight
        g, kept = (np.array(v).ravel() for v in fn(x, r, p))
        for offset, widths in tr.pairs:
            a, b = g[offset : offset + widths.size], g[offset + widths.size : offset + 2 * widths.size]
            np.testing.assert_allclose(a + b, widths, rtol=0, atol=1e-12 * max(1.0, widths.max()))
        keep = np.ones(g.size, bool)
        for offset, widths in tr.pairs:
            keep[offset + widths.size : offset + 2 * widths.size] = False
        np.testing.assert_array_equal(kept, g[keep])
        one_sided = np.maximum(-g, 0).max()
        ranged = max(np.maximum(-kept, 0).max(), np.maximum(kept - upper, 0).max())
        assert ranged == pytest.approx(one_sided, rel=0, abs=1e-12)


@pytest.mark.parametrize("mode, k", [("bound", 0.0), ("active", 4.8), ("passive", 120.0)])
def test_symbolic_inverse_dynamics_is_mj_inverse(mode, k):
    """Newton-Euler projection of the transcription = qfrc_inverse at random states (1e-10 N m)."""
    problem = GaitProblem(ArmConfig(mode, k), 1.0)
    sym = SymbolicBiped(problem)
    biped = Biped(ArmConfig(mode, k))
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, qd, qdd = rng.normal(size=(3, biped.nv)) * [[0.5], [2.0], [10.0]]
        d = biped.data
        d.qpos[:], d.qvel[:], d.qacc[:] = q, qd, qdd
        mujoco.mj_inverse(biped.model, d)
        got = np.array(sym.lhs_fn(q, qd, qdd, k)).ravel()
        assert np.abs(got - d.qfrc_inverse).max() < 1e-10 * max(1.0, np.abs(d.qfrc_inverse).max())
        assert np.allclose(np.array(sym.mass_fn(q)), biped.mass_matrix(q), atol=1e-12)
