"""Kinematics and inverse dynamics: each test states a law and checks it to a tolerance."""

import mujoco
import numpy as np
import pytest

from armswing_mj.robot import dynamics as dyn
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.biped import Biped


def walking_state(biped, rng):
    """A plausible mid-step posture: small random angles about a stride."""
    q = np.zeros(biped.nq)
    names = biped.joint_names
    base = {"hip_1": -0.3, "knee_1": 0.2, "ankle_1": 0.1, "hip_2": 0.3, "knee_2": 0.3, "ankle_2": -0.1}
    for n, v in base.items():
        q[names.index(n)] = v + 0.05 * rng.normal()
    if "shoulder_1" in names:
        q[names.index("shoulder_1")] = 0.2 * rng.normal()
        q[names.index("shoulder_2")] = 0.2 * rng.normal()
    qvel = rng.normal(size=biped.nv)
    qacc = 3 * rng.normal(size=biped.nv)
    return q, qvel, qacc


@pytest.fixture(params=["active", "bound", "passive"])
def biped(request):
    return Biped(ArmConfig(request.param, 0.0 if request.param == "bound" else 4.8))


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
            assert np.allclose(biped.kin.site(frames, site)[0], d.site_xpos[sid][[0, 2]], atol=1e-12)
        for foot in (1, 2):
            mat = d.xmat[m.body(f"foot_{foot}").id].reshape(3, 3)
            pitch = biped.kin.pitch_jacobian[biped.kin.foot[foot]] @ d.qpos
            assert np.arctan2(mat[0, 2], mat[0, 0]) == pytest.approx(
                np.arctan2(np.sin(pitch), np.cos(pitch)), abs=1e-12
            )


def test_wrong_shapes_raise():
    biped = Biped("active")
    with pytest.raises(ValueError, match=r"qpos must have shape \(11,\) or \(N, 11\).*got shape \(9,\)"):
        dyn.inverse_dynamics(biped, np.zeros(9), np.zeros(11), np.zeros(11))
    with pytest.raises(ValueError, match="same number of rows"):
        dyn.inverse_dynamics(biped, np.zeros((2, 11)), np.zeros((3, 11)), np.zeros((3, 11)))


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
