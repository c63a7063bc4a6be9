"""The gait file of docs/spec.md section 6: one step as an ``.npz``, written atomically.

Arrays: t (N,) s; phase (N,) 0 = DS, 1 = SS; qpos (N, nq); qvel, qacc (N, nv);
tau (N, nu) N m; grf (N, 6) foot 1 (fx, fz, my), foot 2 (fx, fz, my); zmp (N,)
world x in m, NaN in DS; impulse (3,) N s; meta: JSON string. Besides the
fields docs/spec.md section 6 requires, meta holds ``variables`` and ``variable_names`` (the
optimiser's vector, for warm starts) and ``samples`` (n_ds, n_ss[, n_toe]).

Reading a file needs no model: it is checked for its own consistency here (the names against the
arrays' widths, the arm configuration against its rules); where a gait meets a model,
:meth:`armswing_mj.robot.physics.Physics.check_gait` holds its names against the model's.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import zipfile
from typing import Any, ClassVar

import numpy as np

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.atomic import atomic_path
from armswing_mj.robot.params import (
    DEFAULT_LIMITS,
    DEFAULT_SAMPLES,
    GaitLimits,
    JointLimits,
    limits_tag,
    problem_limits,
)
from armswing_mj.robot.phases import GaitStructure, Phase, structure_named

SCHEMA = "armswing-gait/1"
ARRAYS = ("t", "phase", "qpos", "qvel", "qacc", "tau", "grf", "zmp", "impulse")
#: The arrays' units, as a gait file's meta.units records them.
UNITS = {
    "t": "s",
    "qpos": "m, rad",
    "qvel": "m/s, rad/s",
    "tau": "N m",
    "grf": "N, N m",
    "zmp": "m",
    "impulse": "N s",
    "criterion": "N^2 m s",
}
#: The columns of ``grf``: foot 1 (fx, fz, my), then foot 2; forces in N on the foot, world axes; my in
#: N m about +y at the heel; in double support the point forces at heel_1 and toe_2 (my = 0).
GRF_FIELDS = ("fx_1", "fz_1", "my_1", "fx_2", "fz_2", "my_2")
#: The most a gait file may hold, bytes: the whole archive as it unpacks, and so each array (a gait of
#: 100 000 samples of 13 coordinates is 40 MB). Checked from the archive's directory and each array's
#: header before any array is read, so a crafted file cannot make a reader allocate more.
MAX_GAIT_BYTES = 256 * 2**20


def grf_columns(*fields: str) -> list[int]:
    """The ``grf`` columns of named fields: ``grf_columns("fx_1", "fz_1")`` is [0, 1]."""
    return [GRF_FIELDS.index(f) for f in fields]


def speed_tag(speed: float) -> str:
    """File-name tag of a speed: 1.0 -> "1.0", 0.85 -> "0.85"."""
    tag = f"{float(speed):g}"
    return tag if "." in tag or "e" in tag else f"{tag}.0"


#: The largest speed (m/s), step length (m) and step time (s) a gait file may hold: far beyond any
#: walking biped, they keep a corrupt file from asking for unbounded memory downstream.
MAX_SPEED, MAX_STEP_LENGTH, MAX_STEP_TIME = 10.0, 5.0, 10.0


def gait_file_name(
    arms: ArmConfig,
    speed: float,
    *,
    prefix: str | None = None,
    limits: GaitLimits | None = None,
    samples: tuple[int, int] = DEFAULT_SAMPLES,
    structure: str = "walk",
) -> str:
    """The one naming scheme of gait files: ``PREFIX_V[_kK][_sNDS-NSS][_STRUCTURE][TAG].npz`` (PREFIX the arm mode
    unless given, V as :func:`speed_tag`, K in N m/rad, ``free`` for a free stiffness; the samples per phase
    when they are not the default's; STRUCTURE the gait's phases unless the paper's walk (``_heel_off``); TAG
    the problem of ``limits``, :func:`~armswing_mj.robot.params.limits_tag`: none for the paper's,
    ``_margins``, or ``_custom-HASH``; a study's chain names say their problem, so its files take no tag)."""
    spring = f"_k{arms.stiffness_text}" if arms.free or arms.stiffness else ""
    sampled = f"_s{samples[0]}-{samples[1]}" if tuple(samples) != DEFAULT_SAMPLES else ""
    phases = f"_{structure_named(structure).name}" if structure != "walk" else ""
    tag = limits_tag(limits) if limits is not None else ""
    return f"{prefix or arms.mode}_{speed_tag(speed)}{spring}{sampled}{phases}{tag}.npz"


class GaitFileError(ValueError):
    """A file that is not a valid armswing gait file."""


@dataclasses.dataclass(frozen=True)
class GaitMeta:
    """A gait file's meta (docs/spec.md section 6), every key with its unit: what the step is, under
    which problem it was solved, and by which solver and package. Read and written as a JSON object,
    validated at both (:meth:`from_json`); the fields from ``problem`` on may be absent from a file of
    an older writer (None, or False for ``free_stiffness``)."""

    schema: str  #: :data:`SCHEMA`
    mode: str  #: arm mode: bound, active or passive
    speed: float  #: V, m/s, in (0, MAX_SPEED]
    stiffness: float  #: shoulder spring k, N m/rad (the optimum's with a free stiffness)
    step_length: float  #: m, in (0, MAX_STEP_LENGTH]
    step_time: float  #: T, s, in (0, MAX_STEP_TIME]
    ds_time: float  #: double support's duration, s, in (0, T)
    mu: float  #: the friction coefficient of the cone the step was optimised in
    criterion: float  #: C, N^2 m s (eq. 7)
    solver: dict[str, Any]  #: the solver's record: status, iterations, violation, every start
    joint_names: tuple[str, ...]  #: the qpos columns' joints, distinct
    actuator_names: tuple[str, ...]  #: the tau columns' actuators, distinct
    package_version: str  #: the armswing-mj version that wrote the file
    problem: str | None = None  #: the problem variant (robot.params.PROBLEMS): paper, margins, or custom
    #: (margins of its own, in ``limits``)
    variables: tuple[float, ...] | None = None  #: the optimiser's vector (for warm starts)
    variable_names: tuple[str, ...] | None = None  #: one name per variable
    samples: tuple[int, ...] | None = None  #: samples per phase of the structure: (n_ds, n_ss[, n_toe])
    free_stiffness: bool = False  #: k was a variable of the optimisation
    limits: dict[str, Any] | None = None  #: the open limits the step was solved under (None: the defaults)
    units: dict[str, str] | None = None  #: the arrays' units, for readers of the raw file
    #: the gait's structure (robot.phases.STRUCTURES: its phases and their contacts); None: ``walk``
    structure: str | None = None

    #: The keys every file holds.
    REQUIRED: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def from_json(cls, raw: object, where: str) -> GaitMeta:
        """The meta of a JSON object, else :class:`GaitFileError` naming ``where`` and the key."""
        if not isinstance(raw, dict):
            raise GaitFileError(f"{where}: meta must be a JSON object, got {type(raw).__name__}")
        missing = [k for k in cls.REQUIRED if k not in raw]
        if missing:
            raise GaitFileError(f"{where}: meta lacks {', '.join(missing)}")
        unknown = sorted(set(raw) - set(_META_FIELDS))
        if unknown:
            raise GaitFileError(
                f"{where}: meta has unknown keys {', '.join(unknown)} (known: {', '.join(_META_FIELDS)})"
            )
        if raw["schema"] != SCHEMA:
            raise GaitFileError(f"{where}: schema must be {SCHEMA!r}, got {raw['schema']!r}")
        _check_meta_values(raw, where)
        values = dict(raw)
        for key in ("speed", "stiffness", "step_length", "step_time", "ds_time", "mu", "criterion"):
            values[key] = float(raw[key])
        for key in ("joint_names", "actuator_names", "variables", "variable_names", "samples"):
            if raw.get(key) is not None:
                values[key] = tuple(raw[key])
        try:
            ArmConfig(values["mode"], values["stiffness"])
        except ValueError as exc:
            raise GaitFileError(f"{where}: {exc}") from None
        return cls(**values)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of the file (the absent optional keys left out)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    def replace(self, **changes: Any) -> GaitMeta:
        """A copy with ``changes`` (field names)."""
        return dataclasses.replace(self, **changes)

    @property
    def arms(self) -> ArmConfig:
        """The arm configuration the gait walks with: its mode and (fixed) shoulder spring."""
        return ArmConfig(self.mode, self.stiffness)


GaitMeta.REQUIRED = tuple(f.name for f in dataclasses.fields(GaitMeta) if f.default is dataclasses.MISSING)
_META_FIELDS = tuple(f.name for f in dataclasses.fields(GaitMeta))


@dataclasses.dataclass(frozen=True)
class StepSamples:
    """One step at its N samples, what a gait file and the optimiser's motion both hold (the module
    docstring's shapes and units)."""

    t: np.ndarray
    phase: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    tau: np.ndarray
    grf: np.ndarray
    zmp: np.ndarray
    impulse: np.ndarray

    def step_samples(self) -> dict[str, np.ndarray]:
        """The samples alone, by field name (what a :class:`Gait` is built from besides its meta)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(StepSamples)}


@dataclasses.dataclass(frozen=True)
class Gait(StepSamples):
    """One optimal step, as stored in a gait file: its samples and its meta."""

    meta: GaitMeta

    @property
    def mode(self) -> str:
        return self.meta.mode

    @property
    def stiffness(self) -> float:
        """k, N m/rad."""
        return self.meta.stiffness

    @property
    def arms(self) -> ArmConfig:
        """The arm configuration the gait walks with: its mode and (fixed) shoulder spring."""
        return self.meta.arms

    @property
    def leg_torque_max(self) -> float | None:
        """The hip, knee and ankle torque bound the gait was optimised under, N m (None: the MJCF's)."""
        value = (self.meta.limits or {}).get("leg_torque_max")
        return None if value is None else float(value)

    @property
    def limits(self) -> GaitLimits:
        """The limits the gait was solved under: its problem variant's margins (meta.problem) on the open
        limits its meta records (a sensitivity study's; the defaults where it records none)."""
        if self.meta.problem is None:
            raise ValueError("the gait's meta records no problem variant (meta.problem): its limits are unknown")
        recorded = DEFAULT_LIMITS.replaced({k: v for k, v in (self.meta.limits or {}).items() if v is not None})
        return recorded if self.meta.problem == "custom" else problem_limits(self.meta.problem, recorded)

    @property
    def joint_limits(self) -> JointLimits:
        """The joint range and rate rows of eq. 17-18 the gait was solved under (:meth:`GaitLimits.joint_limits`:
        its shoulders unactuated with passive arms)."""
        names = list(self.meta.joint_names)
        passive = {n for n in names if n.startswith("shoulder")} if self.mode == "passive" else set()
        return self.limits.joint_limits(names, passive)

    @property
    def speed(self) -> float:
        """V, m/s."""
        return self.meta.speed

    @property
    def step_length(self) -> float:
        """m."""
        return self.meta.step_length

    @property
    def step_time(self) -> float:
        """T, s."""
        return self.meta.step_time

    @property
    def ds_time(self) -> float:
        """s."""
        return self.meta.ds_time

    @property
    def structure(self) -> GaitStructure:
        """The gait's phases and their contacts (meta.structure; a file that records none: the paper's walk)."""
        return structure_named(self.meta.structure)

    @property
    def phase_names(self) -> tuple[str, ...]:
        """The phase of each sample by name (:attr:`Phase.key`: ``double_support``...), (N,)."""
        return tuple(Phase(p).key for p in self.phase)

    @property
    def n_ds(self) -> int:
        """Samples of double support (the impact is the last of them)."""
        return int(np.count_nonzero(self.phase == Phase.DOUBLE))


def write_gait(path: str | os.PathLike[str], gait: Gait) -> pathlib.Path:
    """Write ``gait`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = pathlib.Path(path)
    meta = gait.meta.to_json()
    _validate(dataclasses.replace(gait, meta=GaitMeta.from_json(meta, str(path))), str(path))
    with atomic_path(path) as tmp, open(tmp, "wb") as f:  # a handle: numpy adds no ".npz" to the name
        np.savez(f, meta=np.array(json.dumps(meta)), **{name: getattr(gait, name) for name in ARRAYS})
    return path


def load_gait(path: str | os.PathLike[str]) -> Gait:
    """Read and validate a gait file; :class:`GaitFileError` (a ValueError) says what is wrong."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise GaitFileError(f"gait file not found: expected an existing .npz file, got {str(path)!r}")
    if not zipfile.is_zipfile(path):
        raise GaitFileError(f"{path}: not a gait file (.npz zip archive)")
    try:
        _check_sizes(path)
        with np.load(path, allow_pickle=False) as npz:
            missing = [k for k in ARRAYS + ("meta",) if k not in npz.files]
            if missing:
                raise GaitFileError(
                    f"{path}: not an armswing gait file: missing arrays {', '.join(missing)} "
                    f"(it has {', '.join(npz.files) or 'none'})"
                )
            arrays = {k: np.array(npz[k]) for k in ARRAYS}
            meta_raw = npz["meta"]
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise GaitFileError(f"{path}: not a readable .npz gait file ({exc.__class__.__name__}: {exc})") from None
    except ValueError as exc:
        if isinstance(exc, GaitFileError):
            raise
        raise GaitFileError(f"{path}: not a readable .npz gait file ({exc})") from None
    try:
        meta = json.loads(str(meta_raw))
    except json.JSONDecodeError as exc:
        raise GaitFileError(f"{path}: meta is not valid JSON ({exc})") from None
    gait = Gait(meta=GaitMeta.from_json(meta, str(path)), **arrays)
    _validate(gait, str(path))
    return gait


def _check_sizes(path: pathlib.Path) -> None:
    """The archive's members by their directory and headers: at most MAX_GAIT_BYTES unpacked in all, and
    no array whose header claims more elements than its member holds."""
    with zipfile.ZipFile(path) as archive:
        members = archive.infolist()
        total = sum(m.file_size for m in members)
        if total > MAX_GAIT_BYTES:
            raise GaitFileError(f"{path}: unpacks to {total} bytes; a gait file holds at most {MAX_GAIT_BYTES}")
        for member in members:
            if not member.filename.endswith(".npy"):
                continue
            with archive.open(member) as f:
                version = np.lib.format.read_magic(f)
                read_header = (
                    np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
                )
                shape, _, dtype = read_header(f, max_header_size=10_000)
            if dtype.hasobject or math.prod(shape) * dtype.itemsize > member.file_size:
                raise GaitFileError(
                    f"{path}: array {member.filename[:-4]} claims shape {shape} of {dtype}, more "
                    f"than its {member.file_size} bytes (or objects): not a gait file"
                )


def _validate(gait: Gait, where: str) -> None:
    """The arrays against their meta (validated already): shapes from the names, finite floats, the phases
    in order and the times from 0 to ds_time to step_time."""
    meta, arms = gait.meta, gait.arms
    nq, nu = len(meta.joint_names), len(meta.actuator_names)
    if ("shoulder_1" in meta.joint_names) != arms.has_shoulders:
        raise GaitFileError(
            f"{where}: joint_names must {'' if arms.has_shoulders else 'not '}hold the shoulders "
            f"for {arms}; got {list(meta.joint_names)}"
        )
    n = gait.t.shape[0] if gait.t.ndim == 1 else -1
    expected = {
        "t": (n,),
        "phase": (n,),
        "qpos": (n, nq),
        "qvel": (n, nq),
        "qacc": (n, nq),
        "tau": (n, nu),
        "grf": (n, len(GRF_FIELDS)),
        "zmp": (n,),
        "impulse": (3,),
    }
    for name, shape in expected.items():
        got = getattr(gait, name).shape
        if got != shape or n < 4:
            raise GaitFileError(f"{where}: array {name} must have shape {shape} (N >= 4 samples), got {got}")
    for name in ("t", "qpos", "qvel", "qacc", "tau", "grf", "impulse"):
        if not np.all(np.isfinite(getattr(gait, name))):
            raise GaitFileError(f"{where}: array {name} has non-finite entries")
    try:
        gait.structure.check_samples(gait.phase, where)
    except ValueError as exc:
        raise GaitFileError(str(exc)) from None
    if np.any(np.diff(gait.t) < 0):
        raise GaitFileError(f"{where}: t must be non-decreasing")
    for name in ARRAYS:
        array = getattr(gait, name)
        if name != "phase" and not np.issubdtype(array.dtype, np.floating):
            raise GaitFileError(f"{where}: array {name} must hold floats, got {array.dtype}")
    _check_times(gait, where)


def _check_times(gait: Gait, where: str) -> None:
    """Each phase's samples from the end of the one before (0 for the first) to its own end, rising strictly
    (or standing, for a phase after double support of no duration: heel-off's toe support at none), double
    support ending at ds_time and the last phase at step_time."""
    tol = 1e-9 * max(1.0, gait.step_time)
    start, good = 0.0, True
    for spec in gait.structure.phases:
        t = gait.t[gait.phase == spec.phase]
        rises = np.all(np.diff(t) > 0) or (spec.phase is not Phase.DOUBLE and t[-1] - t[0] <= tol)
        good = good and abs(t[0] - start) <= tol and bool(rises)
        start = float(t[-1])
        if spec.phase is Phase.DOUBLE:
            good = good and abs(start - gait.ds_time) <= tol
    if not (good and abs(start - gait.step_time) <= tol):
        raise GaitFileError(
            f"{where}: t must rise strictly from 0 to ds_time in DS and from ds_time to step_time "
            f"in SS (the impact sample in both); got {gait.t[0]:g} ... {gait.t[-1]:g} s"
        )


#: Meta keys other than the numbers and names, by the JSON type they must hold when present.
META_TYPES = {
    "mode": str,
    "solver": dict,
    "package_version": str,
    "problem": str,
    "free_stiffness": bool,
    "limits": dict,
    "variable_names": list,
    "variables": list,
    "samples": list,
    "units": dict,
    "structure": str,
}


def _check_meta_values(meta: dict[str, Any], where: str) -> None:
    """The values of a meta object: the numbers finite and in range, the names distinct, each key of
    :data:`META_TYPES` of its type, the variables finite numbers, one per name."""
    for key in ("speed", "stiffness", "step_length", "step_time", "ds_time", "mu", "criterion"):
        value = meta[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise GaitFileError(f"{where}: meta.{key} must be a finite number, got {value!r}")
    for key, low, high, unit in (
        ("speed", 0.0, MAX_SPEED, "m/s"),
        ("step_length", 0.0, MAX_STEP_LENGTH, "m"),
        ("step_time", 0.0, MAX_STEP_TIME, "s"),
    ):
        if not low < meta[key] <= high:
            raise GaitFileError(f"{where}: meta.{key} must be in ({low:g}, {high:g}] {unit}, got {meta[key]!r}")
    for key, kind in META_TYPES.items():
        if meta.get(key) is not None and not isinstance(meta[key], kind):
            raise GaitFileError(f"{where}: meta.{key} must be a JSON {kind.__name__}, got {meta[key]!r:.80}")
    if not 0 < meta["ds_time"] < meta["step_time"]:
        raise GaitFileError(
            f"{where}: meta.ds_time must be in (0, step_time = {meta['step_time']:g}) s, got {meta['ds_time']!r}"
        )
    _names(where, meta, "joint_names")
    _names(where, meta, "actuator_names")
    names, values = meta.get("variable_names"), meta.get("variables")
    if names is not None and not all(isinstance(n, str) for n in names):
        raise GaitFileError(f"{where}: meta.variable_names must be a list of names, got {names!r:.80}")
    if values is not None and not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values
    ):
        raise GaitFileError(f"{where}: meta.variables must be a list of finite numbers, got {values!r:.80}")
    if names is not None and values is not None and len(names) != len(values):
        raise GaitFileError(
            f"{where}: meta.variables must have one value per variable name ({len(names)} names), got {len(values)}"
        )
    try:
        structure_named(meta.get("structure"))
    except ValueError as exc:
        raise GaitFileError(f"{where}: meta.structure: {exc}") from None
    samples, phases = meta.get("samples"), len(structure_named(meta.get("structure")).phases)
    if samples is not None and not (
        len(samples) == phases and all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in samples)
    ):
        raise GaitFileError(
            f"{where}: meta.samples must be one positive integer per phase of the gait ({phases}: n_ds, n_ss"
            f"{', n_toe' if phases == 3 else ''}), got {samples!r:.80}"
        )


def _names(where: str, meta: dict[str, Any], key: str) -> int:
    """The count of a list of distinct names in meta (joint or actuator names), else GaitFileError."""
    names = meta[key]
    if not (
        isinstance(names, list) and names and all(isinstance(n, str) for n in names) and len(set(names)) == len(names)
    ):
        raise GaitFileError(f"{where}: {key} must be a non-empty list of distinct names, got {names!r}")
    return len(names)
