"""The options of the gymnasium env (:class:`armswing_mj.walk.env.ArmSwingWalkerEnv`): each declared once,
with its default, and validated once, where it is given (the env's docstring tables their units and
meaning). Bad values raise ValueError saying what was expected and what came."""

from __future__ import annotations

import dataclasses
import numbers
import os
import pathlib
from typing import ClassVar

import numpy as np

from armswing_mj.robot.arms import ArmConfig
from armswing_mj.robot.gaitfile import Gait, load_gait
from armswing_mj.robot.model import load_model, model_path
from armswing_mj.robot.params import check_number
from armswing_mj.walk.loop import CONTROL_PERIOD, control_frames
from armswing_mj.walk.push import MAX_IMPULSE, PUSH_DURATION

#: Render modes of the env (gymnasium's MuJoCo envs').
RENDER_MODES = ["human", "rgb_array", "depth_array", "rgbd_tuple"]
#: The largest push impulse an episode may draw, N s (ten times the push study's bisection range).
MAX_PUSH_IMPULSE = 10 * MAX_IMPULSE
#: The default physics steps per ``step()``: the closed loop's control period in the MJCF's timesteps (2).
DEFAULT_FRAME_SKIP = control_frames(load_model("bound"))
#: The physics steps the env allows, s: whole divisors of the reference controller's 1 ms period, from the
#: MJCF's 0.5 ms (its 1 ms contact time constant asks for at most half of it) to the period itself (where
#: MuJoCo stiffens no contact beyond a 2 ms time constant: walked and measured in docs/rl/index.md).
TIMESTEPS = (0.0005, 0.001)


def _set(options: EnvOptions, name: str, value: object) -> None:
    object.__setattr__(options, name, value)


@dataclasses.dataclass(frozen=True)
class EnvOptions:
    """The env's keyword options, validated and normalised: ``reference_gait`` loaded (a :class:`Gait` or
    None), ``arms`` the one parse of ``arm_mode`` and ``shoulder_stiffness`` (the gait's with a reference),
    ``target_speed`` resolved (the gait's speed, else 1 m/s), ranges as (low, high) floats, ``xml_file``
    an absolute path.

    | argument                                       | default     | meaning                                    |
    |------------------------------------------------|-------------|--------------------------------------------|
    | ``xml_file``                                   | None        | MJCF path; None: ``models/biped2d.xml``    |
    | ``frame_skip``                                 | 2           | physics steps per ``step()`` (RL ids: 10)  |
    | ``timestep``                                   | None        | s, 0.0005 or 0.001 (RL ids); None: MJCF's  |
    | ``reference_gait``                             | None        | gait file path or Gait                     |
    | ``arm_mode``                                   | None        | the gait's, else ``"active"``              |
    | ``shoulder_stiffness``                         | None        | N m/rad; the gait's, else 0                |
    | ``target_speed``                               | None        | m/s; the gait's speed, else 1.0            |
    | ``speed_reward_weight``                        | 1.0         | weight of the speed bell                   |
    | ``ctrl_cost_weight``                           | 0.1         | weight of sum (tau / bound)^2 (<= nu)      |
    | ``healthy_reward``                             | 1.0         | reward per healthy step                    |
    | ``tracking_reward_weight``                     | 0.0         | weight of the tracking bell                |
    | ``terminate_when_unhealthy``                   | True        | terminate when unhealthy                   |
    | ``healthy_z_range``                            | (0.6, 1.1)  | m, hip height                              |
    | ``healthy_angle_range``                        | (-0.8, 0.8) | rad, torso pitch                           |
    | ``reset_noise_scale``                          | 5e-3        | m, rad, m/s, rad/s, uniform start noise    |
    | ``exclude_current_positions_from_observation`` | True        | leave root_x out of the observation        |
    | ``normalize_actions``                          | True        | actions in [-1, 1]; False: N m             |
    | ``residual``                                   | False       | action added to the reference controller's |
    | ``residual_scale``                             | 0.1         | residual's share of the bound, (0, 1]      |
    | ``reference_in_observation``                   | False       | observe q_ref, qd_ref                      |
    | ``episode_duration``                           | 20.0        | s simulated, then truncated (RL ids: 10)   |
    | ``render_mode``                                | None        | human, rgb_array, depth_array, rgbd_tuple  |
    | ``width``, ``height``                          | 480, 480    | pixels of off-screen frames                |
    | ``camera_name``                                | ``"side"``  | the model's camera to render from          |
    | ``push_impulse``                               | None        | (low, high) N s, at most 640: random pushes (see below) |
    | ``push_interval``                              | 1.0         | s, one push in each interval               |
    """

    xml_file: str | os.PathLike[str] | pathlib.Path | None = None
    frame_skip: int = DEFAULT_FRAME_SKIP
    timestep: float | None = None
    reference_gait: str | os.PathLike[str] | Gait | None = None
    arm_mode: str | None = None
    shoulder_stiffness: float | None = None
    target_speed: float | None = None
    speed_reward_weight: float = 1.0
    ctrl_cost_weight: float = 0.1
    healthy_reward: float = 1.0
    tracking_reward_weight: float = 0.0
    terminate_when_unhealthy: bool = True
    healthy_z_range: tuple[float, float] = (0.6, 1.1)
    healthy_angle_range: tuple[float, float] = (-0.8, 0.8)
    reset_noise_scale: float = 5e-3
    exclude_current_positions_from_observation: bool = True
    normalize_actions: bool = True
    residual: bool = False
    residual_scale: float = 0.1
    reference_in_observation: bool = False
    episode_duration: float = 20.0
    render_mode: str | None = None
    width: int = 480
    height: int = 480
    camera_name: str = "side"
    push_impulse: tuple[float, float] | None = None
    push_interval: float = 1.0
    arms: ArmConfig = dataclasses.field(init=False)

    #: The keyword options (the env's ``__init__`` arguments).
    FIELDS: ClassVar[tuple[str, ...]] = ()
    #: The options the env keeps as attributes of its own name.
    ATTRIBUTES: ClassVar[tuple[str, ...]] = (
        "arms",
        "timestep",
        "episode_duration",
        "push_impulse",
        "push_interval",
        "healthy_z_range",
        "healthy_angle_range",
        "reset_noise_scale",
        "terminate_when_unhealthy",
        "exclude_current_positions_from_observation",
        "normalize_actions",
        "residual",
        "residual_scale",
        "reference_in_observation",
        "xml_file",
    )

    def __post_init__(self) -> None:
        if isinstance(self.reference_gait, (str, os.PathLike)):
            _set(self, "reference_gait", load_gait(self.reference_gait))
        elif self.reference_gait is not None and not isinstance(self.reference_gait, Gait):
            raise ValueError(
                f"reference_gait must be a gait file path, a Gait or None; got {type(self.reference_gait).__name__}"
            )
        gait = self.reference_gait
        _set(self, "arms", _arms(self.arm_mode, self.shoulder_stiffness, gait))  # the one parse of the env's arms
        target_speed = self.target_speed if self.target_speed is not None else gait.speed if gait is not None else 1.0
        _set(self, "target_speed", check_number(target_speed, name="target_speed", unit="m/s"))
        for name, unit in _NUMBERS.items():
            _set(self, name, check_number(getattr(self, name), name=name, unit=unit))
        for name, unit in _RANGES.items():
            _set(self, name, _interval(getattr(self, name), name, unit))
        for name in _FLAGS:
            _set(self, name, _flag(getattr(self, name), name))
        self._check_episode()
        self._check_rendering()
        for name, wanted in (("residual", self.residual), ("reference_in_observation", self.reference_in_observation)):
            if wanted and gait is None:
                raise ValueError(
                    f"{name}=True needs a reference gait: expected reference_gait=PATH or a Gait, "
                    f"got reference_gait=None"
                )
        given = self.xml_file
        _set(self, "xml_file", (model_path() if given is None else pathlib.Path(given).expanduser()).resolve())
        if not self.xml_file.is_file():
            raise ValueError(f"xml_file must be an existing MJCF file, got {str(given)!r}")

    def _check_episode(self) -> None:
        """The episode's duration, its pushes and the physics steps per env step."""
        duration = check_number(self.episode_duration, name="episode_duration", unit="s", strict=True)
        _set(self, "episode_duration", duration)
        if self.push_impulse is not None:
            impulse = _interval(self.push_impulse, "push_impulse", "N s", minimum=0.0, maximum=MAX_PUSH_IMPULSE)
            _set(self, "push_impulse", impulse)
        interval = check_number(self.push_interval, name="push_interval", unit="s", minimum=PUSH_DURATION, strict=True)
        _set(self, "push_interval", interval)
        if not _positive_integer(self.frame_skip):
            raise ValueError(f"frame_skip must be a positive integer, got {self.frame_skip!r}")
        if self.timestep is not None:
            step = check_number(self.timestep, name="timestep", unit="s", strict=True)
            allowed = [t for t in TIMESTEPS if abs(step - t) <= 1e-9 * t]
            if not allowed:
                raise ValueError(
                    f"timestep must be None (the MJCF's) or one of {', '.join(f'{t:g}' for t in TIMESTEPS)} s "
                    f"(a whole divisor of the reference controller's {CONTROL_PERIOD:g} s period); got {self.timestep!r}"
                )
            _set(self, "timestep", allowed[0])
        scale = check_number(self.residual_scale, name="residual_scale", unit="of the torque bound", strict=True)
        if scale > 1.0:
            raise ValueError(f"residual_scale must be in (0, 1] (a share of the torque bound), got {scale!r}")
        _set(self, "residual_scale", scale)

    def _check_rendering(self) -> None:
        if self.render_mode is not None and self.render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be None or one of {', '.join(RENDER_MODES)}; got {self.render_mode!r}")
        if self.render_mode == "human" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise ValueError(
                "render_mode 'human' opens a window: expected a display (DISPLAY or WAYLAND_DISPLAY), got none; "
                "render off-screen with render_mode='rgb_array'"
            )
        for name, value in (("width", self.width), ("height", self.height)):
            if not _positive_integer(value):
                raise ValueError(f"{name} must be a positive integer (pixels), got {value!r}")
        if not isinstance(self.camera_name, str):
            raise ValueError(f"camera_name must be the name of a camera of the model, got {self.camera_name!r}")

    @classmethod
    def of(cls, options: dict) -> EnvOptions:
        """The options of a keyword dict; ValueError naming an unknown key and the known ones."""
        unknown = sorted(set(options) - set(cls.FIELDS))
        if unknown:
            raise ValueError(
                f"unknown env option {', '.join(map(repr, unknown))}; expected among {', '.join(cls.FIELDS)}"
            )
        return cls(**options)

    @property
    def gait(self) -> Gait | None:
        """The reference gait (None: none)."""
        return self.reference_gait if isinstance(self.reference_gait, Gait) else None


EnvOptions.FIELDS = tuple(f.name for f in dataclasses.fields(EnvOptions) if f.init)


def _arms(arm_mode, shoulder_stiffness, gait: Gait | None) -> ArmConfig:
    """The env's arms: the gait's with a reference (``arm_mode``, ``shoulder_stiffness`` None or the
    gait's), else the keywords' (default active, k = 0)."""
    if gait is None:
        return ArmConfig(
            "active" if arm_mode is None else arm_mode, 0.0 if shoulder_stiffness is None else shoulder_stiffness
        )
    arms = gait.arms
    if arm_mode is not None and arm_mode != arms.mode:
        raise ValueError(
            f"arm_mode contradicts the reference gait: expected {arms.mode!r} (the gait's) or None, got {arm_mode!r}"
        )
    if shoulder_stiffness is not None:
        k = check_number(shoulder_stiffness, name="shoulder_stiffness", unit="N m/rad")
        if abs(k - arms.stiffness) > 1e-9 * max(1.0, abs(arms.stiffness)):
            raise ValueError(
                f"shoulder_stiffness contradicts the reference gait: expected {arms.stiffness:g} N m/rad "
                f"(the gait's) or None, got {shoulder_stiffness!r}"
            )
    return arms


def _interval(
    value, name: str, unit: str, *, minimum: float | None = None, maximum: float | None = None
) -> tuple[float, float]:
    """(low, high), two finite numbers low < high, else ValueError; with ``minimum``: minimum <= low <= high;
    with ``maximum``: high <= maximum."""
    try:
        low, high = (float(v) for v in value)
        ok = all(not isinstance(v, bool) for v in value) and np.isfinite(low) and np.isfinite(high)
        ok = ok and (low < high if minimum is None else minimum <= low <= high)
        ok = ok and (maximum is None or high <= maximum)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        order = "low < high" if minimum is None else f"{minimum:g} <= low <= high"
        order += "" if maximum is None else f" <= {maximum:g}"
        raise ValueError(f"{name} must be (low, high), finite numbers {order} in {unit}; got {value!r}")
    return low, high


#: The options that are numbers >= 0, with their units; the (low, high) ranges, with theirs; the flags.
_NUMBERS = {
    "speed_reward_weight": "1",
    "ctrl_cost_weight": "1",
    "healthy_reward": "1",
    "tracking_reward_weight": "1",
    "reset_noise_scale": "m, rad, m/s, rad/s",
}
_RANGES = {"healthy_z_range": "m (hip height)", "healthy_angle_range": "rad (torso pitch)"}
_FLAGS = (
    "terminate_when_unhealthy",
    "exclude_current_positions_from_observation",
    "normalize_actions",
    "residual",
    "reference_in_observation",
)


def _positive_integer(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, numbers.Integral) and value >= 1


def _flag(value, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


#: The keys ``reset(options=...)`` accepts.
RESET_OPTIONS = ("phase",)


def reset_phase(options: object, *, has_reference: bool) -> float:
    """The stride phase p in [0, 1) that ``reset(options=...)`` asks for (0 without options), else
    ValueError: an unknown key, a phase out of range, or a phase without a reference gait."""
    if options is None:
        return 0.0
    if not isinstance(options, dict):
        raise ValueError(
            f"reset options must be a dict with keys among {list(RESET_OPTIONS)}, got {type(options).__name__}"
        )
    unknown = sorted(str(k) for k in options if k not in RESET_OPTIONS)
    if unknown:
        raise ValueError(f"reset options must have keys among {list(RESET_OPTIONS)}, got {unknown}")
    if "phase" not in options:
        return 0.0
    p = options["phase"]
    if not has_reference:
        raise ValueError(
            f"reset option 'phase' needs a reference gait: expected an env made with "
            f"reference_gait=PATH or a Gait, got phase {p!r} in an env without one"
        )
    if isinstance(p, bool) or not isinstance(p, numbers.Real) or not (np.isfinite(p) and 0.0 <= p < 1.0):
        raise ValueError(
            f"reset option 'phase' must be a number in [0, 1) (the fraction of the reference's "
            f"stride of two steps), got {p!r}"
        )
    return float(p)
