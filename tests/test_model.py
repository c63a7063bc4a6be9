"""The MJCF model against Table 1 of the paper (docs/spec.md section 1)."""

import math

import mujoco
import numpy as np
import pytest

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.model import build_spec, load_model
from armswing_mj.robot.physics import Physics

# Table 1, written out again here so the test does not read the code it checks:
# body: (mass kg, CoM from the proximal joint (x, z) m, inertia about y at the CoM kg m^2)
TABLE_1 = {
    "torso": (24.97, (0.0, 0.2013), 0.6848),
    "femur_1": (5.025, (0.0, -0.1685), 0.0664),
    "femur_2": (5.025, (0.0, -0.1685), 0.0664),
    "tibia_1": (2.188, (0.0, -0.1685), 0.0276),
    "tibia_2": (2.188, (0.0, -0.1685), 0.0276),
    "foot_1": (0.678, (0.0135, -0.03212), 0.00175),
    "foot_2": (0.678, (0.0135, -0.03212), 0.00175),
    "arm_1": (2.15, (0.0, -0.2418), 0.0578),
    "arm_2": (2.15, (0.0, -0.2418), 0.0578),
}
LENGTHS = {"tibia": 0.392, "femur": 0.392, "trunk": 0.5428}
LP, HP, LP_HEEL = 0.207, 0.06425, 0.072
TORQUE_LIMITS = {"hip": 150.0, "knee": 150.0, "ankle": 150.0, "shoulder": 60.0}  # N m


@pytest.mark.parametrize("mode", ["bound", "active", "passive"])
def test_total_mass_is_table_1(mode):
    m = load_model(mode)
    assert m.body_subtreemass[0] == pytest.approx(45.052, abs=1e-9)


def test_every_link_matches_table_1():
    m = load_model("active")
    for name, (mass, com, inertia) in TABLE_1.items():
        b = m.body(name)
        assert b.mass[0] == pytest.approx(mass, abs=1e-12), name
        assert b.ipos[[0, 2]] == pytest.approx(com, abs=1e-12), name
        assert b.inertia[1] == pytest.approx(inertia, abs=1e-12), name
        # the principal frame is unrotated, so inertia[1] is the inertia about y
        assert np.allclose(np.abs(b.iquat), [1, 0, 0, 0]), name


def test_link_lengths_and_joint_placement():
    m = load_model("active")
    for leg in "12":
        assert -m.body(f"tibia_{leg}").pos[2] == pytest.approx(LENGTHS["femur"])
        assert -m.body(f"foot_{leg}").pos[2] == pytest.approx(LENGTHS["tibia"])
        assert m.body(f"arm_{leg}").pos[2] == pytest.approx(LENGTHS["trunk"])


def test_heel_and_toe_sites_at_the_foot_dimensions():
    m = load_model("active")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for leg in "12":
        heel, toe = m.site(f"heel_{leg}"), m.site(f"toe_{leg}")
        assert heel.bodyid[0] == toe.bodyid[0] == m.body(f"foot_{leg}").id
        assert heel.pos[[0, 2]] == pytest.approx([-LP_HEEL, -HP])
        assert toe.pos[[0, 2]] == pytest.approx([LP - LP_HEEL, -HP])
        # standing straight: the soles are on the floor z = 0
        assert d.site_xpos[heel.id][2] == pytest.approx(0.0, abs=1e-12)
        assert d.site_xpos[toe.id][2] == pytest.approx(0.0, abs=1e-12)
        assert d.site_xpos[toe.id][0] - d.site_xpos[heel.id][0] == pytest.approx(LP)


@pytest.mark.parametrize("mode, counts", [("active", (11, 11, 8)), ("passive", (11, 11, 6)), ("bound", (9, 9, 6))])
def test_counts_per_mode(mode, counts):
    m = load_model(mode)
    assert (m.nq, m.nv, m.nu) == counts


def test_names_actuators_and_ranges():
    m = load_model("active")
    names = [m.joint(j).name for j in range(m.njnt)]
    legs = ["hip_1", "knee_1", "ankle_1", "hip_2", "knee_2", "ankle_2"]
    assert names == ["root_x", "root_z", "root_pitch", *legs, "shoulder_1", "shoulder_2"]
    for a in range(m.nu):
        act = m.actuator(a)
        joint = m.joint(act.trnid[0]).name
        limit = TORQUE_LIMITS[joint.rsplit("_", 1)[0]]
        assert act.name == joint and act.gear[0] == 1.0
        assert act.ctrlrange == pytest.approx([-limit, limit])
    assert Physics.of("active").torque_limit == pytest.approx(m.actuator_ctrlrange[:, 1])


def test_only_heel_and_toe_touch_the_floor():
    m = load_model("active")
    floor = m.geom("floor").id
    colliders = []
    for g in range(m.ngeom):
        if g == floor:
            continue
        if (m.geom_contype[g] & m.geom_conaffinity[floor]) or (m.geom_contype[floor] & m.geom_conaffinity[g]):
            colliders.append(m.geom(g).name)
        for h in range(m.ngeom):  # and no limb touches another
            if h not in (g, floor):
                assert not (m.geom_contype[g] & m.geom_conaffinity[h]), (m.geom(g).name, m.geom(h).name)
    assert sorted(colliders) == ["heel_1", "heel_2", "toe_1", "toe_2"]


def _held_arm_model(stiffness):
    """Passive model with the torso welded to the world and the legs fixed: only the arms move."""
    spec = build_spec(ArmConfig("passive", stiffness))
    for name in ("root_x", "root_z", "root_pitch", "hip_1", "knee_1", "ankle_1", "hip_2", "knee_2", "ankle_2"):
        spec.delete(spec.joint(name))
    for name in ("hip_1", "knee_1", "ankle_1", "hip_2", "knee_2", "ankle_2"):
        spec.delete(spec.actuator(name))
    spec.worldbody.first_body().pos = [0, 0, 2.0]  # feet off the floor
    m = spec.compile()
    m.opt.timestep = 1e-4
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    return m


@pytest.mark.parametrize("k, expected", [(0.0, 1.192), (4.8, 0.855), (20.0, 0.537)])
def test_passive_arm_is_a_pendulum(k, expected):
    """Small oscillations of a passive arm have To = 2 pi sqrt(Is / (m g l + k)) (eq. 22)."""
    m = _held_arm_model(k)
    d = mujoco.MjData(m)
    d.qpos[0] = 0.02
    angles, times = [], []
    while d.time < 3.0:
        mujoco.mj_step(m, d)
        angles.append(d.qpos[0])
        times.append(d.time)
    angles, times = np.array(angles), np.array(times)
    down = np.flatnonzero((angles[:-1] > 0) & (angles[1:] <= 0))
    crossings = times[down] - angles[down] * (times[down + 1] - times[down]) / (angles[down + 1] - angles[down])
    period = float(np.mean(np.diff(crossings)))
    formula = Physics.of(ArmConfig("passive", k)).arm.period(k)
    assert formula == pytest.approx(expected, abs=1e-3)
    assert period == pytest.approx(formula, rel=0.01)


@pytest.mark.parametrize(
    "mode, k, message",
    [
        ("walking", 0.0, "arm mode must be one of"),
        ("active", -1.0, "stiffness must be a finite number >= 0"),
        ("passive", math.nan, "stiffness must be a finite number >= 0"),
        ("active", "stiff", "stiffness must be a number"),
        ("bound", 5.0, "bound arms have no shoulder joint"),
    ],
)
def test_bad_model_input_raises(mode, k, message):
    with pytest.raises(ValueError, match=message):
        load_model(ArmConfig(mode, k))


@pytest.mark.parametrize("mode, counts", [("active", (11, 11, 8)), ("passive", (11, 11, 6)), ("bound", (9, 9, 6))])
def test_the_package_face_builds_the_model_of_a_mode_and_stiffness(mode, counts):
    """The spec's interface ``armswing_mj.load_model(mode, stiffness)``: the model of the arm mode, its
    shoulder springs of stiffness k; bad input is a ValueError, as for the robot layer's."""
    import armswing_mj

    k = 0.0 if mode == "bound" else 4.8
    m = armswing_mj.load_model(mode, stiffness=k)
    assert (m.nq, m.nv, m.nu) == counts
    shoulders = [m.joint(f"shoulder_{i}").id for i in (1, 2)] if mode != "bound" else []
    assert np.array_equal(m.jnt_stiffness[shoulders], [k] * len(shoulders))
    assert armswing_mj.load_model(mode).nq == counts[0]
    for bad in (("walking", 0.0), (mode, -1.0), (mode, "free")):
        with pytest.raises(ValueError):
            armswing_mj.load_model(*bad)


def test_read_out_numbers_are_the_models():
    """The named read-out reports Table 1's numbers from the compiled model (no copy of them)."""
    p = Physics.of("active")
    assert p.total_mass == pytest.approx(45.052, abs=1e-9)
    assert p.gravity == pytest.approx(9.81)
    assert p.sole_length == pytest.approx(LP)
    arm_mass, (_, arm_com), arm_inertia = TABLE_1["arm_1"]
    assert p.arm.inertia == pytest.approx(arm_inertia + arm_mass * arm_com**2)
    assert p.arm.mass * p.arm.gravity * p.arm.com == pytest.approx(arm_mass * 9.81 * -arm_com)
    assert [p.joint_names[i] for i in p.joint_swap][3:9] == ["hip_2", "knee_2", "ankle_2", "hip_1", "knee_1", "ankle_1"]


def test_missing_xml_path_raises():
    with pytest.raises(ValueError, match="MJCF model file not found"):
        build_spec("active", xml_path="/nonexistent/biped.xml")


def test_walking_speed_limit_is_froude_one_for_the_standing_hip():
    """MAX_WALKING_SPEED is sqrt(g l), l the standing hip height of the compiled model (Froude number 1)."""
    from armswing_mj.robot.params import MAX_WALKING_SPEED, check_speed

    m = load_model("bound")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    sole = min(d.site(n).xpos[2] for n in ("heel_1", "toe_1"))
    hip = d.site("hip").xpos[2] - sole
    assert hip == pytest.approx(0.392 + 0.392 + 0.06425, abs=1e-9)
    assert MAX_WALKING_SPEED == pytest.approx(math.sqrt(9.81 * hip), abs=0.01)
    with pytest.raises(ValueError, match="at most 2.88 m/s"):
        check_speed(5)
