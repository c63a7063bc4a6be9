"""The replay report as a printed table and as a JSON file."""

from __future__ import annotations

import json
import os
import pathlib

from armswing_mj.robot.atomic import atomic_path


def write_report(path: str | os.PathLike, report: dict) -> pathlib.Path:
    """The report as JSON, written atomically."""
    path = pathlib.Path(path)
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        json.dump(report, f, indent=2, default=float)
    return path


def format_report(report: dict) -> str:
    """A printed table of the checks (value, direction, threshold, unit) and the per-step figures."""
    lines = [(f"replay of {report['gait']['mode']} gait at {report['gait']['speed']} m/s: "
             f"{report['steps_completed']}/{report['steps_requested']} steps, "
             f"{'PASS' if report['passed'] else 'FAIL'}"),
             f"{'check':22s} {'verdict':7s} {'value':>14s} {'':2s} {'threshold':>10s}  unit"]
    for name, c in report["checks"].items():
        value = c["value"] if isinstance(c["value"], str | list) else f"{c['value']:.4g}"
        lines.append(f"{name:22s} {'pass' if c['pass'] else 'FAIL':7s} {value!s:>14s} {c['direction']:2s} "
                     f"{c['threshold']!s:>10s}  {c['unit']}")
    lines.append(f"{'step':>4s} {'rms rad':>8s} {'max rad':>8s} {'fb share':>8s} {'grf rms':>8s} {'slip m':>8s} "
                 f"{'zmp m':>7s} {'settle s':>8s}")
    for s in report["per_step"]:
        lines.append(f"{s['step']:4d} {s['tracking_rms']:8.4f} {s['tracking_max']:8.4f} {s['feedback_share']:8.3f} "
                     f"{s['grf_rms']:8.3f} {s['slip']:8.5f} {s['zmp_margin']:7.4f} {s['settle_time']:8.3f}")
    return "\n".join(lines)
