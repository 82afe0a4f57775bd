"""Message types between robot agents and the ground station (version 1).

Only the *types* live here; the codec (generic over these dataclasses) and the transports are
elsewhere in ``net/``. Every field is one of: ``int``, ``float``, ``str``, ``bool``, ``None``,
a tuple of those, a numpy float64 array of the fixed shape given in its table, a nested message
dataclass, or a tuple of nested message dataclasses. All messages are frozen.

Frames and units: one global field frame (FCS) for both teams: origin at the centre spot, +x
towards the goal the **home** team (team 0) attacks, +y to the left of +x, heading counter-
clockwise from +x in (-pi, pi]. The away team (team 1) attacks -x. Metres, seconds, radians.

Robot ids are match-wide integers (home 0..n-1, away n..2n-1 in the simulator; any unique ints
are fine). Teams: 0 home, 1 away. ``-1`` means "none" wherever an index is expected.

Worked example: a home robot at ``pose_fcs = [-2, 1, pi/2]`` faces the +y touch line; a ball
it sees 1 m straight ahead is reported as ``BallSighting(pos_fcs=[-2, 2], ...)``.

Version history: v1, first version.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

MESSAGE_VERSION = 1

#: Play states of the AI Core, ordered from most defensive to most offensive. A transition is
#: only ever to a neighbour in this tuple.
PLAY_STATES: tuple[str, ...] = ("defend", "contain", "build", "attack")

#: Referee commands a :class:`GameState` may carry (MSL RefBox 2.0 names, see REFBOX.md).
REFEREE_COMMANDS: tuple[str, ...] = (
    "STOP",
    "START",
    "KICKOFF",
    "FREEKICK",
    "GOALKICK",
    "THROWIN",
    "CORNER",
    "PENALTY",
    "DROP_BALL",
    "PARK",
    "END_PART",
    "HALF_TIME",
    "END_GAME",
)


class MessageError(ValueError):
    """A message with a field of the wrong shape or value; the text names the type and field."""


def _frozen(a: np.ndarray) -> bool:
    """Whether nobody can write ``a``'s data: read-only all the way down to memory it owns or
    to immutable bytes (another message's field, a decoded packet)."""
    base: object = a
    while isinstance(base, np.ndarray):
        if base.flags.writeable:
            return False
        base = base.base
    return base is None or isinstance(base, bytes)


_F64 = np.dtype(np.float64)


def _arr(value: object, shape: tuple[int, ...], owner: str, name: str) -> NDArray[np.float64]:
    if type(value) is np.ndarray and value.dtype == _F64 and _frozen(value):
        a = value  # already immutable: sharing it cannot alias anything that changes
    else:
        a = np.array(value, dtype=np.float64)  # copy: never alias the producer's arrays
    if a.shape != shape:
        raise MessageError(f"{owner}.{name}: shape {a.shape}, expected {shape}")
    # The sum is finite iff every element is (barring overflow, which the full check catches);
    # a Python sum of these few floats is cheaper than a NumPy reduction.
    if not math.isfinite(sum(a.ravel().tolist())) and not np.isfinite(a).all():
        raise MessageError(f"{owner}.{name}: not finite: {a.tolist()}")
    if a is not value:
        a.setflags(write=False)
    return a


def _set_arrays(obj: object, shapes: dict[str, tuple[int, ...]]) -> None:
    owner = type(obj).__name__
    for name, shape in shapes.items():
        object.__setattr__(obj, name, _arr(getattr(obj, name), shape, owner, name))


def _unit(obj: object, name: str) -> None:
    v = getattr(obj, name)
    if not 0.0 <= v <= 1.0:
        raise MessageError(f"{type(obj).__name__}.{name} = {v}: must lie in [0, 1]")


def _zeros(*shape: int) -> NDArray[np.float64]:
    return np.zeros(shape)


class _Message:
    """What every message type shares: its arrays (``_ARRAYS``: field -> shape) are frozen
    float64 arrays of that shape, finite, and ``_check`` holds its other invariants.

    Built in code, ``__post_init__`` copies the arrays it is given (a message never aliases
    its producer's arrays). Decoded (``net.wire_schema`` calls :meth:`__wire_build__`), the
    same checks run on the decoded values without the dataclass constructor and without
    copies: decoded arrays are read-only views of the packet's bytes, already frozen. A
    station opens ten observations of seven messages each per cycle, so this is its hot path.
    """

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {}

    def __post_init__(self) -> None:
        _set_arrays(self, self._ARRAYS)
        self._check()

    def _check(self) -> None:
        """Raise :class:`MessageError` if a field breaks an invariant (arrays aside)."""

    @classmethod
    def __wire_build__(cls, fields: dict[str, Any]) -> Any:
        """The message of decoded ``fields`` (every init field, by name), checked as
        construction checks it."""
        obj = object.__new__(cls)
        owner = cls.__name__
        for name, shape in cls._ARRAYS.items():
            fields[name] = _arr(fields[name], shape, owner, name)
        obj.__dict__.update(fields)
        obj._check()
        return obj


# ------------------------------------------------------------------ agent -> station
@dataclass(frozen=True)
class BallSighting(_Message):
    """One ball seen by one robot, already in the field frame.

    | field | type (unit) | meaning |
    |---|---|---|
    | pos_fcs | float64 (2,) (m) | ball ground position, FCS |
    | distance | float (m) | distance from the observing robot's centre |
    | sigma | float (m) | 1-sigma position error (vision + own pose), isotropic |
    | confidence | float ([0, 1]) | detector confidence |
    """

    pos_fcs: NDArray[np.float64]
    distance: float
    sigma: float
    confidence: float = 1.0

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"pos_fcs": (2,)}

    def _check(self) -> None:
        _unit(self, "confidence")
        if self.sigma <= 0 or self.distance < 0:
            raise MessageError(f"BallSighting: sigma {self.sigma} must be > 0, distance >= 0")


@dataclass(frozen=True)
class ObstacleSighting(_Message):
    """One obstacle (a robot of either team) seen by one robot.

    | field | type (unit) | meaning |
    |---|---|---|
    | pos_fcs | float64 (2,) (m) | obstacle centre, FCS |
    | distance | float (m) | distance from the observing robot's centre |
    | sigma | float (m) | 1-sigma position error, isotropic |
    | radius | float (m) | half the seen width |
    | confidence | float ([0, 1]) | detector confidence |
    | team | int | marker team if seen (0 home, 1 away), -1 unknown |
    """

    pos_fcs: NDArray[np.float64]
    distance: float
    sigma: float
    radius: float = 0.25
    confidence: float = 1.0
    team: int = -1

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"pos_fcs": (2,)}

    def _check(self) -> None:
        _unit(self, "confidence")
        if self.sigma <= 0 or self.distance < 0 or self.radius <= 0:
            raise MessageError("ObstacleSighting: sigma and radius must be > 0, distance >= 0")


@dataclass(frozen=True)
class Observation(_Message):
    """Everything one robot tells the ground station about one camera cycle.

    | field | type (unit) | meaning |
    |---|---|---|
    | robot | int | sender's robot id |
    | team | int | sender's team, 0 home / 1 away |
    | t | float (s) | capture time of the camera frame |
    | pose_fcs | float64 (3,) (m, m, rad) | own pose estimate ``[x, y, theta]`` |
    | pose_cov | float64 (3, 3) (m^2, rad^2) | its covariance |
    | pose_confidence | float ([0, 1]) | localization's confidence |
    | velocity_fcs | float64 (3,) (m/s, rad/s) | own velocity ``[vx, vy, omega]`` |
    | balls | tuple[BallSighting] | ball sightings (usually 0 or 1) |
    | obstacles | tuple[ObstacleSighting] | obstacles seen |
    | ball_engaged | int | kicker index holding the ball in its mouth, -1 none |
    | kicker_ready | tuple[bool] | per kicker: charged |
    """

    robot: int
    team: int
    t: float
    pose_fcs: NDArray[np.float64]
    pose_cov: NDArray[np.float64] = field(default_factory=lambda: np.eye(3) * 1e-2)
    pose_confidence: float = 1.0
    velocity_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(3))
    balls: tuple[BallSighting, ...] = ()
    obstacles: tuple[ObstacleSighting, ...] = ()
    ball_engaged: int = -1
    kicker_ready: tuple[bool, ...] = ()

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {
        "pose_fcs": (3,),
        "pose_cov": (3, 3),
        "velocity_fcs": (3,),
    }

    def _check(self) -> None:
        _unit(self, "pose_confidence")
        if self.team not in (0, 1):
            raise MessageError(f"Observation.team = {self.team}: must be 0 or 1")

    @property
    def pose_sigma_xy(self) -> float:
        """1-sigma position error (m): the root of the mean of the x and y variances."""
        return float(np.sqrt(max(0.5 * (self.pose_cov[0, 0] + self.pose_cov[1, 1]), 0.0)))


@dataclass(frozen=True)
class Heartbeat(_Message):
    """A liveness packet, sent by agents and the station at least once a second.

    | field | type (unit) | meaning |
    |---|---|---|
    | sender | int | robot id, or -1 for the ground station |
    | team | int | sender's team |
    | t | float (s) | send time |
    | seq | int | rising sequence number per sender |
    | status | str | free-form health: "ok", "repair", "no-vision", ... |
    """

    sender: int
    team: int
    t: float
    seq: int
    status: str = "ok"


# ------------------------------------------------------------------ station -> agents
@dataclass(frozen=True)
class TrackedObject(_Message):
    """A fused, tracked object (an opponent or an unknown obstacle).

    | field | type (unit) | meaning |
    |---|---|---|
    | track | int | track id, stable while the track lives |
    | pos_fcs | float64 (2,) (m) | position, FCS |
    | vel_fcs | float64 (2,) (m/s) | velocity, FCS |
    | sigma | float (m) | 1-sigma position error |
    | confidence | float ([0, 1]) | decays with the age of its last sighting |
    """

    track: int
    pos_fcs: NDArray[np.float64]
    vel_fcs: NDArray[np.float64]
    sigma: float
    confidence: float

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"pos_fcs": (2,), "vel_fcs": (2,)}

    def _check(self) -> None:
        _unit(self, "confidence")


@dataclass(frozen=True)
class RobotState(_Message):
    """A teammate as the world model knows it (from its own pose reports).

    | field | type (unit) | meaning |
    |---|---|---|
    | robot | int | robot id |
    | pose_fcs | float64 (3,) (m, m, rad) | pose |
    | vel_fcs | float64 (3,) (m/s, rad/s) | velocity |
    | confidence | float ([0, 1]) | pose confidence times age decay |
    | ball_engaged | int | kicker holding the ball, -1 none |
    | role | str | its current role ("" unknown) |
    """

    robot: int
    pose_fcs: NDArray[np.float64]
    vel_fcs: NDArray[np.float64]
    confidence: float
    ball_engaged: int = -1
    role: str = ""

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"pose_fcs": (3,), "vel_fcs": (3,)}

    def _check(self) -> None:
        _unit(self, "confidence")


@dataclass(frozen=True)
class WorldModel(_Message):
    """One team's belief about the world at time ``t``.

    | field | type (unit) | meaning |
    |---|---|---|
    | team | int | whose belief this is, 0 home / 1 away |
    | t | float (s) | time the model refers to |
    | ball_pos_fcs | float64 (2,) (m) | ball position |
    | ball_vel_fcs | float64 (2,) (m/s) | ball velocity |
    | ball_sigma | float (m) | 1-sigma ball position error |
    | ball_confidence | float ([0, 1]) | 0 when the ball is lost |
    | ball_owner | int | team in possession, 0 / 1, -1 loose or unknown |
    | teammates | tuple[RobotState] | the team's robots, by robot id |
    | opponents | tuple[TrackedObject] | tracked opponents |
    | play_state | str | one of :data:`PLAY_STATES`, "" if none yet |
    | source | str | "fused" (ground station) or "local" (a robot's own) |
    """

    team: int
    t: float
    ball_pos_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(2))
    ball_vel_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(2))
    ball_sigma: float = 1.0
    ball_confidence: float = 0.0
    ball_owner: int = -1
    teammates: tuple[RobotState, ...] = ()
    opponents: tuple[TrackedObject, ...] = ()
    play_state: str = ""
    source: str = "fused"

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"ball_pos_fcs": (2,), "ball_vel_fcs": (2,)}

    def _check(self) -> None:
        _unit(self, "ball_confidence")
        if self.play_state and self.play_state not in PLAY_STATES:
            raise MessageError(f"WorldModel.play_state = {self.play_state!r}: not a play state")

    def teammate(self, robot: int) -> RobotState | None:
        """The teammate with id ``robot``, or None."""
        for m in self.teammates:
            if m.robot == robot:
                return m
        return None


@dataclass(frozen=True)
class Assignment(_Message):
    """What the ground station asks of one robot for the next cycle.

    | field | type (unit) | meaning |
    |---|---|---|
    | robot | int | robot id |
    | t | float (s) | decision time |
    | role | str | role ("goalkeeper", "attacker", "supporter", "defender") |
    | behaviour | str | behaviour name (see ``strategy.behaviours.BEHAVIOURS``) |
    | target_fcs | float64 (3,) (m, m, rad) | target pose the behaviour chose |
    | aim_fcs | float64 (2,) (m) | point the behaviour aims the ball at (goal, teammate) |
    | kick_kicker | int | kicker lined up for a shot/pass: permission to kick; -1 none |
    | kick_speed | float (m/s) | ball speed of the kick, 0 for the kicker's maximum |
    | mark | int | opponent track id to mark, -1 none |
    """

    robot: int
    t: float
    role: str
    behaviour: str
    target_fcs: NDArray[np.float64]
    aim_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(2))
    kick_kicker: int = -1
    kick_speed: float = 0.0
    mark: int = -1

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"target_fcs": (3,), "aim_fcs": (2,)}

    def _check(self) -> None:
        if self.kick_speed < 0:
            raise MessageError(f"Assignment.kick_speed = {self.kick_speed}: must be >= 0")


@dataclass(frozen=True)
class GameState(_Message):
    """The referee's view of the game, as the station's refbox client keeps it.

    | field | type (unit) | meaning |
    |---|---|---|
    | t | float (s) | time of the state |
    | command | str | last RefBox command, one of :data:`REFEREE_COMMANDS` |
    | target_team | int | team the set piece is for, 0 / 1, -1 both or none |
    | phase | str | "pre_game", "first_half", "half_time", "second_half", "ended" |
    | score_home | int | goals of team 0 |
    | score_away | int | goals of team 1 |
    | time_remaining | float (s) | left in the current half |
    | command_t | float (s) | when ``command`` arrived |
    | ball_pos_fcs | float64 (2,) (m) | where a set piece is taken (referee's placement) |
    """

    t: float
    command: str = "STOP"
    target_team: int = -1
    phase: str = "pre_game"
    score_home: int = 0
    score_away: int = 0
    time_remaining: float = 0.0
    command_t: float = 0.0
    ball_pos_fcs: NDArray[np.float64] = field(default_factory=lambda: _zeros(2))

    _ARRAYS: ClassVar[dict[str, tuple[int, ...]]] = {"ball_pos_fcs": (2,)}

    def _check(self) -> None:
        if self.command not in REFEREE_COMMANDS:
            raise MessageError(f"GameState.command = {self.command!r}: not a RefBox command")
        if self.target_team not in (-1, 0, 1):
            raise MessageError(f"GameState.target_team = {self.target_team}: must be -1, 0, 1")

    @property
    def running(self) -> bool:
        """True in open play (after START)."""
        return self.command == "START"


MESSAGE_TYPES: tuple[type, ...] = (
    BallSighting,
    ObstacleSighting,
    Observation,
    Heartbeat,
    TrackedObject,
    RobotState,
    WorldModel,
    Assignment,
    GameState,
)
