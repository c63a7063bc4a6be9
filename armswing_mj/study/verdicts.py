"""A finding of the paper beside our figures, and its verdict computed from them (the findings table of
a study's report: :mod:`armswing_mj.study.findings`, :mod:`armswing_mj.study.magnitudes`)."""

from __future__ import annotations

from typing import NamedTuple

#: The verdicts of a finding.
REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not reproduced"
#: The verdict of a finding whose law lies outside every scan of the study: no row could test it.
NOT_SCANNED = "not scanned"


class Finding(NamedTuple):
    """One of the paper's findings (with its figure) beside our figures, and the verdict computed from them."""

    claim: str
    figures: str
    verdict: str


def verdict(every: bool, some: bool) -> str:
    """:data:`REPRODUCED` if every check of a finding holds, :data:`PARTLY` if some do, else :data:`NOT_REPRODUCED`."""
    return REPRODUCED if every else PARTLY if some else NOT_REPRODUCED
