"""The two support phases of a step and their names, one spelling each (docs/spec.md section 3)."""

from __future__ import annotations

import enum


class Phase(enum.IntEnum):
    """A support phase, as the ``phase`` column of a gait file holds it (an int: arrays compare with it).

    ``DOUBLE``: double support, heel_1 and toe_2 on the floor, foot 1 turning down about its heel until
    the toe impact (its last sample). ``SINGLE``: single support on foot 1, flat, until heel_2 lands."""

    DOUBLE = 0
    SINGLE = 1

    @property
    def key(self) -> str:
        """The name in reports and JSON: ``double_support``, ``single_support``."""
        return f"{self.name.lower()}_support"

    @property
    def short(self) -> str:
        """The suffix of table columns and law names: ``ds``, ``ss``."""
        return "ds" if self is Phase.DOUBLE else "ss"

    @property
    def label(self) -> str:
        """The name in figures and text: ``double support``, ``single support``."""
        return f"{self.name.lower()} support"
