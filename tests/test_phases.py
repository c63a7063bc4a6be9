"""The gait's structure as data (armswing_mj.robot.phases): the paper's step as a sequence of phases whose
contacts close the cycle, and MuJoCo's contact rows of each phase independent on the committed optima."""

import pathlib

import numpy as np
import pytest

from armswing_mj.robot.gaitfile import load_gait
from armswing_mj.robot.phases import (
    CONTACTS,
    HEEL_OFF,
    STRUCTURES,
    WALK,
    Hold,
    Phase,
    PhaseSpec,
    Transition,
    floor_spot,
)
from armswing_mj.walk.audit import judge_of

GAITS = pathlib.Path(__file__).resolve().parents[1] / "gaits"


def _pinned(holds: tuple[Hold, Hold]) -> set[str]:
    return {p for foot, hold in enumerate(holds, start=1) for p in hold.points(foot)}


def _swapped(points: set[str]) -> set[str]:
    return {p[:-1] + ("2" if p.endswith("1") else "1") for p in points}


@pytest.mark.parametrize("structure", STRUCTURES.values(), ids=STRUCTURES)
def test_each_phase_starts_on_points_the_last_one_left_on_the_floor(structure):
    """A phase pins only points that were on the floor when the one before ended (its point included if it
    touched, excluded if it left); after the last phase the legs swap, so the first phase starts on the
    last one's points, foot 1 and foot 2 exchanged; the last phase ends on a landing."""
    for spec in structure.phases:
        after = structure.following(spec)
        on_floor = _pinned(spec.end_holds)
        assert (spec.point in on_floor) == spec.ends.touches
        if after is structure.phases[0]:
            on_floor = _swapped(on_floor)
        assert set(after.pinned) <= on_floor, (spec.phase.key, after.phase.key)
    assert structure.phases[-1].ends.touches


def test_the_paper_step_is_double_support_then_flat_single_support():
    ds, ss = WALK.phases
    assert (ds.phase, ds.holds, ds.point, ds.ends) == (
        Phase.DOUBLE,
        (Hold.HEEL, Hold.TOE),
        "toe_1",
        Transition.IMPACT,
    )
    assert (ss.phase, ss.holds, ss.point, ss.ends) == (
        Phase.SINGLE,
        (Hold.FLAT, Hold.OFF),
        "heel_2",
        Transition.IMPACTLESS,
    )
    for spec in WALK.phases:  # every sole point is either on the floor or held off it
        assert sorted(spec.pinned + spec.off) == sorted(CONTACTS)


def test_floor_spots_close_the_step():
    """Foot 1 spans [0, Lp]; the rear toe and the landing heel are one step length apart from foot 1's
    toe and heel: after the swap and the shift by d, each point is where the next step needs it."""
    d, lp = 0.43, 0.2
    assert floor_spot("toe_1", d, lp) - floor_spot("heel_1", d, lp) == pytest.approx(lp)
    assert floor_spot("toe_1", d, lp) - d == pytest.approx(floor_spot("toe_2", d, lp))
    assert floor_spot("heel_2", d, lp) - d == pytest.approx(floor_spot("heel_1", d, lp))


def test_a_phase_that_cannot_be_is_refused():
    with pytest.raises(ValueError, match="on the floor throughout"):
        PhaseSpec(Phase.SINGLE, (Hold.FLAT, Hold.OFF), "toe_1", Transition.IMPACT)
    with pytest.raises(ValueError, match="cannot touch the floor with its toe"):
        Hold.FLAT.touched("toe_1")
    assert [Hold.OFF.touched("toe_1"), Hold.HEEL.touched("toe_1"), Hold.TOE.touched("heel_1")] == [
        Hold.TOE,
        Hold.FLAT,
        Hold.FLAT,
    ]
    with pytest.raises(ValueError, match="must be one of"):
        PhaseSpec(Phase.SINGLE, (Hold.FLAT, Hold.OFF), "knee_2", Transition.IMPACT)
    with pytest.raises(ValueError, match="no .* phase"):
        type(WALK)("one phase", WALK.phases[:1]).spec(Phase.SINGLE)


@pytest.mark.parametrize("name", ["bound_1.0", "active_1.0", "passive_1.0"])
def test_each_phase_contact_rows_are_independent_on_the_committed_optimum(name):
    """The constraint rows of a phase's contacts (each pivot still, a flat foot not rotating) have full row
    rank at every sample of a committed optimum, MuJoCo's Jacobians: the contacts fix the base and no more
    (eq. 1's split is then unique, up to Appendix A's r2x in double support)."""
    gait = load_gait(GAITS / "paper" / f"{name}.npz")
    judge = judge_of(gait)
    for i in range(len(gait.t)):
        spec = WALK.spec(Phase(gait.phase[i]))
        judge._at(gait.qpos[i], gait.qvel[i], gait.qacc[i])
        rows = judge._constraint_rows(spec.holds)
        singular = np.linalg.svd(rows, compute_uv=False)
        assert rows.shape[0] == (4 if spec.phase is Phase.DOUBLE else 3)
        assert singular.min() > 1e-3 * singular.max(), (i, singular)


def test_a_gait_file_names_its_structure_and_each_sample_s_phase(tmp_path):
    """A file written before structures holds none and is the paper's walk; a written file records its
    structure and reads back the same; each sample's phase has its name."""
    from armswing_mj.robot.gaitfile import write_gait

    old = load_gait(GAITS / "paper" / "bound_1.0.npz")
    assert old.meta.structure is None and old.structure is WALK
    new = type(old)(**old.step_samples(), meta=old.meta.replace(structure="walk"))
    back = load_gait(write_gait(tmp_path / "g.npz", new))
    assert back.meta.structure == "walk" and back.structure is WALK
    names = back.phase_names
    assert names[: back.n_ds] == ("double_support",) * back.n_ds
    assert set(names[back.n_ds :]) == {"single_support"}


def test_a_phase_column_out_of_the_structure_s_order_is_refused():
    with pytest.raises(ValueError, match=r"got the runs \[1, 0\]"):
        WALK.check_samples(np.array([1, 1, 0, 0]), "f.npz")
    with pytest.raises(ValueError, match=r"got the runs \[0, 1\] \(float64\)"):
        WALK.check_samples(np.array([0.0, 1.0]), "f.npz")
    WALK.check_samples(np.array([0, 0, 1, 1, 1]), "f.npz")


def test_heel_off_is_the_walk_with_a_toe_support():
    """HEEL_OFF: the walk's double support, single support on foot 1 flat until heel_1 lifts (from rest), then
    on its toe until heel_2 lands; a lifted point leaves the hold it was part of."""
    ds, flat, toe = HEEL_OFF.phases
    assert ds == WALK.phases[0]
    assert (flat.holds, flat.point, flat.ends) == ((Hold.FLAT, Hold.OFF), "heel_1", Transition.LIFT)
    assert flat.end_holds == toe.holds == (Hold.TOE, Hold.OFF)
    assert (toe.phase, toe.point, toe.ends) == (Phase.TOE, "heel_2", Transition.IMPACTLESS)
    assert HEEL_OFF.durations == ("ds_ratio", "toe_share") and HEEL_OFF.toe_support and not WALK.toe_support
    assert [Hold.FLAT.lifted("heel_1"), Hold.FLAT.lifted("toe_1"), Hold.TOE.lifted("toe_1")] == [
        Hold.TOE,
        Hold.HEEL,
        Hold.OFF,
    ]
    with pytest.raises(ValueError, match="off the floor during the phase"):
        PhaseSpec(Phase.TOE, (Hold.TOE, Hold.OFF), "heel_1", Transition.LIFT)
    with pytest.raises(ValueError, match="takes bound or active arms"):
        HEEL_OFF.check_arms("passive")
