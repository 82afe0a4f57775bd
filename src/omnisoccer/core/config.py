"""Typed configuration: pydantic models loaded from TOML, with named presets.

A preset is data, not code: the TOML files in ``core/presets/`` (``field-<name>.toml``,
``robot-<name>.toml``, ``team-<name>.toml``). A preset may say ``base = "<other preset>"`` and
override only what differs (``omni3-onehead`` is ``omni3`` with one kicker). The team presets
hold the strategy's tuning (``strategy.TeamParams``, loaded by ``strategy.load_team``) and are
read through :func:`load_preset`, so they are checked as the field and robot presets are. The
records that hot code reads every cycle are validated dataclasses
(``pydantic.dataclasses.dataclass(frozen=True, config=RECORD_CONFIG)``): as strict as a
:class:`ConfigModel`, with a plain dataclass's attribute access (a model's is about three times
slower).

A bad file is rejected with a :class:`ConfigError` that names the file, the key, the value and
the reason, e.g.::

    robot-omni3.toml: wheels.radius = -0.04: Input should be greater than 0
"""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

PRESET_PACKAGE = "omnisoccer.core.presets"


class ConfigError(ValueError):
    """A configuration file or value that cannot be used; the message says what and where."""


class ConfigModel(BaseModel):
    """Base of every configuration record: frozen, and an unknown key is an error."""

    model_config = ConfigDict(extra="forbid", frozen=True)


_Model = ConfigModel

#: Config of the validated parameter dataclasses: unknown keys are errors, as in ConfigModel.
RECORD_CONFIG = ConfigDict(extra="forbid")


# ---------------------------------------------------------------- field
class AreaConfig(_Model):
    """A rectangle in front of a goal: ``depth`` (m, along x) by ``width`` (m, along y)."""

    depth: float = Field(gt=0)
    width: float = Field(gt=0)


class GoalConfig(_Model):
    """A goal: inner width between the posts (m), height (m), depth (m), post width (m)."""

    inner_width: float = Field(gt=0)
    height: float = Field(gt=0)
    depth: float = Field(gt=0)
    post_width: float = Field(default=0.1, gt=0)
    # Colour of the goal on the -x side, then of the goal on the +x side.
    colours: tuple[str, str] = ("yellow", "blue")


class BallConfig(_Model):
    """The ball: diameter (m), mass (kg), colour name."""

    diameter: float = Field(gt=0)
    mass: float = Field(gt=0)
    colour: str = "orange"


class RulesConfig(_Model):
    """The referee's rules that differ between presets (a field preset's ``[rules]`` table;
    the half length and the set-piece time are the field's ``half_minutes`` and
    ``set_piece_seconds``).

    ``restarts``: ``"classic"`` is the automatic referee of the paper's era (kick-off, goal
    kick, throw-in, corner, dropped ball; both teams free at ``START``); ``"today"`` adds
    today's MSL set pieces: fouls (a robot charging into an opponent that holds the ball) give
    a free kick, or a penalty inside the fouling team's penalty area, and the taker's
    opponents keep the set-piece distance after ``START`` until the ball is in play.
    Distances in m, times in s.
    """

    restarts: Literal["classic", "today"] = "classic"
    set_piece_distance: float = Field(default=1.5, gt=0, description="opponents from the ball")
    dropped_ball_distance: float = Field(default=1.5, gt=0, description="everyone from the ball")
    prepare_seconds: float = Field(default=3.0, gt=0, description="to take set-piece positions")
    kickoff_prepare_seconds: float = Field(default=6.0, gt=0)
    stall_seconds: float = Field(default=10.0, gt=0, description="a still ball is dropped after")
    charge_speed: float = Field(
        default=1.0, gt=0, description="today: closing speed (m/s) of a charge into the holder"
    )
    hold_distance: float = Field(
        default=0.08, ge=0, description="today: ball within this gap (m) of a body: it holds it"
    )


class FieldConfig(_Model):
    """A field. Lengths in metres; ``length`` along x (goal to goal), ``width`` along y."""

    name: str
    length: float = Field(gt=0)
    width: float = Field(gt=0)
    line_width: float = Field(gt=0)
    centre_circle_radius: float = Field(gt=0)
    goal_area: AreaConfig
    penalty_area: AreaConfig
    corner_arc_radius: float = Field(ge=0)
    penalty_mark_distance: float = Field(gt=0)
    border: float = Field(gt=0, description="from the outer line to the safety border (m)")
    goal: GoalConfig
    ball: BallConfig
    robots_per_team: int = Field(ge=1, le=11)
    half_minutes: float = Field(default=15.0, gt=0)
    set_piece_seconds: float = Field(default=7.0, gt=0)
    rules: RulesConfig = Field(default_factory=RulesConfig)

    @model_validator(mode="after")
    def _areas_fit(self) -> FieldConfig:
        if self.penalty_area.width >= self.width or 2 * self.penalty_area.depth >= self.length:
            raise ValueError("the penalty area does not fit inside the field")
        if self.goal_area.width > self.penalty_area.width:
            raise ValueError("the goal area is wider than the penalty area")
        if self.goal.inner_width >= self.width:
            raise ValueError("the goal is wider than the field")
        return self


# ---------------------------------------------------------------- robot
class MotorConfig(_Model):
    """A DC motor with gearbox (SI units: N m/A, V s/rad, ohm, kg m^2, V)."""

    torque_constant: float = Field(gt=0)
    back_emf_constant: float = Field(gt=0)
    resistance: float = Field(gt=0)
    gear_ratio: float = Field(gt=0)
    rotor_inertia: float = Field(ge=0, description="at the motor shaft (kg m^2)")
    voltage_max: float = Field(gt=0)


class WheelsConfig(_Model):
    """Driven wheels, at ``angles_deg`` around the centre, ``distance`` (m) from it.

    ``drive_dirs_deg`` is each wheel's rolling direction in the robot frame; omitted, it is
    tangential (angle + 90 deg), as for omni wheels on a circle.
    """

    angles_deg: list[float] = Field(min_length=2, max_length=8)
    drive_dirs_deg: list[float] | None = None
    distance: float = Field(gt=0)
    radius: float = Field(gt=0)
    inertia: float = Field(ge=0, description="wheel itself, about its axle (kg m^2)")
    lateral: Literal["rollers", "fixed"] = "rollers"
    friction: float = Field(gt=0, le=2, description="traction coefficient mu")
    roller_resistance: float = Field(default=0.005, ge=0, description="share of normal load")
    slip_stiffness: float = Field(default=3000.0, gt=0, description="N per m/s of slip")
    encoder_cpr: int = Field(default=2048, ge=16, description="counts per wheel revolution")

    @model_validator(mode="after")
    def _dirs_match(self) -> WheelsConfig:
        if self.drive_dirs_deg is not None and len(self.drive_dirs_deg) != len(self.angles_deg):
            raise ValueError("drive_dirs_deg needs one entry per wheel in angles_deg")
        return self


class FreeWheelsConfig(_Model):
    """Free, spring-loaded omni wheels with shaft encoders (odometry only; they do not slip)."""

    angles_deg: list[float] = Field(min_length=3, max_length=8)
    distance: float = Field(gt=0)
    radius: float = Field(gt=0)
    encoder_cpr: int = Field(default=2048, ge=16)
    noise: float = Field(default=0.002, ge=0, description="relative rolling noise, 1 sigma")


class KickersConfig(_Model):
    """Kickers at ``angles_deg`` in the robot frame (0 = robot +x)."""

    angles_deg: list[float] = Field(min_length=1, max_length=8)
    speed_max: float = Field(default=8.0, gt=0, description="m/s")
    mouth_depth: float = Field(default=0.06, gt=0, description="ball-to-body gap tolerance (m)")
    mouth_width: float = Field(default=0.14, gt=0, description="m, across the kicker")
    recharge_s: float = Field(default=0.5, ge=0)
    speed_noise: float = Field(default=0.02, ge=0, description="relative, 1 sigma")


class PidConfig(_Model):
    """PID gains: output per unit error (kp), per unit error*s (ki), per unit error/s (kd)."""

    kp: float = Field(ge=0)
    ki: float = Field(default=0.0, ge=0)
    kd: float = Field(default=0.0, ge=0)
    integral_max: float = Field(default=1.0, ge=0, description="anti-windup clamp")
    integral_zone: float = Field(
        default=0.1, gt=0, description="integrate only while |error| is below this"
    )


class ControllerConfig(_Model):
    """The paper's two PID controllers and the scaling step (see ``robot/control.py``).

    ``position`` maps position error (m) to a reference velocity (m/s) with ``kp`` (1/s) and
    ``ki`` (1/s^2); its ``kd`` (dimensionless) feeds back the measured velocity. ``heading`` does
    the same for the heading (rad -> rad/s). ``heading_share`` is the largest share of the motor
    voltage the heading controller may take; the position controller gets the rest.
    """

    position: PidConfig
    heading: PidConfig
    heading_share: float = Field(default=0.3, gt=0, lt=1)
    accel_max: float = Field(default=3.0, gt=0, description="m/s^2 slew limit on the command")
    speed_max: float = Field(default=3.0, gt=0, description="m/s")
    turn_rate_max: float = Field(default=8.0, gt=0, description="rad/s")
    turn_accel_max: float = Field(default=12.0, gt=0, description="rad/s^2")


class RobotConfig(_Model):
    """A robot preset. SI units; body-frame angles in degrees at this edge only."""

    name: str
    drive: Literal["omni", "diff"]
    mass: float = Field(gt=0, le=40)
    inertia: float = Field(gt=0, description="about the vertical axis (kg m^2)")
    radius: float = Field(gt=0, le=0.26, description="footprint radius (m)")
    height: float = Field(gt=0, le=0.8)
    wheels: WheelsConfig
    motor: MotorConfig
    free_wheels: FreeWheelsConfig | None = None
    kickers: KickersConfig
    controller: ControllerConfig


class CameraTiming(_Model):
    """When a robot's camera delivers: one frame every ``1 / rate_hz`` s, each reaching the
    robot ``latency_s`` after its capture (the frame keeps its capture time).

    The one definition of the camera's timing: the in-process match, the simulator and
    station processes and the localization course all take theirs from here."""

    rate_hz: float = Field(default=30.0, gt=0, le=200, description="frames per second")
    latency_s: float = Field(default=0.04, ge=0, description="capture to delivery (s)")


class SimConfig(_Model):
    """Simulator rates and ball model.

    Physics runs at 600 Hz: it divides the 200 Hz controller, the 30 Hz camera and the 10 Hz
    RefBox rate exactly, keeps the explicit wheel-traction coupling stable, and leaves room for
    >30x real time for 4 v 4 on one core (1 kHz would halve that).
    """

    physics_hz: int = Field(default=600, ge=100, le=2000)
    control_hz: int = Field(default=200, ge=10, le=1000)
    ball_rolling_friction: float = Field(default=0.0075, ge=0, description="m (MuJoCo torsion)")
    ball_restitution: float = Field(default=0.6, ge=0, le=1)
    encoder_jitter_s: float = Field(default=0.0, ge=0, description="sample-time jitter, 1 sigma")

    @model_validator(mode="after")
    def _rates_divide(self) -> SimConfig:
        if self.physics_hz % self.control_hz:
            raise ValueError(
                f"control_hz ({self.control_hz}) must divide physics_hz ({self.physics_hz})"
            )
        return self


# ---------------------------------------------------------------- loading
def validation_message(source: str, err: ValidationError) -> str:
    """One line per error of ``err``: ``source: key.path = value: reason``."""
    lines = []
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "(top level)"
        value = e.get("input", "?")
        shown = "{...}" if isinstance(value, dict) else repr(value)
        lines.append(f"{source}: {key} = {shown}: {e['msg']}")
    return "\n".join(lines)


def _validate(model: type[_Model], data: dict[str, Any], source: str) -> Any:
    try:
        return model.model_validate(data)
    except ValidationError as err:
        raise ConfigError(validation_message(source, err)) from None


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file into a dict, turning syntax errors into a :class:`ConfigError`."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"{path}: cannot read: {err.strerror}") from None
    return _parse_toml(text, str(path))


def _parse_toml(text: str, source: str) -> dict[str, Any]:
    """The TOML ``text`` (read from ``source``) as a fresh dict the caller may change. A
    match reads a dozen presets, an environment every episode: each text is parsed once."""
    parsed = _PARSED.get(text)
    if parsed is None:
        try:
            parsed = tomllib.loads(text)
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"{source}: not valid TOML: {err}") from None
        if len(_PARSED) >= _PARSED_MAX:
            _PARSED.clear()
        _PARSED[text] = parsed
    return copy.deepcopy(parsed)


_PARSED: dict[str, dict[str, Any]] = {}  # TOML text -> its parse, never handed out
_PARSED_MAX = 256


def _preset_text(kind: str, name: str) -> tuple[str, str]:
    filename = f"{kind}-{name}.toml"
    res = resources.files(PRESET_PACKAGE).joinpath(filename)
    if not res.is_file():
        known = ", ".join(_preset_names(kind))
        raise ConfigError(f"no {kind} preset named {name!r} (known: {known})")
    return res.read_text(), filename


def _preset_names(kind: str) -> list[str]:
    prefix = f"{kind}-"
    return sorted(
        p.name[len(prefix) : -len(".toml")]
        for p in resources.files(PRESET_PACKAGE).iterdir()
        if p.name.startswith(prefix) and p.name.endswith(".toml")
    )


def field_presets() -> list[str]:
    """Names of the field presets shipped with the package."""
    return _preset_names("field")


def robot_presets() -> list[str]:
    """Names of the robot presets shipped with the package."""
    return _preset_names("robot")


def _deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = (
            _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
        )
    return out


def _resolve_base(data: dict[str, Any], kind: str, source: str, depth: int = 0) -> dict[str, Any]:
    base = data.pop("base", None)
    if base is None:
        return data
    if depth > 4:
        raise ConfigError(f"{source}: base presets nest too deeply")
    text, base_source = _preset_text(kind, str(base))
    parent = _resolve_base(_parse_toml(text, base_source), kind, base_source, depth + 1)
    return _deep_merge(parent, data)


def load_preset(kind: str, model: type[ConfigModel], name_or_path: str | Path) -> Any:
    """A ``kind`` preset (``core/presets/<kind>-<name>.toml``) by name, or a TOML file by path,
    with its ``base`` presets merged in, validated as ``model``.

    Raises:
        ConfigError: unknown preset, unreadable file, bad TOML, or a value ``model`` rejects
            (the message names the file, the key, the value and the reason).
    """
    return _load(kind, model, name_or_path)


def preset_names(kind: str) -> list[str]:
    """Names of the ``kind`` presets (``field``, ``robot``, ``team``) shipped with the package."""
    return _preset_names(kind)


def _load(kind: str, model: type[_Model], name_or_path: str | Path) -> Any:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        data, source = load_toml(p), str(p)
    else:
        text, source = _preset_text(kind, str(name_or_path))
        data = _parse_toml(text, source)
    data = _resolve_base(data, kind, source)
    return _validate(model, data, source)


def load_field(name_or_path: str | Path = "persia2003") -> FieldConfig:
    """A field preset by name (``persia2003``, ``msl2024``) or from a TOML file."""
    return _load("field", FieldConfig, name_or_path)


def load_robot(name_or_path: str | Path = "omni3") -> RobotConfig:
    """A robot preset by name (``omni3``, ``omni3-onehead``, ``diff2``) or from a TOML file."""
    return _load("robot", RobotConfig, name_or_path)


def load_sim(path: str | Path | None = None) -> SimConfig:
    """Simulator settings: defaults, or from a TOML file."""
    if path is None:
        return SimConfig()
    return _validate(SimConfig, load_toml(path), str(path))
