"""The replay report as a printed table and as a JSON file."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
from typing import Any

from armswing_mj.robot.atomic import atomic_path


def write_report(path: str | os.PathLike, report: dict) -> pathlib.Path:
    """The report as JSON, written atomically."""
    path = pathlib.Path(path)
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(report, f, indent=2, default=float)
    return path


def _check_lines(checks: dict) -> list[str]:
    lines = [f"{'check':22s} {'verdict':7s} {'value':>14s} {'':2s} {'threshold':>10s}  unit"]
    for name, c in checks.items():
        value = c["value"] if isinstance(c["value"], str | list) else f"{c['value']:.4g}"
        lines.append(
            f"{name:22s} {'pass' if c['pass'] else 'FAIL':7s} {value!s:>14s} {c['direction']:2s} "
            f"{c['threshold']!s:>10s}  {c['unit']}"
        )
    return lines


def format_report(report: dict) -> str:
    """Printed tables: consistency (its checks and per-phase figures), then walkability (its checks,
    value, direction, threshold and unit, and the per-step figures)."""
    verdict = {True: "PASS", False: "FAIL"}
    lines = [f"replay of {report['gait']['mode']} gait at {report['gait']['speed']} m/s: {verdict[report['passed']]}"]
    if "consistency" in report:
        lines.append(
            f"consistency (open loop, contacts as equality constraints, no gains): {verdict[report['consistent']]}"
        )
        lines += _check_lines(report["consistency"]["checks"])
        lines.append(
            f"{'phase':16s} {'s':>6s} {'defect rad/s^2':>14s} {'peak qdd':>9s} {'force m g':>10s} "
            f"{'end rad':>8s} {'end rad/s':>9s}  first touch"
        )
        for name, f in report["consistency"]["phases"].items():
            touch = "none" if f["first_touch"] is None else f"{f['first_touch']:.4f} s"
            lines.append(
                f"{name:16s} {f['duration']:6.3f} {f['acceleration_defect']:14.3g} "
                f"{f['peak_acceleration']:9.4g} {f['force_rms']:10.2g} "
                f"{f['end_angle_error']:8.3g} {f['end_rate_error']:9.3g}  {touch}"
            )
    controller = report.get("controller", {}).get("name", "joint-pd")
    lines.append(
        f"walkability ({report['steps_completed']}/{report['steps_requested']} steps in MuJoCo's contacts, "
        f"{controller} controller, gains x {report.get('gain_scale', 1.0):g}): "
        f"{verdict[report.get('walkable', report['passed'])]}"
    )
    if "controller" in report:
        c = report["controller"]
        lines.append(f"  controller: {c['description']}")
        if "qp_solves" in c:
            lines.append(
                f"  {c['qp_solves']} QPs (one per control period), {c['qp_failures']} unsolved "
                f"(those periods kept the last correction)"
            )
    lines += _check_lines(report["checks"])
    lines.append(
        f"{'step':>4s} {'rms rad':>8s} {'max rad':>8s} {'fb share':>8s} {'grf rms':>8s} {'slip m':>8s} "
        f"{'lift mm':>7s} {'cop m':>7s} {'settle s':>8s}"
    )
    for s in report["per_step"]:
        lines.append(
            f"{s['step']:4d} {s['tracking_rms']:8.4f} {s['tracking_max']:8.4f} {s['feedback_share']:8.3f} "
            f"{s['grf_rms']:8.3f} {s['slip']:8.5f} {1000 * s['foot_lift']:7.3f} {s['zmp_margin']:7.4f} "
            f"{s['settle_time']:8.3f}"
        )
    return "\n".join(lines)


@dataclasses.dataclass(frozen=True)
class Report:
    """A replay's verdicts and figures (the dict of :func:`armswing_mj.walk.replay.replay`), and its run.

    ``passed`` is ``consistent and walkable``; ``failed`` names every failed check (consistency checks
    prefixed ``consistency_``); ``str(report)`` is the printed table; ``data`` the JSON-able dict.
    """

    data: dict
    run: Any = dataclasses.field(repr=False, default=None)

    @property
    def passed(self) -> bool:
        return bool(self.data["passed"])

    @property
    def consistent(self) -> bool:
        return bool(self.data["consistent"])

    @property
    def walkable(self) -> bool:
        return bool(self.data["walkable"])

    @property
    def checks(self) -> dict:
        """Walkability checks by name: value, threshold, direction (<= or >=), unit, pass."""
        return self.data["checks"]

    @property
    def failed(self) -> list[str]:
        """The failed checks' names: ``consistency_<check>`` for consistency's, the walkability's as they are
        (the spelling of a study row's ``replay_failed`` and of ``armswing check``)."""
        names = [f"consistency_{k}" for k, c in self.data["consistency"]["checks"].items() if not c["pass"]]
        return names + [k for k, c in self.data["checks"].items() if not c["pass"]]

    def write(self, path: str | os.PathLike) -> pathlib.Path:
        """The report as JSON (atomically)."""
        return write_report(path, self.data)

    def __str__(self) -> str:
        return format_report(self.data)
