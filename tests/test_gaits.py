"""The laws of a committed optimal gait, re-checked from its samples alone (not the solver's state),
on a stratified sample of the committed gaits.

Every law is evaluated with MuJoCo directly (mj_inverse, mj_jacSite, mj_fullM), independently of
the package's own judge (robot/laws.py), in the spirit of re-evaluating a hybrid trajectory's
constraints rather than trusting the solver's exit flag. The whole corpus (gaits/ and docs/*/gaits/,
615 files) is audited by ``armswing check gaits docs`` as its own step of ``.ci/run``, and
tests/test_manifest.py holds the manifest it writes against the files; here, per stratum (folder,
arm mode, problem variant, free or fixed stiffness), its slowest and its fastest gait.
"""

import collections
import pathlib

import mujoco
import numpy as np
import pytest

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.model import build_spec
from armswing_mj.study.corpus import CORPUS, gait_files
from armswing_mj.walk.consistency import consistency

#: One xdist worker runs this file (``--dist loadgroup``): its module fixture reads each sampled gait once.
pytestmark = pytest.mark.xdist_group("gaits")
ROOT = pathlib.Path(__file__).resolve().parents[1]
GAITS = ROOT / "gaits"
SPEEDS = ("0.8", "1.0", "1.2")
LP = 0.207
TOL_X, TOL_V = 1e-6, 1e-6


def _stratified() -> list[str]:
    """The slowest and fastest gait of each stratum, of the paper's walk: this file's checks are the walk's
    (heel-off's toe support has its own, tests/test_heel_off.py)."""
    strata = collections.defaultdict(list)
    for path in gait_files([ROOT / c for c in CORPUS]):
        meta = load_gait(path).meta
        if meta.structure not in (None, "walk"):
            continue
        key = (path.parent, meta.mode, meta.problem, meta.free_stiffness)
        strata[key].append((meta.speed, meta.stiffness, str(path.relative_to(ROOT))))
    return sorted({name for group in strata.values() for _, _, name in (min(group), max(group))})


FILES = _stratified()


def torque_limits_of(gait):
    """|Gamma| limits of the gait's actuators: the MJCF's ctrlrange with the leg motors' bound it records."""
    return build_spec(gait.arms, leg_torque_max=gait.leg_torque_max).compile().actuator_ctrlrange[:, 1].copy()


class Checker:
    """MuJoCo read-outs of one gait file's samples."""

    def __init__(self, gait):
        self.gait = gait
        self.model = build_spec(gait.arms).compile()
        self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        self.data = mujoco.MjData(self.model)

    def at(self, i, qvel=None):
        d = self.data
        d.qpos[:] = self.gait.qpos[i]
        d.qvel[:] = self.gait.qvel[i] if qvel is None else qvel
        mujoco.mj_forward(self.model, d)
        return d

    def site(self, i, name, qvel=None):
        """(position (x, z), velocity (x, z), Jacobian (2, nv)) of a site at sample i."""
        d = self.at(i, qvel)
        sid = self.model.site(name).id
        jac = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, d, jac, None, sid)
        return d.site_xpos[sid][[0, 2]].copy(), (jac @ d.qvel)[[0, 2]], jac[[0, 2]]

    def foot_rotation(self, i, foot):
        d = self.at(i)
        jac = np.zeros((3, self.model.nv))
        mujoco.mj_jacBody(self.model, d, None, jac, self.model.body(f"foot_{foot}").id)
        return jac[1]

    def foot_pitch(self, i, foot):
        d = self.at(i)
        mat = d.xmat[self.model.body(f"foot_{foot}").id].reshape(3, 3)
        return np.arctan2(mat[0, 2], mat[0, 0])


@pytest.fixture(scope="module", params=FILES)
def checked(request):
    path = ROOT / request.param
    assert path.is_file(), f"missing committed gait {path}"
    gait = load_gait(path)
    return request.param, gait, Checker(gait)


def test_double_support_contacts_are_fixed(checked):
    _, gait, c = checked
    d = gait.step_length
    for i in np.flatnonzero(gait.phase == 0):
        heel, v_heel, _ = c.site(i, "heel_1")
        toe, v_toe, _ = c.site(i, "toe_2")
        assert np.allclose(heel, [0.0, 0.0], atol=TOL_X) and np.allclose(v_heel, 0.0, atol=TOL_V)
        assert np.allclose(toe, [-(d - LP), 0.0], atol=TOL_X) and np.allclose(v_toe, 0.0, atol=TOL_V)
        # only the heel of the front foot and the toe of the rear foot touch
        assert c.site(i, "toe_1")[0][1] >= -TOL_X and c.site(i, "heel_2")[0][1] >= -TOL_X


def test_single_support_foot_1_is_flat_and_fixed(checked):
    _, gait, c = checked
    for i in np.flatnonzero(gait.phase == 1):
        heel, v_heel, _ = c.site(i, "heel_1")
        toe, v_toe, _ = c.site(i, "toe_1")
        assert np.allclose(heel, [0.0, 0.0], atol=TOL_X) and np.allclose(toe, [LP, 0.0], atol=TOL_X)
        assert np.allclose(v_heel, 0.0, atol=TOL_V) and np.allclose(v_toe, 0.0, atol=TOL_V)
        assert abs(c.foot_pitch(i, 1)) < 1e-9


def test_heel_2_lands_at_d_with_zero_velocity(checked):
    _, gait, c = checked
    heel, v_heel, _ = c.site(len(gait.t) - 1, "heel_2")
    assert np.allclose(heel, [gait.step_length, 0.0], atol=TOL_X)
    assert np.allclose(v_heel, 0.0, atol=TOL_V)
    assert gait.t[-1] == pytest.approx(gait.step_time) and gait.step_time == pytest.approx(
        gait.step_length / gait.meta.speed
    )


def test_state_at_T_swapped_and_shifted_is_the_state_at_0(checked):
    _, gait, _ = checked
    names = gait.meta.joint_names
    swap = [
        names.index(n[:-1] + ("2" if n.endswith("1") else "1")) if n[-2:] in ("_1", "_2") else names.index(n)
        for n in names
    ]
    q_end, v_end = gait.qpos[-1][swap].copy(), gait.qvel[-1][swap]
    q_end[names.index("root_x")] -= gait.step_length
    assert np.allclose(q_end, gait.qpos[0], atol=1e-6)
    assert np.allclose(v_end, gait.qvel[0], atol=1e-6)


def test_post_impact_velocity_is_the_impact_map(checked):
    _, gait, c = checked
    n = gait.n_ds
    assert gait.t[n - 1] == gait.t[n] == pytest.approx(gait.ds_time)
    assert np.allclose(gait.qpos[n - 1], gait.qpos[n], atol=1e-12)
    m, nv = c.model, c.model.nv
    d = c.at(n - 1)
    big_d = np.zeros((nv, nv))
    mujoco.mj_fullM(m, d, big_d)
    _, _, jac_heel = c.site(n - 1, "heel_1")
    j1 = np.vstack([jac_heel, c.foot_rotation(n - 1, 1)])
    kkt = np.block([[big_d, -j1.T], [j1, np.zeros((3, 3))]])
    sol = np.linalg.solve(kkt, np.concatenate([big_d @ gait.qvel[n - 1], np.zeros(3)]))
    assert np.allclose(sol[:nv], gait.qvel[n], atol=1e-8)
    assert np.allclose(sol[nv:], gait.impulse, atol=1e-8)
    # the rear foot takes off
    for site in ("heel_2", "toe_2"):
        assert c.site(n, site)[1][1] >= -TOL_V


def test_torques_and_reactions_satisfy_eq_1(checked):
    """mj_inverse(q, qd, qdd) = B tau + J_contact^T grf at every sample."""
    _, gait, c = checked
    m = c.model
    b = np.zeros((m.nv, m.nu))
    for a in range(m.nu):
        b[m.jnt_dofadr[m.actuator_trnid[a, 0]], a] = m.actuator_gear[a, 0]
    worst = 0.0
    for i in range(len(gait.t)):
        d = c.at(i)
        d.qacc[:] = gait.qacc[i]
        mujoco.mj_inverse(m, d)
        lhs = d.qfrc_inverse.copy()
        rhs = b @ gait.tau[i]
        if gait.phase[i] == 0:
            rhs += c.site(i, "heel_1")[2].T @ gait.grf[i, 0:2] + c.site(i, "toe_2")[2].T @ gait.grf[i, 3:5]
            assert gait.grf[i, 2] == gait.grf[i, 5] == 0.0
        else:
            j1 = np.vstack([c.site(i, "heel_1")[2], c.foot_rotation(i, 1)])
            rhs += j1.T @ gait.grf[i, 0:3]
            assert np.all(gait.grf[i, 3:] == 0.0)
        worst = max(worst, np.linalg.norm(lhs - rhs) / np.linalg.norm(lhs))
    assert worst < 1e-8


def test_qacc_and_qvel_are_the_derivatives_of_the_samples(checked):
    """Within each phase, Simpson's integral of qacc (qvel) matches the change of qvel (qpos)."""
    _, gait, _ = checked
    import scipy.integrate

    for phase in (0, 1):
        idx = np.flatnonzero(gait.phase == phase)
        t = gait.t[idx]
        dv = scipy.integrate.simpson(gait.qacc[idx], x=t, axis=0)
        dq = scipy.integrate.simpson(gait.qvel[idx], x=t, axis=0)
        assert np.allclose(dv, gait.qvel[idx[-1]] - gait.qvel[idx[0]], atol=2e-3 * max(1, np.abs(gait.qvel).max()))
        assert np.allclose(dq, gait.qpos[idx[-1]] - gait.qpos[idx[0]], atol=1e-4)


def test_friction_cones_zmp_and_impulse(checked):
    _, gait, _ = checked
    mu, tol = gait.meta.mu, 1e-6 * 45.052 * 9.81
    assert mu == gait.limits.mu
    ds, ss = gait.phase == 0, gait.phase == 1
    for fx, fz in (
        (gait.grf[ds, 0], gait.grf[ds, 1]),
        (gait.grf[ds, 3], gait.grf[ds, 4]),
        (gait.grf[ss, 0], gait.grf[ss, 1]),
    ):
        assert np.all(fz >= -tol) and np.all(np.abs(fx) <= mu * fz + tol)
    # ZMP = heel_1 - my / fz, inside the sole [heel, heel + Lp]; NaN in DS
    zmp = -gait.grf[ss, 2] / gait.grf[ss, 1]
    assert np.allclose(gait.zmp[ss], zmp, atol=1e-12) and np.all(np.isnan(gait.zmp[ds]))
    assert np.all(zmp >= -1e-6) and np.all(zmp <= LP + 1e-6)
    ix, iz, imy = gait.impulse
    assert iz >= 0 and abs(ix) <= mu * iz + 1e-9
    assert -1e-6 <= -imy / iz <= LP + 1e-6


def test_swing_clearance_and_limits(checked):
    _, gait, c = checked
    ss = np.flatnonzero(gait.phase == 1)
    for i in ss[1:-1]:
        s = (gait.t[i] - gait.ds_time) / (gait.step_time - gait.ds_time)
        floor = gait.limits.clearance * 4 * s * (1 - s)  # the swing foot's clearance profile
        assert c.site(i, "heel_2")[0][1] >= floor - 1e-6 and c.site(i, "toe_2")[0][1] >= floor - 1e-6
    names = gait.meta.joint_names
    lim = gait.limits
    tmax = torque_limits_of(gait)
    assert np.all(np.abs(gait.tau) <= tmax + 1e-6)
    # eq. 17-18: every joint but the root's position in its range, every joint but the root's within the
    # rate limit; the paper's problem spares passive shoulders and bounds an arm's angle from the vertical
    passive = {n for n in names if n.startswith("shoulder")} if gait.mode == "passive" else set()
    spared = passive if not lim.passive_shoulder_limits else set()
    for j, name in enumerate(names):
        if name in ("root_x", "root_z") or name in spared:
            continue
        rng = lim.joint_range(name)
        angle = gait.qpos[:, j]
        if name.startswith("shoulder") and lim.arm_angle == "vertical":
            angle = angle + gait.qpos[:, names.index("root_pitch")]
        assert np.all(angle >= rng.lower - 1e-6) and np.all(angle <= rng.upper + 1e-6), name
        if name != "root_pitch":
            assert np.all(np.abs(gait.qvel[:, j]) <= lim.joint_speed_max + 1e-6), name


def test_criterion_recomputed_from_tau_and_t(checked):
    """C = (1/d) int tau^T tau dt by the trapezoidal rule on each phase's samples (not the optimiser's
    Simpson rule) agrees with the file's criterion to 5% (docs/sensitivity's fastest gaits without a rate
    limit differ by up to 3%; the rest by under 1%)."""
    _, gait, _ = checked
    power = np.sum(gait.tau**2, axis=1)
    trapezoid = sum(np.trapezoid(power[gait.phase == p], gait.t[gait.phase == p]) for p in (0, 1))
    assert trapezoid / gait.step_length == pytest.approx(gait.meta.criterion, rel=5e-2)


def test_torques_produce_the_motion_in_mujoco_without_a_controller(checked):
    """Consistency: from each sample, MuJoCo's forward dynamics with the phase's contacts as equality
    constraints and the file's torques reach the next sample (mean acceleration error <= 1% of the
    phase's peak acceleration), its constraint forces are the file's ground reactions (2% of m g), and
    no foot held off the floor touches it; the open-loop end-state error of each phase is reported."""
    _, gait, _ = checked
    report = consistency(gait)
    failed = {k: c for k, c in report["checks"].items() if not c["pass"]}
    assert report["passed"], failed
    for phase in report["phases"].values():
        assert phase["relative_defect"] < 0.005 and phase["force_rms"] < 0.005
        assert np.isfinite(phase["end_angle_error"]) and np.isfinite(phase["end_rate_error"])


def test_problem_variant_is_recorded():
    """Every committed gait records its folder's problem: gaits/paper/, docs/fig12_held/, docs/fig12_free/ and
    docs/fig12_free_from_k5/ (but their _limited_arms seed chain), docs/springs/, docs/resonance_held_T/,
    docs/resonance_in_phase/, docs/resonance_in_phase_short/, docs/perspectives/ and docs/study/'s chains without a _margins or
    _limited_arms suffix hold optima of the paper's problem; docs/paper_speeds/, docs/passive_paper/, docs/sensitivity/,
    docs/sensitivity_resonance/, docs/resonance_in_phase_down/ and docs/study/'s _limited_arms chain those of
    ``limited_arms`` (the ``paper`` of before issue 32, its shoulders
    limited like joints); docs/calibration/ one change to ``paper`` each (or ``custom``); gaits/, docs/push/'s scans
    and docs/study/'s _margins chains those with the replay margins."""
    limited = (
        "docs/paper_speeds/",
        "docs/passive_paper/",
        "docs/sensitivity/",
        "docs/sensitivity_resonance/",
        "docs/resonance_in_phase_down/",
    )
    wrong = {}
    for path in gait_files([ROOT / c for c in CORPUS]):
        name = str(path.relative_to(ROOT))
        recorded = load_gait(path).meta.problem
        if name.startswith("docs/calibration/"):  # one change to paper each: itself, or custom
            expected: tuple[str, ...] = ("paper", "custom")
        elif name.startswith(limited) or (
            name.startswith(("docs/study/", "docs/fig12_free")) and "_limited_arms_" in name
        ):
            expected = ("limited_arms",)
        elif (
            "paper" in name
            or name.startswith(
                (
                    "docs/fig12_",
                    "docs/resonance_held_T/",
                    "docs/resonance_in_phase",
                    "docs/springs/",
                    "docs/perspectives/",
                )
            )
            or (name.startswith("docs/study/") and "_margins_" not in name)
        ):
            expected = ("paper",)
        else:
            expected = ("margins",)
        if recorded not in expected:
            wrong[name] = recorded
    assert len(wrong) == 0, wrong


@pytest.mark.parametrize("speed", SPEEDS)
def test_active_arms_cost_less_than_bound_arms(speed):
    """The paper's first finding: C(active) < C(bound) at every speed."""
    active = load_gait(GAITS / f"active_{speed}.npz").meta.criterion
    bound = load_gait(GAITS / f"bound_{speed}.npz").meta.criterion
    assert active < bound
