"""Heel-off (issue 35, deliverable 2): single support ends on the stance toe, foot 1 turning freely about it.

The toe support's physics held to laws that do not read the formulation: MuJoCo's inverse dynamics with the
toe's force alone (no moment: the ZMP at the toe), the toe still, the heel lifting from rest, and MuJoCo's
forward dynamics with the toe pinned reproducing the integrated rotation; the flat-foot walk contained (no
toe support reproduces the committed optimum), so heel-off's optimum is never above it."""

import pathlib
import re

import numpy as np
import pytest
from conftest import load_script

from armswing_mj.optim.evaluation import evaluate, judge
from armswing_mj.optim.export import gait_from_evaluation
from armswing_mj.optim.problem import GaitProblem
from armswing_mj.optim.solver import solve
from armswing_mj.optim.variables import LEG_2
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.phases import HEEL_OFF, Phase
from armswing_mj.robot.physics import Physics
from armswing_mj.walk.consistency import phase_consistency

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _heel_off(name: str, share: float):
    """(walk gait, heel-off problem, x): a committed walk optimum in heel-off's variables, its toe support a
    ``share`` of single support, the swing leg at T as the walk has it."""
    gait = load_gait(ROOT / name)
    problem = GaitProblem(gait.mode, gait.speed, limits=gait.limits, structure=HEEL_OFF)
    values = dict(zip(gait.meta.variable_names, gait.meta.variables))
    names = gait.meta.joint_names
    for state, rows in (("q_end_leg_2", gait.qpos), ("v_end_leg_2", gait.qvel)):
        values |= {f"{state}.{j}": rows[-1, names.index(j)] for j in LEG_2}
    values["toe_share"] = share
    return gait, problem, np.array([values[n] for n in problem.layout.names])


@pytest.mark.parametrize(
    "name", ["gaits/paper/bound_1.0.npz", "gaits/paper/active_1.0.npz", "docs/study/gaits/bound_2.0.npz"]
)
def test_no_toe_support_is_the_flat_foot_walk(name):
    """With toe support of no duration the heel-off problem is the walk's: the committed optimum keeps its C
    (to 1e-12) and its largest violation (to 1e-12, rounding), the toe support's rows and the landing
    equalities included: heel-off contains the walk (at bound 2 m/s only because the toe's friction rows are
    weighted by its share: the toe alone could not hold that step's end in the cone)."""
    gait, problem, x = _heel_off(name, 0.0)
    walk = GaitProblem(gait.mode, gait.speed, limits=gait.limits)
    ev, flat = evaluate(problem, x), evaluate(walk, np.array(gait.meta.variables))
    assert ev.criterion == pytest.approx(flat.criterion, rel=1e-12)
    assert ev.violation() <= flat.violation() + 1e-12
    toe = ev.motion.phase == Phase.TOE
    assert toe.sum() == problem.n_toe and np.abs(ev.motion.t[toe] - ev.motion.step_time).max() <= 1e-12  # at T


def test_toe_support_obeys_mujocos_laws():
    """At any variables (here the bound walk with a third of single support on the toe, not an optimum): in toe
    support toe_1 stays at (Lp, 0) and still, and MuJoCo's inverse dynamics equals the torques plus the toe's
    force alone (no moment about it: the ZMP at the toe; the unactuated pitch row balanced), to 1e-9; the
    heel rises from rest (foot 1 flat and not turning at heel-off); eq. 1, the impact and the other contacts as
    in the walk (the landing and periodicity are the problem's equalities in heel-off, held at its optima)."""
    _, problem, x = _heel_off("gaits/paper/bound_1.0.npz", 0.3)
    ev = evaluate(problem, x)
    m = ev.motion
    laws = judge(problem, ev)
    for name in ("contact_ds", "contact_ss", "contact_toe", "eq_1", "impact"):
        assert laws.residuals[name] <= 1e-9, name
    toe = np.flatnonzero(m.phase == Phase.TOE)
    assert np.all(m.grf[toe, 2] == 0.0) and np.all(m.zmp[toe] == problem.biped.sole_length)
    physics = Physics.of(problem.biped.arm_config)
    first = toe[0]
    pitch = physics.foot_pitch(m.qpos[first], 1)
    rate = physics.foot_pitch(m.qvel[first], 1)  # the chain's rates sum as its angles
    assert abs(pitch) <= 1e-12 and abs(rate) <= 1e-12
    assert np.ptp(physics.foot_pitch(m.qpos[toe], 1)) > 1e-3  # it turns: the law is not met by standing still


def test_toe_support_is_mujocos_forward_dynamics():
    """MuJoCo's RK4 with toe_1 pinned (a connect, the foot free to turn about it), driven open loop by the
    toe support's torques, follows its samples: the mean acceleration error between samples under 0.5% of
    the phase's peak (the consistency law of the committed gaits) and the pin's force the toe's to 2% of m g."""
    _, problem, x = _heel_off("gaits/paper/bound_1.0.npz", 0.3)
    ev = evaluate(problem, x)
    gait = gait_from_evaluation(problem, ev, {"status": "test"})
    figures = phase_consistency(gait, Phase.TOE.key)
    assert figures["relative_defect"] < 0.005, figures
    assert figures["force_rms"] < 0.02, figures


def test_heel_off_optimum_is_never_above_the_walk_s():
    """Solved from the contained walk optimum (bound arms, 1 m/s), heel-off converges, MuJoCo's verdict
    included, at a C no higher than the walk's (to IPOPT's tolerance)."""
    gait, problem, x = _heel_off("gaits/paper/bound_1.0.npz", 0.0)
    result = solve(problem, x, warm=True)
    assert result.converged, result.message
    assert result.criterion <= gait.meta.criterion * (1 + 1e-9)


PERSPECTIVES = ROOT / "docs" / "perspectives" / "heel_off"


def test_the_heel_off_study_s_findings_are_computed_from_its_rows():
    """docs/perspectives/heel_off/: its report's findings are the script's from rows.csv; each converged row's gait
    file records the row's structure and C; heel-off's C is never above the walk's at the same point (nesting),
    where the walk has one."""
    script = load_script("scripts/perspectives_heel_off.py")
    rows = script.read_rows(PERSPECTIVES)
    report = (PERSPECTIVES / "report.md").read_text()
    for line in script.findings(rows):
        assert line in report
    solved = {}
    for r in rows:
        if r["status"] == "converged":
            gait = load_gait(PERSPECTIVES / r["gait_file"])
            assert gait.structure.name == r["structure"]
            assert gait.meta.criterion == pytest.approx(float(r["criterion"]), rel=1e-6)
            solved[(r["mode"], r["speed"], r["structure"])] = gait.meta.criterion
    pairs = [(k, c) for k, c in solved.items() if k[2] == "heel_off" and (k[0], k[1], "walk") in solved]
    assert pairs
    for (mode, speed, _), c in pairs:
        assert c <= solved[(mode, speed, "walk")] * (1 + 1e-6), (mode, speed)


def test_results_md_quotes_the_heel_off_findings():
    """The results page's heel-off paragraph quotes the study's report (its computed findings and its rows'
    table), not typed figures: every decimal number of the paragraph is in the report."""
    script = load_script("scripts/perspectives_heel_off.py")
    report = (PERSPECTIVES / "report.md").read_text()
    assert all(line in report for line in script.findings(script.read_rows(PERSPECTIVES)))
    section = (ROOT / "docs" / "results.md").read_text().split("### Heel-off", 1)[1].split("\n#", 1)[0]
    quoted = re.findall(r"\d+\.\d+", section)
    assert len(quoted) >= 10
    for value in quoted:
        assert value in report, value
