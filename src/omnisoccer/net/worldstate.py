"""The world state a base station sends the RefBox (>= 10 Hz), and its schema check.

The league's JSON Schema (draft-4, ``schemas/worldstate-schema.json``, a verbatim copy of the
RefBox's own; see ``docs/msl-protocol.md``) requires ``type``, ``teamName``, ``intention``,
``robots``, ``balls``, ``obstacles`` and ``ageMs``. Units: m, rad, m/s, rad/s; ``pose`` is
``[x, y, heading]`` in the field frame. JSON has no NaN: a non-finite number is sent as
``null`` (the schema allows ``null`` in every array).

| key | Type (Unit) | from |
|---|---|---|
| robots[].id | number | robot id |
| robots[].pose | [x (m), y (m), heading (rad)] | ``Teammates.pose_fcs`` |
| robots[].targetPose | [x (m), y (m), heading (rad)] | the assignment's ``target_fcs`` |
| robots[].velocity | [vx (m/s), vy (m/s), omega (rad/s)] | ``Teammates.vel_fcs`` |
| robots[].ballEngaged | 0 or 1 | ``ball_engaged >= 0`` |
| balls[].position | [x, y, z] (m) | ``WorldModel.ball_pos_fcs`` and z = 0 |
| balls[].velocity | [vx, vy, vz] (m/s) | ``WorldModel.ball_vel_fcs`` and 0 |
| obstacles[].position | [x, y] (m) | ``Opponents.pos_fcs`` |
| ageMs | number (ms) | age of the information |
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from importlib import resources
from typing import Any

import msgspec

from omnisoccer.net.wire_schema import enc_hook

SCHEMA_RESOURCE = "schemas/worldstate-schema.json"


class WorldStateError(ValueError):
    """A world state that cannot be encoded as JSON."""


class WsRobot(msgspec.Struct, frozen=True, rename="camel"):
    """One of our robots in the world state (field frame; m, rad, m/s, rad/s); on the wire
    its fields in camelCase, ``targetPose`` its pose when none is given, ``ballEngaged`` 0 or
    1."""

    id: int
    pose: tuple[float, float, float]
    target_pose: tuple[float, float, float] | None = None
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    intention: str = ""
    battery_level: float = 100.0
    ball_engaged: int = 0

    def __post_init__(self) -> None:
        if self.target_pose is None:
            msgspec.structs.force_setattr(self, "target_pose", self.pose)
        msgspec.structs.force_setattr(self, "ball_engaged", int(bool(self.ball_engaged)))


class WsBall(msgspec.Struct, frozen=True):
    """A ball in the world state (m, m/s; confidence in [0, 1])."""

    position: tuple[float, float, float]
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    confidence: float = 1.0


class WsObstacle(msgspec.Struct, frozen=True):
    """An obstacle in the world state (m, m/s; confidence in [0, 1])."""

    position: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.25
    confidence: float = 1.0


class WorldState(msgspec.Struct, frozen=True, rename="camel", tag="worldstate", tag_field="type"):
    """Everything one world-state message carries; on the wire ``"type": "worldstate"`` and
    its fields in camelCase (msgspec writes a non-finite number as ``null``)."""

    team_name: str
    intention: str = ""
    robots: tuple[WsRobot, ...] = ()
    balls: tuple[WsBall, ...] = ()
    obstacles: tuple[WsObstacle, ...] = ()
    age_ms: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The schema's top-level object, as JSON reads back."""
        return msgspec.json.decode(encode_worldstate(self)[:-1])


def encode_worldstate(obj: Mapping[str, Any] | WorldState) -> bytes:
    """JSON + NUL, ready for the RefBox socket.

    Raises:
        WorldStateError: the object holds something JSON cannot carry (or, in a mapping,
            NaN/inf).
    """
    try:
        if isinstance(obj, WorldState):
            return _ENCODER.encode(obj) + b"\0"
        return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode() + b"\0"
    except (ValueError, TypeError) as e:
        raise WorldStateError(f"world state is not JSON-serialisable: {e}") from None


_ENCODER = msgspec.json.Encoder(enc_hook=enc_hook)  # NumPy scalars as the numbers they hold


def world_state_from_model(
    wm: Any,
    team_name: str,
    intention: str = "",
    age_ms: float = 0.0,
    targets: Mapping[int, Sequence[float]] | None = None,
    intentions: Mapping[int, str] | None = None,
    mirror: bool = False,
) -> WorldState:
    """A world state from a ``net.messages.WorldModel``.

    Args:
        wm: the fused world model (``teammates``, ``ball_*``, ``opponents``).
        team_name: our team name.
        intention: team intention, e.g. ``"attack"``.
        age_ms: age of the model (ms).
        targets: robot id -> target pose ``[x, y, heading]`` (from the assignments).
        intentions: robot id -> intention text (e.g. the behaviour name).
        mirror: rotate everything by pi (for the away team, whose own frame is the RefBox's).
    """
    s = -1.0 if mirror else 1.0
    dth = math.pi if mirror else 0.0
    targets = targets or {}
    intentions = intentions or {}

    def pose(p: Sequence[float]) -> tuple[float, float, float]:
        th = math.remainder(float(p[2]) + dth, 2 * math.pi)
        return (s * float(p[0]), s * float(p[1]), th)

    mates = wm.teammates
    robots = tuple(
        WsRobot(
            id=rid,
            pose=pose(p),
            target_pose=pose(targets[rid]) if rid in targets else None,
            velocity=(s * v[0], s * v[1], v[2]),
            intention=intentions.get(rid, role),
            ball_engaged=engaged >= 0,
        )
        for rid, p, v, role, engaged in zip(
            mates.robot,
            mates.pose_fcs.tolist(),
            mates.vel_fcs.tolist(),
            mates.role,
            mates.ball_engaged,
            strict=True,
        )
    )
    balls: tuple[WsBall, ...] = ()
    if wm.ball_confidence > 0.0:
        bp, bv = wm.ball_pos_fcs, wm.ball_vel_fcs
        balls = (
            WsBall(
                (s * float(bp[0]), s * float(bp[1]), 0.0),
                (s * float(bv[0]), s * float(bv[1]), 0.0),
                float(wm.ball_confidence),
            ),
        )
    opps = wm.opponents
    obstacles = tuple(
        WsObstacle((s * p[0], s * p[1]), (s * v[0], s * v[1]), confidence=c)
        for p, v, c in zip(
            opps.pos_fcs.tolist(), opps.vel_fcs.tolist(), opps.confidence.tolist(), strict=True
        )
    )
    return WorldState(team_name, intention, robots, balls, obstacles, age_ms)


@lru_cache(maxsize=1)
def worldstate_schema() -> dict[str, Any]:
    """The league's world-state JSON Schema (draft-4), loaded from the package data."""
    text = resources.files("omnisoccer.net").joinpath(SCHEMA_RESOURCE).read_text("utf-8")
    return json.loads(text)


class WorldStateValidator:
    """Checks world-state objects against the league's schema (``jsonschema`` Draft 4).

    Args:
        schema: the schema; defaults to :func:`worldstate_schema`.
    """

    def __init__(self, schema: Mapping[str, Any] | None = None) -> None:
        import jsonschema  # local: only the station and the emulator need it

        s = dict(schema if schema is not None else worldstate_schema())
        jsonschema.Draft4Validator.check_schema(s)
        self._v = jsonschema.Draft4Validator(s)

    def errors(self, obj: Any) -> list[str]:
        """Every schema violation, as ``"<json path>: <message>"``; empty if valid."""
        return [f"{e.json_path}: {e.message}" for e in self._v.iter_errors(obj)]

    def is_valid(self, obj: Any) -> bool:
        """True if ``obj`` satisfies the schema."""
        return self._v.is_valid(obj)
