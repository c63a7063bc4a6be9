"""Counts the findings of a table of gait files share: a flag per folder, the failed checks by how many
gaits fail each, and findings as markdown bullets (the consistency, validation and push tables)."""

from __future__ import annotations

import pathlib
from collections.abc import Callable, Sequence

#: The columns that name a table's gait file and its problem, first in the consistency and validation tables.
GAIT_COLUMNS = ("gait_file", "problem", "mode", "speed", "stiffness")


def folder_of(gait_file: str) -> str:
    """The folder of a table's gait file (its path as the table writes it, with /)."""
    return str(pathlib.PurePosixPath(gait_file).parent)


def per_folder(rows: Sequence[dict], flag: str, folder_of: Callable[[str], str] = folder_of) -> list[str]:
    """A line per folder (``folder_of`` a gait file) of the rows' gait files, in their order: how many of
    its gaits have ``flag``."""
    out = []
    for folder in dict.fromkeys(folder_of(r["gait_file"]) for r in rows):
        sub = [r for r in rows if folder_of(r["gait_file"]) == folder]
        out.append(f"  {folder}/: {sum(r[flag] for r in sub)} of {len(sub)}.")
    return out


def failed_checks(rows: Sequence[dict], title: str) -> list[str]:
    """The line naming each failed check (``failed_checks``, space-separated) with the gaits failing it,
    most first, after ``title`` (none if no check failed)."""
    failed: dict[str, int] = {}
    for r in rows:
        for c in r["failed_checks"].split():
            failed[c] = failed.get(c, 0) + 1
    if not failed:
        return []
    return [f"{title}: " + ", ".join(f"{c} {k}" for c, k in sorted(failed.items(), key=lambda x: -x[1])) + "."]


def bullets(findings: Sequence[str]) -> list[str]:
    """Findings as markdown bullets, a line indented by two spaces as a sub-bullet."""
    return [f"- {f}" if not f.startswith("  ") else f"  - {f.strip()}" for f in findings]


def findings_section(findings: Sequence[str]) -> list[str]:
    """A report's findings section: its heading and the findings as bullets."""
    return ["## Findings", "", *bullets(findings)]
