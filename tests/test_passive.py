"""Passive arms: the pendulum of eq. 9 against MuJoCo, its integrator, and the passive optimum."""

import csv
import math
import pathlib

import mujoco
import numpy as np
import pytest

from armswing_mj.optim.passive_arms import arm_swing, resonance_order, rk4_steps
from armswing_mj.optim.variables import GaitLayout
from armswing_mj.robot import dynamics as dyn
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.biped import Biped
from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.physics import Physics
from armswing_mj.study.storage import read_table

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"


@pytest.mark.parametrize("k", [0.0, 4.8, 120.0])
def test_pendulum_equation_is_eq_9(k):
    """The shoulder-frame pendulum gives the arm accelerations of MuJoCo's arm rows of eq. 1 with no
    shoulder torque: M_aa qdd_a = -(qfrc_inverse at qdd_a = 0)_a, the shoulder's acceleration from
    mj_jacBody and mj_jacDot (1e-9 rad/s^2)."""
    biped = Biped(ArmConfig("passive", k))
    m, d, pendulum, arms = biped.model, biped.data, biped.arm, biped.passive_arms
    rng = np.random.default_rng(0)
    arm_body = m.body("arm_1").id
    for _ in range(5):
        q = 0.3 * rng.normal(size=biped.nq)
        qvel, qacc = rng.normal(size=biped.nv), 3 * rng.normal(size=biped.nv)
        qacc[arms] = 0.0
        d.qpos[:], d.qvel[:], d.qacc[:] = q, qvel, qacc
        mujoco.mj_inverse(m, d)
        expected = -np.linalg.solve(biped.mass_matrix(q)[np.ix_(arms, arms)], d.qfrc_inverse[arms])
        jac, jdot = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacBody(m, d, jac, None, arm_body)
        mujoco.mj_jacDot(m, d, jdot, None, d.xpos[arm_body], arm_body)
        shoulder = (jac @ qacc + jdot @ qvel)[[0, 2]]
        pitch = biped.qpos_index("root_pitch")
        got = pendulum.acceleration(q[arms], q[pitch], qacc[pitch], shoulder[None], k)
        assert np.allclose(got, expected, atol=1e-9)


def test_rk4_swings_a_held_arm_at_its_natural_period_and_keeps_its_energy():
    """rk4_steps (the transcription's integrator) on a held arm: the small-angle period of the spring
    pendulum (0.2%) and its energy (1e-6 relative) over 3 s in 1 ms steps."""
    pendulum = Biped("passive").arm
    k, h, n = 4.8, 1e-3, 3000

    def acceleration(_, s):
        return (-pendulum.mass * pendulum.com * pendulum.gravity * math.sin(s) - k * s) / pendulum.inertia

    s, sd = (np.array(v) for v in rk4_steps(acceleration, h, 0.05, 0.0, n))
    t = np.arange(n + 1) * h
    down = np.flatnonzero((s[:-1] > 0) & (s[1:] <= 0))
    assert np.mean(np.diff(t[down])) == pytest.approx(
        Physics.of("passive").arm.period(k), rel=2e-3
    )  # small angle 0.05 rad
    energy = (
        0.5 * pendulum.inertia * sd**2
        + pendulum.mass * pendulum.gravity * pendulum.com * (1 - np.cos(s))
        + 0.5 * k * s**2
    )
    assert np.ptp(energy) < 1e-6 * energy[0]


def test_arm_phase_relation():
    t = np.linspace(0, 1, 50)
    assert arm_swing(np.column_stack([np.sin(6 * t), -np.sin(6 * t)]))[1] == "opposite"
    assert arm_swing(np.column_stack([np.sin(6 * t), np.sin(6 * t)]))[1] == "in phase"
    assert arm_swing(np.zeros((50, 2)))[1] == "still"


def test_passive_layout_has_the_arm_start_and_optional_stiffness():
    assert GaitLayout("passive").size == 19 + 4
    assert GaitLayout(ArmConfig("passive", free=True)).size == 24
    with pytest.raises(ValueError, match="bound arms have no shoulder joint to carry a spring"):
        GaitLayout(ArmConfig("bound", free=True))


def test_passive_optimum_at_1_m_per_s():
    """k = 0: the arm rows of eq. 1 carry no torque, the arms are periodic after the swap (eq. 10),
    the swing is small, and the criterion is close to the bound-arm one (paper Sect. 4.2)."""
    gait = load_gait(GAITS / "passive_1.0.npz")
    assert gait.meta.solver["status"] == "converged" and gait.stiffness == 0.0
    biped = Biped("passive")
    lhs = dyn.inverse_dynamics(biped, gait.qpos, gait.qvel, gait.qacc)
    arms = biped.passive_arms
    assert gait.tau.shape[1] == 6
    assert np.abs(lhs[:, arms]).max() < 1e-6  # no shoulder torque, no ground reaction on the arm rows
    s, sd = gait.qpos[:, arms], gait.qvel[:, arms]
    assert np.allclose(s[-1, ::-1], s[0], atol=1e-6) and np.allclose(sd[-1, ::-1], sd[0], atol=1e-6)
    amplitude, _ = arm_swing(s)
    assert 1.0 < amplitude < 30.0
    bound = load_gait(GAITS / "bound_1.0.npz").meta.criterion
    assert gait.meta.criterion == pytest.approx(bound, rel=0.05)


def test_stiffness_findings_at_1_m_per_s():
    """From the committed optima (the scan of docs/passive/ picks k = 250 as the best of 0:250:10):
    C(passive, best k) < C(passive, 0) and C(active) <= C(passive, best k)."""
    c = {
        name: load_gait(GAITS / f"{name}.npz").meta.criterion
        for name in ("passive_1.0", "passive_1.0_k250", "active_1.0")
    }
    assert load_gait(GAITS / "passive_1.0_k250.npz").stiffness == 250.0
    assert c["passive_1.0_k250"] < c["passive_1.0"]
    assert c["active_1.0"] <= c["passive_1.0_k250"]
    folder = pathlib.Path(__file__).resolve().parents[1] / "docs" / "passive"
    with open(folder / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 26 and all(r["status"] == "converged" for r in rows)
    best = min(rows, key=lambda r: float(r["criterion"]))
    assert float(best["stiffness"]) == 250.0
    assert float(best["criterion"]) == pytest.approx(c["passive_1.0_k250"], rel=1e-6)
    assert load_gait(folder.parents[1] / best["gait_file"]).meta.criterion == float(best["criterion"])


def test_first_resonance_of_the_paper_problem_from_the_committed_scan():
    """docs/passive_paper/ (``limited_arms``: the paper's problem with the shoulders limited like joints, the
    project's ``paper`` before issue 32; 1 m/s, one scan per arm branch): the finding is computed from the
    table, and the table is its gait files."""
    from armswing_mj.study.findings import findings
    from armswing_mj.study.grouping import by_chain

    folder = pathlib.Path(__file__).resolve().parents[1] / "docs" / "passive_paper"
    rows = read_table(folder / "results.csv")
    for r in rows:
        if r["status"] == "converged":
            gait = load_gait(folder.parents[1] / r["gait_file"])
            assert gait.meta.criterion == r["criterion"] and gait.meta.problem == "limited_arms"
    verdicts = {title: (text, verdict) for title, text, verdict in findings(by_chain(rows))}
    text, verdict = next(v for t, v in verdicts.items() if t.startswith("The lowest C over stiffness"))
    assert verdict == "reproduced", text
    best = min((r for r in rows if r["status"] == "converged"), key=lambda r: r["criterion"])
    assert (
        best["arm_phase"] == "opposite"
        and resonance_order(2 * best["step_time"], Physics.of("passive").arm.period(best["stiffness"])) == 1
    )


@pytest.mark.parametrize("k", [0.0, 4.8])
def test_the_body_forces_only_the_in_phase_mode_of_the_arms(k):
    """Both arms hang from one shoulder point in the plane: with the arms at one angle and rate, any motion
    of the rest of the body (random state, random leg torques, no contact) gives them the same
    acceleration, so their difference stays zero (an in-phase start never leaves the in-phase branch:
    the opposite one must be seeded); a small difference d is driven only through d itself, its
    acceleration's dependence on the leg torques O(d) against the sum's O(1) (the opposite-phase mode is
    a free oscillation, the in-phase mode a forced one)."""
    import mujoco

    import armswing_mj

    model = armswing_mj.load_model("passive", stiffness=k)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    data = mujoco.MjData(model)
    (q1, q2), (v1, v2) = (
        [getattr(model.joint(f"shoulder_{i}"), adr)[0] for i in (1, 2)] for adr in ("qposadr", "dofadr")
    )
    rng = np.random.default_rng(1)

    def arm_accelerations(ctrl, difference):
        data.ctrl[:] = ctrl
        mujoco.mj_forward(model, data)
        base = data.qpos[q1]
        data.qpos[q1], data.qpos[q2] = base + difference / 2, base - difference / 2
        mujoco.mj_forward(model, data)
        out = data.qacc[[v1, v2]].copy()
        data.qpos[q1] = data.qpos[q2] = base
        return out

    for _ in range(5):
        data.qpos[:] = model.qpos0 + 0.3 * rng.normal(size=model.nq)
        data.qvel[:] = rng.normal(size=model.nv)
        data.qpos[q2], data.qvel[v2] = data.qpos[q1], data.qvel[v1]
        ctrl = rng.uniform(-50, 50, size=model.nu)
        a1, a2 = arm_accelerations(ctrl, 0.0)
        assert abs(a1 - a2) <= 1e-9 * max(1.0, abs(a1))
        push = rng.uniform(-50, 50, size=model.nu)
        responses = []
        for d in (1e-3, 2e-3):
            (b1, b2), (c1, c2) = arm_accelerations(ctrl, d), arm_accelerations(ctrl + push, d)
            sum_response, difference_response = abs((c1 + c2) - (b1 + b2)), abs((c1 - c2) - (b1 - b2))
            assert sum_response > 1.0  # rad/s^2: the leg torques swing the arms together
            assert difference_response <= 10 * d * sum_response
            responses.append(difference_response)
        assert responses[1] == pytest.approx(2 * responses[0], rel=0.01)  # linear in d
