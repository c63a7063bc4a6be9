"""A gait's structure as data: its phases, each with its contacts and the transition into the next
(docs/spec.md section 3), and the names of the phases, one spelling each.

A gait is a sequence of :class:`PhaseSpec`: in each, each foot is held one way (:class:`Hold`: flat,
turning about its heel or its toe, or off the floor) and the phase ends as a point of a foot meets the
floor (:class:`Transition`: with an impact or without one). After the last phase the legs swap and the
cycle starts again. The optimiser's per-sample functions (:mod:`armswing_mj.optim.samples`), MuJoCo's
laws (:mod:`armswing_mj.robot.laws`), the consistency check and the whole-body controller
(:mod:`armswing_mj.walk`) read the contacts of a phase from here. :data:`WALK` is the paper's step.
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any

import numpy as np

#: The sole's contact points (the MJCF's contact spheres and sites of the same names), foot 1 then foot 2.
CONTACTS = ("heel_1", "toe_1", "heel_2", "toe_2")


class Phase(enum.IntEnum):
    """A support phase, as the ``phase`` column of a gait file holds it (an int: arrays compare with it).

    ``DOUBLE``: double support, heel_1 and toe_2 on the floor, foot 1 turning down about its heel until
    the toe impact (its last sample). ``SINGLE``: single support on foot 1, flat, until heel_2 lands (or,
    with heel-off, until heel_1 rises). ``TOE``: single support on the toe of foot 1, the foot turning
    about it, its heel risen (heel-off)."""

    DOUBLE = 0
    SINGLE = 1
    TOE = 2

    @property
    def key(self) -> str:
        """The name in reports and JSON: ``double_support``, ``single_support``, ``toe_support``."""
        return f"{self.name.lower()}_support"

    @property
    def short(self) -> str:
        """The suffix of table columns and law names: ``ds``, ``ss``, ``toe``."""
        return {Phase.DOUBLE: "ds", Phase.SINGLE: "ss", Phase.TOE: "toe"}[self]

    @property
    def label(self) -> str:
        """The name in figures and text: ``double support``, ``single support``."""
        return f"{self.name.lower()} support"


class Hold(enum.Enum):
    """How a foot meets the floor during a phase (in the plane: a pinned point leaves the foot one
    rotation; two pinned points weld it)."""

    FLAT = "flat"  #: heel and toe on the floor, the foot still
    HEEL = "heel"  #: the heel pinned, the foot turning about it
    TOE = "toe"  #: the toe pinned, the foot turning about it
    OFF = "off"  #: no point on the floor

    def points(self, foot: int) -> tuple[str, ...]:
        """The sole points of foot ``foot`` (1 or 2) this hold pins: ``heel_1``, ``toe_1``..."""
        return {
            Hold.FLAT: (f"heel_{foot}", f"toe_{foot}"),
            Hold.HEEL: (f"heel_{foot}",),
            Hold.TOE: (f"toe_{foot}",),
            Hold.OFF: (),
        }[self]

    def pivot(self, foot: int) -> str | None:
        """The point whose position and velocity the constraint rows fix (a flat foot: its heel, and
        its rotation); None off the floor."""
        points = self.points(foot)
        return points[0] if points else None

    def touched(self, point: str) -> Hold:
        """The hold once ``point`` (a heel or a toe of this foot) also meets the floor."""
        kind = point.split("_")[0]
        if self is Hold.OFF:
            return Hold.HEEL if kind == "heel" else Hold.TOE
        if (self, kind) in ((Hold.HEEL, "toe"), (Hold.TOE, "heel")):
            return Hold.FLAT
        raise ValueError(f"a foot held {self.value} cannot touch the floor with its {kind}")

    def lifted(self, point: str) -> Hold:
        """The hold once ``point`` (a heel or a toe on the floor) leaves it."""
        kind = point.split("_")[0]
        if self is Hold.FLAT:
            return Hold.TOE if kind == "heel" else Hold.HEEL
        if (self, kind) in ((Hold.HEEL, "heel"), (Hold.TOE, "toe")):
            return Hold.OFF
        raise ValueError(f"a foot held {self.value} has no {kind} on the floor to lift")


class Transition(enum.Enum):
    """How a phase ends: its point meets the floor (with or without impact) or leaves it."""

    IMPACT = "impact"  #: the point arrives with velocity: the velocities jump (eq. 5), the positions are continuous
    IMPACTLESS = "impactless"  #: the point arrives still: the state is continuous
    LIFT = "lift"  #: the point leaves the floor from rest (a heel rising): the state is continuous

    @property
    def touches(self) -> bool:
        """The point meets the floor (not: leaves it)."""
        return self is not Transition.LIFT


@dataclasses.dataclass(frozen=True)
class PhaseSpec:
    """One phase of a gait.

    Attributes:
      phase: its name (the gait file's ``phase`` column).
      holds: (foot 1, foot 2): how each foot meets the floor during the phase; foot 1 is the
        step's stance (front) foot, at x in [0, Lp].
      point: the point whose contact changes at the phase's end: it meets the floor (``toe_1``: the toe
        impact) or leaves it (``heel_1``: heel-off).
      ends: the transition there.
      duration: the optimisation variable of the phase's duration (``ds_ratio``: Tds / T; ``toe_share``:
        the toe support's share of T - Tds); None for the phase that takes the rest.
    """

    phase: Phase
    holds: tuple[Hold, Hold]
    point: str
    ends: Transition
    duration: str | None = None

    def __post_init__(self) -> None:
        if self.point not in CONTACTS:
            raise ValueError(f"the phase's point must be one of {CONTACTS}; got {self.point!r}")
        if self.ends.touches and self.point in self.pinned:
            raise ValueError(f"{self.point} is on the floor throughout the phase; it cannot touch it at the end")
        if not self.ends.touches and self.point not in self.pinned:
            raise ValueError(f"{self.point} is off the floor during the phase; it cannot leave it at the end")

    @property
    def pinned(self) -> tuple[str, ...]:
        """The points on the floor during the phase: ``heel_1``, ``toe_2``..."""
        return tuple(p for foot, hold in enumerate(self.holds, start=1) for p in hold.points(foot))

    @property
    def off(self) -> tuple[str, ...]:
        """The sole points held off the floor during the phase (a point that touches the floor at the end among them)."""
        return tuple(p for p in CONTACTS if p not in self.pinned)

    @property
    def end_holds(self) -> tuple[Hold, Hold]:
        """The holds at the phase's last instant: its point on the floor too, or no longer."""
        foot = int(self.point[-1])
        holds = list(self.holds)
        hold = holds[foot - 1]
        holds[foot - 1] = hold.touched(self.point) if self.ends.touches else hold.lifted(self.point)
        return holds[0], holds[1]


@dataclasses.dataclass(frozen=True)
class GaitStructure:
    """A gait: its phases in order; after the last, the legs swap (foot 2 becomes foot 1) and the step
    repeats, moved forward by the step length d."""

    name: str
    phases: tuple[PhaseSpec, ...]

    def spec(self, phase: Phase) -> PhaseSpec:
        """The :class:`PhaseSpec` of ``phase``."""
        for s in self.phases:
            if s.phase is phase:
                return s
        raise ValueError(
            f"the {self.name} gait has no {phase.label} phase; it has {[s.phase.key for s in self.phases]}"
        )

    @property
    def toe_support(self) -> bool:
        """A phase on the stance toe (heel-off)."""
        return any(s.phase is Phase.TOE for s in self.phases)

    def check_arms(self, mode: str) -> None:
        """ValueError unless the structure is written for arm mode ``mode``: toe support takes bound or active
        arms (passive arms' integration beside the foot's rotation is not written yet)."""
        if self.toe_support and mode == "passive":
            raise ValueError(
                f"the {self.name} gait takes bound or active arms (passive arms in toe support are not written "
                f"yet); got {mode}"
            )

    @property
    def durations(self) -> tuple[str, ...]:
        """The variables of the phases' durations (shares of T), in phase order."""
        return tuple(s.duration for s in self.phases if s.duration is not None)

    def check_samples(self, phase: np.ndarray, where: str) -> None:
        """A ``phase`` column (N,) of integers that holds every phase of the gait, in its order; else ValueError."""
        order = [int(s.phase) for s in self.phases]
        values = np.asarray(phase)
        runs = [int(v) for i, v in enumerate(values) if i == 0 or v != values[i - 1]]
        if not np.issubdtype(values.dtype, np.integer) or runs != order:
            names = " then ".join(f"{int(s.phase)} ({s.phase.short.upper()})" for s in self.phases)
            raise ValueError(
                f"{where}: phase must hold the {self.name} gait's phases, integers {names}; got the runs "
                f"{runs} ({values.dtype})"
            )

    def following(self, spec: PhaseSpec) -> PhaseSpec:
        """The phase after ``spec`` (the first one after the last: the next step)."""
        i = self.phases.index(spec)
        return self.phases[(i + 1) % len(self.phases)]


def floor_spot(point: str, step_length: Any, sole_length: float) -> Any:
    """Where a sole point rests on the floor in a step, x in m: foot 1 at [0, Lp] (heel_1 at the origin),
    the rear foot's toe_2 at -(d - Lp) and the landing heel_2 at d (``step_length`` d a float, or the
    optimiser's symbol)."""
    return {"heel_1": 0.0, "toe_1": sole_length, "toe_2": -(step_length - sole_length), "heel_2": step_length}[point]


#: The paper's step: double support (heel_1 and toe_2 on the floor, foot 1 turning down about its heel)
#: until toe_1's impact, then single support on foot 1 flat until heel_2 lands without impact.
WALK = GaitStructure(
    "walk",
    (
        PhaseSpec(Phase.DOUBLE, (Hold.HEEL, Hold.TOE), "toe_1", Transition.IMPACT, duration="ds_ratio"),
        PhaseSpec(Phase.SINGLE, (Hold.FLAT, Hold.OFF), "heel_2", Transition.IMPACTLESS),
    ),
)

#: Walking with heel-off (the paper's perspective, Sect. 5): as :data:`WALK`, but single support on foot 1 flat
#: ends as heel_1 rises from rest, and a toe support follows, foot 1 turning about its toe (its rotation
#: unactuated), until heel_2 lands without impact; the toe support's share of T - Tds a variable, zero
#: allowed (the flat-foot walk).
HEEL_OFF = GaitStructure(
    "heel_off",
    (
        WALK.phases[0],
        PhaseSpec(Phase.SINGLE, (Hold.FLAT, Hold.OFF), "heel_1", Transition.LIFT),
        PhaseSpec(Phase.TOE, (Hold.TOE, Hold.OFF), "heel_2", Transition.IMPACTLESS, duration="toe_share"),
    ),
)

#: The gait structures by name (a gait file's ``meta.structure``).
STRUCTURES = {s.name: s for s in (WALK, HEEL_OFF)}


def structure_named(name: str | None) -> GaitStructure:
    """The structure of a name (None: :data:`WALK`, what a file written before structures holds); else ValueError."""
    if name is None:
        return WALK
    if name not in STRUCTURES:
        raise ValueError(f"gait structure must be one of {', '.join(STRUCTURES)}; got {name!r}")
    return STRUCTURES[name]
