"""The study's configuration: its schema and defaults, the range syntax, and the plan of chains
(docs/spec.md section 5)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pathlib

import numpy as np

from armswing_mj.robot.arms import FREE, ArmConfig
from armswing_mj.robot.params import check_problem

DEFAULT_CONFIG = {
    "speeds": "0.7:2.2:0.1",
    "replay_steps": 10,
    "chains": [
        {"name": "bound", "mode": "bound"},
        {"name": "active", "mode": "active"},
        {"name": "passive", "mode": "passive"},
        {"name": "passive_free_k", "mode": "passive", "stiffness": "free"},
        {"name": "active_free_k", "mode": "active", "stiffness": "free"},
        {"name": "passive_k_scan", "mode": "passive", "speeds": "1.0", "stiffness": "0:250:10"},
    ],
}

QUICK_CONFIG = {
    "speeds": "0.9,1.0,1.1",
    "replay_steps": 3,
    "chains": [{"name": "bound", "mode": "bound"}, {"name": "active", "mode": "active"}],
}

def parse_range(text: str) -> np.ndarray:
    """``START:STOP:STEP`` (STOP included) or a comma list, as an array; ValueError otherwise."""
    try:
        if ":" in text:
            start, stop, step = (float(p) for p in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError
            values = np.round(np.arange(start, stop + step / 2, step), 10)
        else:
            values = np.array([float(p) for p in text.split(",")])
        if not np.all(np.isfinite(values)):
            raise ValueError
        return values
    except ValueError:
        raise ValueError(f"expected START:STOP:STEP with STEP > 0 and STOP >= START, or a comma list of numbers; "
                         f"got {text!r}") from None


@dataclasses.dataclass(frozen=True)
class Chain:
    """(speed m/s, stiffness N m/rad) points of one mode in solve order, each solved from its
    converged neighbours (:func:`neighbours`)."""

    name: str
    arms: ArmConfig  # the chain's arms; ``free``: k optimised at each point (the points' k its start)
    points: tuple[tuple[float, float], ...]
    problem: str = "paper"
    refine: float = 0.0  # stiffness scans: resolution of the peaks' k, N m/rad (0: the grid only)
    branch: str | None = None  # arm modes: follow the "opposite" or the "in phase" arm branch only

    @property
    def mode(self) -> str:
        return self.arms.mode

    def arms_at(self, stiffness: float) -> ArmConfig:
        """The arms of the point of stiffness ``stiffness`` (N m/rad; a free k's start value)."""
        return ArmConfig(self.arms.mode, stiffness, self.arms.free)


def load_config(path: str | os.PathLike | None = None, *, quick: bool = False) -> dict:
    """The study configuration: a JSON file, or the default (paper) or quick one."""
    if path is None:
        return QUICK_CONFIG if quick else DEFAULT_CONFIG
    try:
        config = json.loads(pathlib.Path(path).read_text())
    except FileNotFoundError:
        raise ValueError(f"study config not found: expected an existing JSON file, got {str(path)!r}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"study config {path} is not valid JSON: {exc}") from None
    if not isinstance(config, dict) or not isinstance(config.get("chains"), list) or not config["chains"]:
        raise ValueError(f"study config {path} must be an object with a non-empty list 'chains'")
    return config


def plan(config: dict) -> list[Chain]:
    """The chains of a configuration, points in solve order; ValueError for a bad entry."""
    chains = []
    names = set()
    for entry in config["chains"]:
        name = entry.get("name")
        if not isinstance(name, str) or not name.isidentifier() or name in names:
            raise ValueError(f"each chain needs a unique identifier name; got {name!r}")
        names.add(name)
        speeds = sorted(set(parse_range(str(entry.get("speeds", config.get("speeds", "1.0")))).tolist()))
        if any(not (v > 0) for v in speeds):
            raise ValueError(f"chain {name}: speeds must be > 0 m/s, got {speeds}")
        stiffness = entry.get("stiffness", 0.0)
        free = stiffness == FREE
        ks = [0.0] if free else sorted(set(parse_range(str(stiffness)).tolist()))
        try:  # the one parse of a chain's arms: every k of the chain must make valid arms
            arms = ArmConfig.parse(entry.get("mode"), stiffness if free else 0.0)
            for k in ks:
                ArmConfig(arms.mode, k, free)
        except ValueError as exc:
            raise ValueError(f"chain {name}: {exc}") from None
        if len(ks) > 1 and len(speeds) > 1:
            raise ValueError(f"chain {name}: scan either speeds or stiffness values, not both")
        if len(ks) > 1:  # stiffness scan: in increasing k
            points = [(speeds[0], k) for k in ks]
        else:  # speed chain: anchor nearest 1 m/s, up from it, then down from it
            anchor = int(np.argmin(np.abs(np.array(speeds) - 1.0)))
            order = list(range(anchor, len(speeds))) + list(range(anchor - 1, -1, -1))
            points = [(speeds[i], ks[0]) for i in order]
        problem = check_problem(entry.get("problem", config.get("problem", "paper")))
        refine = entry.get("refine", 0.0)
        if not (isinstance(refine, (int, float)) and not isinstance(refine, bool) and refine >= 0):
            raise ValueError(f"chain {name}: refine must be a resolution >= 0 in N m/rad, got {refine!r}")
        if refine and len(ks) < 2:
            raise ValueError(f"chain {name}: refine applies to stiffness scans only")
        branch = entry.get("branch")
        if branch not in (None, "opposite", "in phase") or (branch and not arms.has_shoulders):
            raise ValueError(f"chain {name}: branch must be 'opposite' or 'in phase' for arm modes; got {branch!r}")
        chains.append(Chain(name, arms, tuple(points), problem, float(refine), branch))
    return chains


def config_hash(config: dict) -> str:
    """First 12 hex digits of the SHA-256 of the configuration as canonical JSON."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:12]


