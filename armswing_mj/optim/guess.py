"""The default initial guess: a kinematic walking template, no tuning per speed.

At speed V the template takes a step length d = 0.35 + 0.15 V m (0.5 m at
1 m/s) and Tds/T = 0.2. The hip moves forward at V at a constant height, 2 cm
below the lowest hip height at which both legs reach their feet at the
boundary instants (knees never straight); the torso is upright, the arms
hang still. Feet: at Tds the front foot is flat and still turning at the
rate that brought it down from 0.25 rad toe-up during double support; the
rear foot is 0.35 rad heel-up, turning about its toe. At T the swing foot is
0.25 rad toe-up, its heel at x = d and at rest. Joint angles come from
two-link leg inverse kinematics (knees forward), velocities from central
differences of the template in time. The state at 0 follows from the state at
T, so the template's own start is never used.
"""

from __future__ import annotations

from typing import cast

import numpy as np

from armswing_mj.optim.variables import GaitLayout
from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.biped import Biped
from armswing_mj.robot.kinematics import direction, rotate, two_link

DS_RATIO = 0.2
FRONT_TOE_UP = -0.25  # rad, foot pitch of the landing foot (negative: toe up)
REAR_HEEL_UP = 0.35  # rad, foot pitch of the rear foot at Tds


def step_length_guess(speed: float) -> float:
    """Template step length, m."""
    return 0.35 + 0.15 * speed


def leg_angles(biped: Biped, hip: np.ndarray, ankle: np.ndarray, foot_pitch: float, pitch: float = 0.0) -> np.ndarray:
    """(hip, knee, ankle) joint angles that put the ankle at ``ankle`` (2,) with the
    foot at ``foot_pitch``, for a hip at ``hip`` (2,) and torso pitch; knee forward."""
    m = biped.model
    thigh = m.body("tibia_1").pos[[0, 2]]
    shank = m.body("foot_1").pos[[0, 2]]
    best = None
    for elbow in (1.0, -1.0):
        phi1, phi2, _ = two_link(
            (np.asarray(ankle) - np.asarray(hip))[None],
            float(np.linalg.norm(thigh)),
            float(np.linalg.norm(shank)),
            elbow,
        )
        femur = phi1[0] - direction(thigh)
        tibia = phi2[0] - direction(shank)
        knee = tibia - femur
        if best is None or knee > best[1]:
            best = (femur - pitch, knee, foot_pitch - tibia)
    return np.array(best)


def _ankle_from(point: np.ndarray | list[float], site_offset: np.ndarray, foot_pitch: float) -> np.ndarray:
    """Ankle position of a foot whose sole point ``site_offset`` (ankle frame) is at ``point``."""
    return cast(np.ndarray, np.asarray(point) - rotate(np.array([foot_pitch]), site_offset)[0])


class _Template:
    """The template step at speed V: the feet's placements and pitches, the hip's path, and the joint angles
    between (:func:`leg_angles`), at the instants the initial guess samples."""

    def __init__(self, biped: Biped, speed: float):
        self.biped, self.speed = biped, speed
        self.d = d = step_length_guess(speed)
        self.step_time = d / speed
        self.ds_time = DS_RATIO * self.step_time
        self.heel = biped.kin.sites["heel_1"].offset
        self.toe = biped.kin.sites["toe_1"].offset
        self.toe_2_x = -(d - biped.sole_length)
        self.x_end = -self.heel[0] + (1 - DS_RATIO) * d / 2  # hip x at T, symmetric stance about the ankle
        self.w_ds = -FRONT_TOE_UP / self.ds_time  # front foot pitch rate in DS
        leg = float(np.linalg.norm(biped.model.body("tibia_1").pos) + np.linalg.norm(biped.model.body("foot_1").pos))
        # hip height: 2 cm below the lowest height where both legs reach at Tds and T
        height = np.inf
        for t, double in ((self.ds_time, True), (self.step_time, False)):
            for ankle, _ in self.feet(t, double):
                dx = abs(self.hip(t, 0.0)[0] - ankle[0])
                height = min(height, ankle[1] + np.sqrt(max(leg**2 - dx**2, 0.0)))
        self.height = height - 0.02

    def feet(self, t: float, double: bool) -> tuple[tuple[np.ndarray, float], tuple[np.ndarray, float]]:
        """(ankle, pitch) of foot 1 and foot 2 at time t, in double support or near T."""
        heel, toe = self.heel, self.toe
        if double:
            p1 = FRONT_TOE_UP + self.w_ds * t
            p2 = REAR_HEEL_UP * (t / self.ds_time) ** 2
            return (_ankle_from([0.0, 0.0], heel, p1), p1), (_ankle_from([self.toe_2_x, 0.0], toe, p2), p2)
        return (_ankle_from([0.0, 0.0], heel, 0.0), 0.0), (
            _ankle_from([self.d, 0.0], heel, FRONT_TOE_UP),
            FRONT_TOE_UP,
        )

    def hip(self, t: float, height: float) -> np.ndarray:
        return np.array([self.x_end - self.speed * (self.step_time - t), height])

    def joints(self, t: float, double: bool) -> dict[str, float]:
        (a1, p1), (a2, p2) = self.feet(t, double)
        h = self.hip(t, self.height)
        q = dict(zip(("hip_1", "knee_1", "ankle_1"), leg_angles(self.biped, h, a1, p1)))
        q.update(zip(("hip_2", "knee_2", "ankle_2"), leg_angles(self.biped, h, a2, p2)))
        q.update(root_pitch=0.0, shoulder_1=0.0, shoulder_2=0.0)
        return q


def initial_guess(biped: Biped, layout: GaitLayout, speed: float) -> np.ndarray:
    """The template's variable vector (layout.size,) for speed V in m/s."""
    tpl = _Template(biped, speed)
    eps = 1e-4 * tpl.step_time
    x = np.zeros(layout.size)
    for group, t, double in (
        ("q_ds", tpl.ds_time, True),
        ("v_ds", tpl.ds_time, True),
        ("q_end", tpl.step_time, False),
        ("v_end", tpl.step_time, False),
    ):
        names = [j for g, js in layout.groups if g == group for j in js]
        if group.startswith("v"):
            before, after = tpl.joints(t - eps, double), tpl.joints(t + eps, double)
            x[layout.slice(group)] = [(after[n] - before[n]) / (2 * eps) for n in names]
        else:
            now = tpl.joints(t, double)
            x[layout.slice(group)] = [now[n] for n in names]
    x[layout.slice("step_length")] = tpl.d
    x[layout.slice("ds_ratio")] = DS_RATIO
    assert isinstance(layout.arms, ArmConfig)  # GaitLayout makes it one
    if layout.arms.swinging_freely:
        x[layout.slice("arm_0")] = 0.0  # arms hanging still: eq. 10 closes them in the solve
    if layout.arms.free:
        x[layout.slice("stiffness")] = 0.0
    lo, hi = layout.bounds()
    return np.clip(x, lo, hi)
