"""The study's configuration: its schema (:class:`StudyConfig`, each chain a :class:`Chain`), the range
syntax, and the plan of chains (docs/spec.md section 5); the shipped configurations are in :mod:`armswing_mj.study.defaults`."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
from typing import Any

import numpy as np

from armswing_mj.optim.result import DEFAULT_METHOD, Method
from armswing_mj.robot.arms import FREE, ArmConfig
from armswing_mj.robot.params import (
    DEFAULT_LIMITS,
    DEFAULT_SAMPLES,
    DEFAULT_STARTS,
    MAX_ITERATIONS,
    OPEN_LIMITS,
    SAMPLES_RULE,
    GaitLimits,
    check_problem,
    check_samples,
    check_speed,
    problem_limits,
)
from armswing_mj.study.defaults import DEFAULT_CONFIG, QUICK_CONFIG

#: The local solvers a configuration may name (:class:`armswing_mj.optim.result.Method`).
METHODS = tuple(m.value for m in Method)
#: Values a range may hold at most (a study of more points is a mistake, not a plan).
MAX_RANGE_VALUES = 1000
#: The keys of a study configuration and of one of its chains, and what each must be.
CONFIG_KEYS = {
    "speeds": "a range",
    "replay_steps": "an integer >= 1",
    "problem": "a problem variant",
    "method": f"the local solver, {' or '.join(repr(m) for m in METHODS)} (default {DEFAULT_METHOD.value!r})",
    "chains": "a non-empty list of chains",
}
CHAIN_KEYS = {
    "name": "an identifier",
    "mode": "an arm mode",
    "speeds": "a range",
    "stiffness": "a range of N m/rad or 'free'",
    "problem": "a problem variant",
    "refine": "a resolution >= 0 in N m/rad",
    "branch": "'opposite' or 'in phase'",
    "limits": f"an object of limits ({', '.join(OPEN_LIMITS)}), set on top of the problem's margins",
    "seeds": "a list of other chains' names (solved first; their least-C gait at a point's speed "
    "is one more start of the point)",
    "cold": "a range of the chain's speeds whose points also run the default multi-start besides their warm starts",
    "samples": SAMPLES_RULE,
    "max_iterations": f"an integer >= 1: the solver's iterations per start, its restarts included "
    f"(default {MAX_ITERATIONS})",
    "starts": f"an integer >= 1: the starts of the default multi-start where a point runs one (default {DEFAULT_STARTS})",
    "continuation": "'down' or 'up': a stiffness scan that follows one branch in that direction from the "
    "seeds' optimum at its first k, each point started only from the nearest converged "
    "one before it (no multi-start, no second pass)",
}


def parse_range(text: str) -> np.ndarray:
    """``START:STOP:STEP`` (STOP included) or a comma list, as an array of at most MAX_RANGE_VALUES
    values; ValueError otherwise."""
    try:
        if ":" in text:
            start, stop, step = (float(p) for p in text.split(":"))
            if not (np.isfinite([start, stop, step]).all() and step > 0 and stop >= start):
                raise ValueError
            if (stop - start) / step + 1 > MAX_RANGE_VALUES:
                raise ValueError(
                    f"a range holds at most {MAX_RANGE_VALUES} values; {text!r} holds {(stop - start) / step + 1:.3g}"
                )
            values = np.round(np.arange(start, stop + step / 2, step), 10)
        else:
            values = np.array([float(p) for p in text.split(",")])
        if not np.all(np.isfinite(values)) or len(values) > MAX_RANGE_VALUES:
            raise ValueError
        return values
    except ValueError as exc:
        if str(exc).startswith("a range holds"):
            raise
        raise ValueError(
            f"expected START:STOP:STEP with STEP > 0 and STOP >= START, or a comma list of at most "
            f"{MAX_RANGE_VALUES} numbers; got {text!r}"
        ) from None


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
    seeds: tuple[str, ...] = ()  # chains solved before this one: their least-C gait at a point's speed starts it
    cold: tuple[float, ...] = ()  # speeds (m/s) whose points run the default multi-start besides their warm starts
    samples: tuple[int, int] = DEFAULT_SAMPLES  # (n_ds, n_ss) of the chain's problems
    max_iterations: int = MAX_ITERATIONS  # the solver's iterations per start (finer samples need more)
    starts: int = DEFAULT_STARTS  # the default multi-start's starts (the guesses, then Sobol points)
    continuation: str = (
        ""  # stiffness scans: "down" or "up", one branch followed from the seeds' optimum at the first k
    )
    method: str = DEFAULT_METHOD.value  # the local solver of every start (the configuration's "method")
    #: the chain's ``limits`` as given, (key, value) pairs: set on top of the problem's margins when it solves
    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def limits(self) -> GaitLimits:
        """The chain's setting of the limits on the default ones, the problem's margins apart (what tells a
        sensitivity study's settings apart)."""
        return DEFAULT_LIMITS.replaced(dict(self.overrides))

    @property
    def mode(self) -> str:
        return self.arms.mode

    @property
    def solved_limits(self) -> GaitLimits:
        """The limits its points are solved under: the problem variant's, then the chain's ``limits`` on top."""
        return problem_limits(self.problem).replaced(dict(self.overrides))

    def arms_at(self, stiffness: float) -> ArmConfig:
        """The arms of the point of stiffness ``stiffness`` (N m/rad; a free k's start value)."""
        return ArmConfig(self.arms.mode, stiffness, self.arms.free)


def load_config(
    path: str | os.PathLike | None = None, *, quick: bool = False, limits: dict[str, Any] | None = None
) -> StudyConfig:
    """The study configuration, parsed: a JSON file, or the default (paper) or quick one; ``limits`` (the
    keys of ``OPEN_LIMITS``, the command line's ``--limit``) set on every chain, over its own."""
    if path is None:
        return StudyConfig.from_json(_with_limits(QUICK_CONFIG if quick else DEFAULT_CONFIG, limits))
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_CONFIG_BYTES + 1)  # bounded: /dev/zero or a huge file is refused, not read
    except (FileNotFoundError, IsADirectoryError):
        raise ValueError(f"study config not found: expected an existing JSON file, got {str(path)!r}") from None
    if len(raw) > MAX_CONFIG_BYTES:
        raise ValueError(f"study config {path} is larger than {MAX_CONFIG_BYTES} bytes: expected a small JSON file")
    try:
        config = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"study config {path} is not UTF-8 text: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"study config {path} is not valid JSON: {exc}") from None
    except RecursionError:
        raise ValueError(f"study config {path} is nested too deeply: expected a configuration") from None
    return StudyConfig.from_json(_with_limits(config, limits), f"study config {path}")


def _with_limits(config: object, limits: dict[str, Any] | None) -> object:
    """``config`` with ``limits`` merged into every chain's (as given: a bad config is the parser's to name)."""
    if not limits or not isinstance(config, dict) or not isinstance(config.get("chains"), list):
        return config
    chains = [
        {**c, "limits": {**c.get("limits", {}), **limits}} if isinstance(c, dict) else c for c in config["chains"]
    ]
    return {**config, "chains": chains}


#: The largest study configuration read, bytes (the default one is 2 kB).
MAX_CONFIG_BYTES = 1 << 20


#: A chain's name: it names the chain's folders of rows and gaits, so a safe, bounded file name.
CHAIN_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    """A study configuration, typed: the study's own keys (:data:`CONFIG_KEYS`) and its chains, each
    planned (:class:`Chain`: its keys of :data:`CHAIN_KEYS` parsed and checked once)."""

    chains: tuple[Chain, ...]
    replay_steps: int = 10  #: walkability steps of each point's replay
    problem: str = "paper"  #: every chain's problem variant unless the chain names its own
    method: str = DEFAULT_METHOD.value  #: the local solver of every start
    speeds: str = "1.0"  #: every chain's speed range (m/s) unless the chain names its own
    #: the JSON object as given: the study folder's config.json, and its :func:`config_hash`
    raw: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_json(cls, raw: object, where: str | None = None) -> StudyConfig:
        """The configuration of a JSON object; ValueError naming ``where`` (if given) and the key."""
        try:
            return cls._parse(raw)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}" if where else str(exc)) from None

    @classmethod
    def _parse(cls, raw: object) -> StudyConfig:
        if not isinstance(raw, dict):
            raise ValueError(f"must be a JSON object, got {type(raw).__name__}")
        for key in raw:
            if key not in CONFIG_KEYS:
                raise ValueError(f"unknown key {key!r}; keys are {', '.join(CONFIG_KEYS)}")
        entries = raw.get("chains")
        if not isinstance(entries, list) or not entries:
            raise ValueError(f"'chains' must be {CONFIG_KEYS['chains']}, got {entries!r}")
        steps = raw.get("replay_steps", 10)
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"'replay_steps' must be {CONFIG_KEYS['replay_steps']}, got {steps!r}")
        method = raw.get("method", DEFAULT_METHOD.value)
        if method not in METHODS:
            raise ValueError(f"'method' must be {CONFIG_KEYS['method']}, got {method!r}")
        for i, entry in enumerate(entries):
            _check_entry(i, entry, raw)
        study = {"speeds": str(raw.get("speeds", "1.0")), "problem": raw.get("problem", "paper")}
        names: set[str] = set()
        chains = []
        for entry in entries:
            chains.append(_chain(entry, names, method=method, **study))
            names.add(chains[-1].name)
        _check_seeds(chains)
        _check_continuation_start(chains)
        return cls(tuple(chains), steps, study["problem"], method, study["speeds"], raw)


def plan(config: dict | StudyConfig) -> list[Chain]:
    """The chains of a configuration, points in solve order; ValueError for a bad entry."""
    return list((config if isinstance(config, StudyConfig) else StudyConfig.from_json(config)).chains)


def _check_entry(i: int, entry: object, config: dict) -> None:
    """A chain entry's shape: an object of known keys, its speeds and stiffness texts or numbers."""
    if not isinstance(entry, dict):
        raise ValueError(f"chains[{i}] must be an object, got {entry!r}")
    for key in entry:
        if key not in CHAIN_KEYS:
            raise ValueError(f"chains[{i}]: unknown key {key!r}; keys are {', '.join(CHAIN_KEYS)}")
    for key in ("speeds", "stiffness"):
        value = entry.get(key, config.get(key, "1.0") if key == "speeds" else 0.0)
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise ValueError(f"chains[{i}].{key} must be {CHAIN_KEYS[key]}, got {value!r}")


def _chain(entry: dict, names: set[str], *, speeds: str, problem: str, method: str) -> Chain:
    """One chain entry planned: each key parsed by its own rule, then the points in solve order."""
    name = _name(entry.get("name"), names)
    try:
        return _chain_of(name, entry, speeds=speeds, problem=problem, method=method)
    except ValueError as exc:
        raise ValueError(f"chain {name}: {exc}") from None


def _name(name: object, names: set[str]) -> str:
    if not isinstance(name, str) or not CHAIN_NAME.fullmatch(name) or name in names:
        shown = name if not isinstance(name, str) or len(name) <= 80 else f"{name[:40]}... ({len(name)} characters)"
        raise ValueError(
            f"each chain needs a unique name of 1-64 ASCII letters, digits and _ (not a digit first), "
            f"a folder name in the study; got {shown!r}"
        )
    return name


def _chain_of(name: str, entry: dict, *, speeds: str, problem: str, method: str) -> Chain:
    vs = _speeds(entry.get("speeds", speeds))
    stiffness = entry.get("stiffness", 0.0)
    arms, ks = _arms(entry.get("mode"), stiffness)
    if len(ks) > 1 and len(vs) > 1:
        raise ValueError("scan either speeds or stiffness values, not both")
    continuation = _continuation(entry, ks)
    refine = entry.get("refine", 0.0)
    if not (isinstance(refine, (int, float)) and not isinstance(refine, bool) and refine >= 0):
        raise ValueError(f"refine must be a resolution >= 0 in N m/rad, got {refine!r}")
    if refine and len(ks) < 2:
        raise ValueError("refine applies to stiffness scans only")
    branch = entry.get("branch")
    if branch not in (None, "opposite", "in phase") or (branch and not arms.has_shoulders):
        raise ValueError(f"branch must be 'opposite' or 'in phase' for arm modes; got {branch!r}")
    seeds = entry.get("seeds", [])
    if not (isinstance(seeds, list) and all(isinstance(n, str) for n in seeds)) or name in seeds:
        raise ValueError(f"seeds must be {CHAIN_KEYS['seeds']}, got {seeds!r}")
    return Chain(
        name,
        arms,
        _points(vs, ks, continuation),
        problem=check_problem(entry.get("problem", problem)),
        refine=float(refine),
        branch=branch,
        overrides=_overrides(entry.get("limits", {})),
        seeds=tuple(seeds),
        cold=_cold(entry, vs),
        samples=check_samples(entry.get("samples", list(DEFAULT_SAMPLES))),
        max_iterations=_count(entry.get("max_iterations", MAX_ITERATIONS), "max_iterations"),
        starts=_count(entry.get("starts", DEFAULT_STARTS), "starts"),
        continuation=continuation,
        method=method,
    )


def _speeds(text: object) -> list[float]:
    try:
        speeds = sorted(set(parse_range(str(text)).tolist()))
    except ValueError as exc:
        raise ValueError(f"speeds: {exc}") from None
    if any(not (v > 0) for v in speeds):
        raise ValueError(f"speeds must be > 0 m/s, got {speeds}")
    for v in speeds:
        check_speed(v)
    return speeds


def _arms(mode: object, stiffness: object) -> tuple[ArmConfig, list[float]]:
    """The one parse of a chain's arms, and its k values (N m/rad; [0] for a free k): every k must make
    valid arms."""
    free = stiffness == FREE
    try:
        ks = [0.0] if free else sorted(set(parse_range(str(stiffness)).tolist()))
    except ValueError as exc:
        raise ValueError(f"stiffness: {exc}") from None
    arms = ArmConfig.parse(mode, stiffness if free else 0.0)
    for k in ks:
        ArmConfig(arms.mode, k, free)
    return arms, ks


def _continuation(entry: dict, ks: list[float]) -> str:
    continuation = entry.get("continuation", "")
    if continuation not in ("", "down", "up") or (continuation and (len(ks) < 2 or not entry.get("seeds"))):
        raise ValueError(
            f"continuation must be 'down' or 'up', on a stiffness scan with seeds; "
            f"got {continuation!r} on {len(ks)} k value{'s' * (len(ks) != 1)} with seeds "
            f"{entry.get('seeds', [])!r}"
        )
    if continuation and "cold" in entry:
        raise ValueError(f"a continuation runs no multi-start; got cold {entry['cold']!r}")
    return str(continuation)


def _points(speeds: list[float], ks: list[float], continuation: str) -> tuple[tuple[float, float], ...]:
    """The chain's (speed, k) points in solve order: a stiffness scan in increasing k (decreasing, continued
    down); a speed chain from the speed nearest 1 m/s up, then down from it."""
    if len(ks) > 1:
        return tuple((speeds[0], k) for k in (ks[::-1] if continuation == "down" else ks))
    anchor = int(np.argmin(np.abs(np.array(speeds) - 1.0)))
    order = list(range(anchor, len(speeds))) + list(range(anchor - 1, -1, -1))
    return tuple((speeds[i], ks[0]) for i in order)


def _overrides(overrides: object) -> tuple[tuple[str, Any], ...]:
    """A chain's ``limits`` as checked (key, value) pairs, ranges as tuples (a Chain is hashable)."""
    if not isinstance(overrides, dict):
        raise ValueError(f"limits must be {CHAIN_KEYS['limits']}, got {overrides!r}")
    DEFAULT_LIMITS.replaced(overrides)
    return tuple((k, tuple(v) if isinstance(v, list) else v) for k, v in overrides.items())


def _cold(entry: dict, speeds: list[float]) -> tuple[float, ...]:
    try:
        cold = sorted(set(parse_range(str(entry["cold"])).tolist())) if "cold" in entry else []
    except ValueError as exc:
        raise ValueError(f"cold: {exc}") from None
    if not set(cold) <= set(speeds):
        raise ValueError(f"cold must be {CHAIN_KEYS['cold']} ({speeds}), got {entry['cold']!r}")
    return tuple(cold)


def _count(value: object, key: str) -> int:
    """A chain's integer key >= 1; ValueError naming the key otherwise."""
    if isinstance(value, bool) or not (isinstance(value, int) and value >= 1):
        raise ValueError(f"{key} must be {CHAIN_KEYS[key]}, got {value!r}")
    return value


def _check_continuation_start(chains: list[Chain]) -> None:
    """ValueError unless every continuation's first point is a point of one of its seeds (its start)."""
    by_name = {c.name: c for c in chains}
    for chain in chains:
        if chain.continuation:
            first = chain.points[0]
            if not any(
                abs(first[0] - v) <= 1e-9 and abs(first[1] - k) <= 1e-9
                for n in chain.seeds
                for v, k in by_name[n].points
            ):
                raise ValueError(
                    f"chain {chain.name}: a continuation starts from its seeds' optimum at its first "
                    f"point (V = {first[0]:g} m/s, k = {first[1]:g} N m/rad); no seed "
                    f"({', '.join(chain.seeds)}) has that point"
                )


def _check_seeds(chains: list[Chain]) -> None:
    """ValueError unless every seed names a chain of the study and no chain waits on itself."""
    by_name = {c.name: c for c in chains}
    for chain in chains:
        unknown = [n for n in chain.seeds if n not in by_name]
        if unknown:
            raise ValueError(
                f"chain {chain.name}: seeds name no chain of the study: {', '.join(unknown)} "
                f"(chains: {', '.join(by_name)})"
            )
    done: set[str] = set()
    while len(done) < len(chains):
        ready = {c.name for c in chains if c.name not in done and set(c.seeds) <= done}
        if not ready:
            raise ValueError("chains' seeds form a cycle: " + ", ".join(c.name for c in chains if c.name not in done))
        done |= ready


def config_hash(config: dict) -> str:
    """First 12 hex digits of the SHA-256 of the configuration as canonical JSON."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:12]


def point_of(chain: Chain, index: int) -> dict:
    """What a row of a chain's point must hold to belong to it: chain, mode, speed, stiffness (the
    start of a free one), free_stiffness, problem and branch."""
    speed, k = chain.points[index]
    return {
        "chain": chain.name,
        "mode": chain.mode,
        "speed": speed,
        "stiffness": k,
        "free_stiffness": chain.arms.free,
        "problem": chain.problem,
        "branch": chain.branch or "",
    }


def point_mismatch(chain: Chain, index: int, row: dict) -> str:
    """ "" if a stored row (or draft) is of the planned point, else what differs, as a few words."""
    planned = point_of(chain, index)
    keys = [k for k in planned if not (k == "stiffness" and chain.arms.free)]  # a free k is the result
    diff = [
        f"{k} {row.get(k)!r} (planned {planned[k]!r})"
        for k in keys
        if (
            row.get(k) != planned[k]
            if not isinstance(planned[k], float)
            else not (isinstance(row.get(k), (int, float)) and abs(row[k] - planned[k]) <= 1e-9)
        )
    ]
    return ", ".join(diff)
