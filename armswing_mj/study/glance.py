"""A study's results at a glance: each arm configuration at 1 m/s on the paper's problem beside the same on
``margins`` (C, step, arm swing), read from the study's rows; the table docs/results.md and the report show."""

from __future__ import annotations

from armswing_mj.study.grouping import by_problem, converged_rows, scan_groups
from armswing_mj.study.storage import StudyRow

#: The glance's speed, m/s.
SPEED = 1.0
#: Row order: (mode, free stiffness).
ORDER = (("bound", False), ("active", False), ("passive", False), ("active", True), ("passive", True))


def _at_speed(chains) -> dict[tuple[str, bool], StudyRow]:
    """(mode, free k) -> the converged row at :data:`SPEED` of a chain that is no stiffness scan (a speed
    chain or a single point; the first such chain's)."""
    scans = {name for group in scan_groups(chains) for name in group}
    out: dict[tuple[str, bool], StudyRow] = {}
    for name, rs in chains.items():
        if name in scans:
            continue
        for r in converged_rows(rs):
            if abs(r["speed"] - SPEED) < 1e-9:
                out.setdefault((r["mode"], bool(r.get("free_stiffness"))), r)
    return out


def _label(mode: str, free: bool, row: StudyRow | None = None) -> str:
    if mode == "bound":
        return "bound"
    if free:
        return f"{mode}, free k ({row['stiffness']:.2f} N m/rad)" if row else f"{mode}, free k"
    return f"{mode}, k = {row['stiffness']:g}" if row and row["stiffness"] else mode


def _cells(row: StudyRow | None) -> list[str]:
    """C, step d (T), arm swing of a row ("" cells for none)."""
    if row is None:
        return ["", "", ""]
    swing = f"{row['arm_amplitude']:.1f} deg, {row['arm_phase']}" if row["mode"] != "bound" else ""
    return [f"{row['criterion']:.1f}", f"{row['step_length']:.3f} m ({row['step_time']:.3f} s)", swing]


def glance_lines(everything: dict[str, list[StudyRow]]) -> list[str]:
    """Markdown table: per arm configuration at 1 m/s, the `paper` optimum (C N^2 m s, d (T), arm swing)
    and the `margins` one; then the lowest C of the paper problem's stiffness scans at 1 m/s (the first
    resonance, Fig. 12). [] when the study has no `paper` speed chain through 1 m/s."""
    variants = by_problem(everything)
    paper, margins = _at_speed(variants.get("paper", {})), _at_speed(variants.get("margins", {}))
    if not paper:
        return []
    lines = [
        f"| arms (V = {SPEED:g} m/s) | `paper` C | step d (T) | arm swing | `margins` C | step d (T) | arm swing |",
        "|---|---|---|---|---|---|---|",
    ]
    for key in ORDER:
        if key in paper:
            cells = [_label(*key, paper[key])] + _cells(paper[key]) + _cells(margins.get(key))
            lines.append("| " + " | ".join(cells) + " |")
    scans = [
        r
        for group in scan_groups(variants.get("paper", {}))
        for rs in group.values()
        for r in converged_rows(rs)
        if abs(r["speed"] - SPEED) < 1e-9
    ]
    if scans:
        best = min(scans, key=lambda r: r["criterion"])
        label = f"{best['mode']}, k = {best['stiffness']:g} (the k scans' lowest C)"
        lines.append("| " + " | ".join([label] + _cells(best) + _cells(None)) + " |")
    return lines
