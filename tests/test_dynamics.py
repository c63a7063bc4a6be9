"""Kinematics and inverse dynamics: each test states a law and checks it to a tolerance."""

import mujoco
import numpy as np
import pytest

from armswing_mj.robot import dynamics as dyn
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.biped import Biped


def walking_state(biped, rng, *, double=False):
    """A plausible mid-step state: small random angles, the stance contacts placed."""
    q = np.zeros(biped.nq)
    names = biped.joint_names
    base = {"hip_1": -0.3, "knee_1": 0.2, "ankle_1": 0.1, "hip_2": 0.3, "knee_2": 0.3, "ankle_2": -0.1}
    for n, v in base.items():
        q[names.index(n)] = v + 0.05 * rng.normal()
    if "shoulder_1" in names:
        q[names.index("shoulder_1")] = 0.2 * rng.normal()
        q[names.index("shoulder_2")] = 0.2 * rng.normal()
    if double:
        q = biped.kin.place_double_support(q)[0][0]
    else:
        q = biped.kin.place_single_support(q)[0]
    qvel = rng.normal(size=biped.nv)
    qacc = 3 * rng.normal(size=biped.nv)
    return q, qvel, qacc


@pytest.fixture(params=["active", "bound", "passive"])
def biped(request):
    return Biped(ArmConfig(request.param, 0.0 if request.param == "bound" else 4.8))


@pytest.fixture(params=["active", "bound"])
def locomotor_biped(request):
    """Modes whose every non-base row is actuated (passive arm rows: eq. 9 tests)."""
    return Biped(request.param)


def test_planar_kinematics_equal_mujoco(biped):
    m = biped.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(5):
        d.qpos[:] = rng.normal(size=m.nq)
        d.qvel[:] = rng.normal(size=m.nv)
        mujoco.mj_forward(m, d)
        frames = biped.kin.frames(d.qpos[None])
        for site in ("heel_1", "toe_1", "heel_2", "toe_2"):
            sid = m.site(site).id
            jacp = np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jacp, None, sid)
            jdot = np.zeros((3, m.nv))
            mujoco.mj_jacDot(m, d, jdot, None, d.site_xpos[sid], m.site_bodyid[sid])
            assert np.allclose(biped.kin.site(frames, site)[0], d.site_xpos[sid][[0, 2]], atol=1e-12)
            assert np.allclose(biped.kin.site_jacobian(frames, site)[0], jacp[[0, 2]], atol=1e-12)
            assert np.allclose(biped.kin.site_jacdot_qvel(frames, d.qvel[None], site)[0], (jdot @ d.qvel)[[0, 2]],
                               atol=1e-10)
        for foot in (1, 2):
            jacr = np.zeros((3, m.nv))
            mujoco.mj_jacBody(m, d, None, jacr, m.body(f"foot_{foot}").id)
            assert np.allclose(biped.kin.foot_jacobian(frames, foot)[0, 2], jacr[1], atol=1e-12)


def test_placements_put_the_contacts_on_the_floor(biped):
    rng = np.random.default_rng(1)
    kin = biped.kin
    q, _, _ = walking_state(biped, rng)
    q = kin.place_single_support(q, heel_x=0.3)
    f = kin.frames(q)
    assert np.allclose(kin.site(f, "heel_1"), [[0.3, 0.0]], atol=1e-12)
    assert np.allclose(kin.site(f, "toe_1"), [[0.3 + 0.207, 0.0]], atol=1e-12)
    qd, dist = kin.place_double_support(q, heel_x=-0.1)
    f = kin.frames(qd)
    assert np.allclose(kin.site(f, "heel_1"), [[-0.1, 0.0]], atol=1e-12)
    assert np.allclose(kin.site(f, "toe_2"), [[-0.1 - dist[0], 0.0]], atol=1e-12)
    # loop closure to a point 2 cm in front of where toe 2 is projected on the floor
    target = kin.site(kin.frames(q), "toe_2")[0, 0] + 0.02
    qc, margin = kin.close_leg_2(q, "toe_2", target)
    assert margin[0] > 0
    assert np.allclose(kin.site(kin.frames(qc), "toe_2"), [[target, 0.0]], atol=1e-12)
    _, far = kin.close_leg_2(q, "toe_2", target - 3.0)
    assert far[0] < 0  # out of reach is reported, not hidden


def test_single_support_split_solves_eq_1_and_forward_dynamics_agrees(locomotor_biped):
    """B tau + J1^T r1 = D qdd + N + Q, and forward dynamics with (tau, r1) gives qdd back."""
    biped = locomotor_biped
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, qvel, qacc = walking_state(biped, rng)
        split = dyn.split_single_support(biped, q, qvel, qacc)
        assert split.residual[0] < 1e-8
        assert np.allclose(_forward_qacc(biped, q, qvel, split), qacc, atol=1e-6)


def _forward_qacc(biped, q, qvel, split):
    """MuJoCo's forward accelerations under the split's torques and foot-1 wrench (applied as
    generalised forces), contacts, constraints and ctrl clamping off."""
    from armswing_mj.robot.model import load_model

    m = load_model(biped.arm_config)
    m.opt.disableflags |= (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
                           | mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)
    d = mujoco.MjData(m)
    jac = biped.kin.foot_jacobian(biped.kin.frames(q[None]), 1)[0]
    d.qpos[:], d.qvel[:], d.ctrl[:] = q, qvel, split.tau[0]
    d.qfrc_applied[:] = jac.T @ split.wrench[0]
    mujoco.mj_forward(m, d)
    return d.qacc.copy()


def test_passive_arm_rows_vanish_under_eq_9():
    """With the shoulder accelerations of eq. 9 the arm rows of eq. 1 carry no torque."""
    biped = Biped(ArmConfig("passive", 4.8))
    rng = np.random.default_rng(3)
    q, qvel, qacc = walking_state(biped, rng)
    qacc[biped.passive_arms] = dyn.passive_arm_acceleration(biped, q, qvel, qacc)
    split = dyn.split_single_support(biped, q, qvel, qacc)
    assert split.residual[0] < 1e-10
    assert np.allclose(_forward_qacc(biped, q, qvel, split), qacc, atol=1e-6)


def test_double_support_r2x_minimises_torque_over_the_admissible_interval(locomotor_biped):
    """Appendix A: the returned r2x gives the least tau^T tau among all admissible r2x (dense scan)."""
    biped = locomotor_biped
    rng = np.random.default_rng(4)
    mu = biped.limits.mu
    checked = 0
    for _ in range(40):
        q, qvel, qacc = walking_state(biped, rng, double=True)
        qvel *= 0.3
        qacc *= 0.3
        split = dyn.split_double_support(biped, q, qvel, qacc)
        assert split.residual[0] < 1e-8
        if not split.feasible[0]:
            continue
        lower, upper = split.interval[0]
        # the same split at any r2x: solve eq. 1 for (tau, r1x, r1z, r2z) given r2x, by least squares
        lhs = dyn.inverse_dynamics(biped, q, qvel, qacc)[0]
        f = biped.kin.frames(q[None])
        jh, jt = biped.kin.site_jacobian(f, "heel_1")[0], biped.kin.site_jacobian(f, "toe_2")[0]
        a = np.column_stack([biped.B, jh[0], jh[1], jt[1]])
        scan = np.linspace(max(lower, -2000), min(upper, 2000), 2001)
        cost = []
        for r2x in scan:
            sol = np.linalg.solve(a, lhs - jt[0] * r2x)
            tau, r1x, r1z, r2z = sol[:biped.nu], sol[-3], sol[-2], sol[-1]
            assert r1z >= -1e-6 and r2z >= -1e-6
            assert abs(r1x) <= mu * r1z + 1e-6 and abs(r2x) <= mu * r2z + 1e-6
            cost.append(tau @ tau)
        best = scan[int(np.argmin(cost))]
        assert split.tau[0] @ split.tau[0] <= min(cost) + 1e-9 * max(1.0, min(cost))
        assert abs(split.r2[0, 0] - best) <= (scan[1] - scan[0]) + 1e-9
        checked += 1
    assert checked >= 5


def test_double_support_without_admissible_r2x_is_flagged():
    """Pulling the feet upward (qacc = +10 g on root_z) needs fz < 0: no admissible r2x."""
    biped = Biped("active")
    rng = np.random.default_rng(5)
    q, qvel, qacc = walking_state(biped, rng, double=True)
    qacc[:] = 0
    qvel[:] = 0
    qacc[biped.qpos_index("root_z")] = -30.0  # falling faster than g needs the ground to pull
    split = dyn.split_double_support(biped, q, qvel, qacc)
    assert not split.feasible[0]
    assert split.interval[0, 0] > split.interval[0, 1]
    assert min(split.r1[0, 1], split.r2[0, 1]) < 0  # the violation shows in the returned forces


def test_impact_map(biped):
    """After the toe impact: J1 qd+ = 0, D (qd+ - qd-) = J1^T I1, kinetic energy does not increase."""
    rng = np.random.default_rng(6)
    for _ in range(5):
        q, qvel, _ = walking_state(biped, rng)
        imp = dyn.impact_map(biped, q, qvel)
        jac = biped.kin.foot_jacobian(biped.kin.frames(q[None]), 1)[0]
        big_d = biped.mass_matrix(q)
        assert np.abs(jac @ imp.qvel_plus).max() < 1e-9
        assert np.allclose(big_d @ (imp.qvel_plus - qvel), jac.T @ imp.impulse, atol=1e-9)
        assert 0.5 * imp.qvel_plus @ big_d @ imp.qvel_plus <= 0.5 * qvel @ big_d @ qvel + 1e-12


def _newton_euler_cop(biped, q, qvel, qacc):
    """Centre of pressure of the ground wrench from the bodies' momentum rates (no Jacobian split)."""
    m, kin = biped.model, biped.kin
    f = kin.frames(q[None])
    g = 9.81  # m/s^2, the MJCF's gravity
    force_z, moment_y = 0.0, 0.0
    for b in range(1, m.nbody):
        com = m.body_ipos[b][[0, 2]]
        r = kin.point(f, b, com)[0]
        a = (kin.jacobian(f, b, com)[0] @ qacc) + kin.jacdot_qvel(f, qvel[None], b, com)[0]
        alpha = kin.pitch_jacobian[b] @ qacc
        mass = m.body_mass[b]
        force_z += mass * (a[1] + g)
        # (r x F)_y = r_z F_x - r_x F_z; ground moment about the origin = dL/dt - gravity moment
        moment_y += mass * (r[1] * a[0] - r[0] * a[1]) + m.body_inertia[b][1] * alpha - mass * g * r[0]
    return -moment_y / force_z


def test_zmp_equals_centre_of_pressure(biped):
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, qvel, qacc = walking_state(biped, rng)
        if biped.mode == "passive":
            qacc[biped.passive_arms] = dyn.passive_arm_acceleration(biped, q, qvel, qacc)
        split = dyn.split_single_support(biped, q, qvel, qacc)
        zmp = dyn.zmp_single_support(biped, q, split.wrench)[0]
        assert zmp == pytest.approx(_newton_euler_cop(biped, q, qvel, qacc), abs=1e-9)


def test_wrong_shapes_raise():
    biped = Biped("active")
    with pytest.raises(ValueError, match=r"qpos must have shape \(11,\) or \(N, 11\).*got shape \(9,\)"):
        dyn.inverse_dynamics(biped, np.zeros(9), np.zeros(11), np.zeros(11))
    with pytest.raises(ValueError, match="same number of rows"):
        dyn.inverse_dynamics(biped, np.zeros((2, 11)), np.zeros((3, 11)), np.zeros((3, 11)))
    with pytest.raises(ValueError, match=r"qvel_minus must have shape \(11,\)"):
        dyn.impact_map(biped, np.zeros(11), np.zeros(8))
    with pytest.raises(ValueError, match="no passive arms"):
        dyn.passive_arm_acceleration(biped, np.zeros(11), np.zeros(11), np.zeros(11))


def test_centre_of_mass_is_the_mass_weighted_link_centres(biped):
    rng = np.random.default_rng(8)
    q, _, _ = walking_state(biped, rng)
    m, kin = biped.model, biped.kin
    f = kin.frames(q[None])
    centres = np.array([kin.point(f, b, m.body_ipos[b][[0, 2]])[0] for b in range(1, m.nbody)])
    expected = (m.body_mass[1:, None] * centres).sum(0) / m.body_mass[1:].sum()
    assert np.allclose(biped.com(q), expected, atol=1e-12)
    standing = biped.com(np.zeros(biped.nq))
    assert standing[0] == pytest.approx(0.0, abs=1e-3) and 0.8 < standing[1] < 1.1
