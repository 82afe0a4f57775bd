"""The log's channels: Foxglove's typed messages (from foxglove-sdk) and our own JSON ones.

Foxglove's types (``foxglove.SceneUpdate`` ...) are protobuf, with the schema that
foxglove-sdk writes; our three types are JSON, with the JSON Schemas msgspec derives from the
typed forms below (``FieldView`` is the dataclass itself).

| topic | schema | content |
|---|---|---|
| ``/monitor/field`` | ``omnisoccer.FieldView`` | the static field, once |
| ``/monitor/frame`` | ``omnisoccer.MonitorFrame`` | every frame, lossless (replay reads this) |
| ``/field`` | ``foxglove.SceneUpdate`` | the field's lines and goals, once, lifetime forever |
| ``/robots`` | ``foxglove.SceneUpdate`` | robot bodies, kicker heads, labels in robot frames |
|  |  | (frame-locked; re-sent when a label changes and every second) |
| ``/tf`` | ``foxglove.FrameTransforms`` | every robot's transform ``field`` -> ``home_1`` ... |
| ``/scene`` | ``foxglove.SceneUpdate`` | beliefs, ball, fused ball and opponents, scoreboard |
| ``/camera/image`` | ``foxglove.CompressedImage`` | when a frame carries a (new) camera image |
| ``/errors`` | ``omnisoccer.Errors`` | belief and world-model errors (m, rad), for a Plot panel |
"""

from __future__ import annotations

from typing import Annotated, Any, TypedDict

import msgspec

from omnisoccer.monitor.frames import FieldView


class Time(TypedDict):
    """A Foxglove time: whole seconds and nanoseconds."""

    sec: Annotated[int, msgspec.Meta(ge=0)]
    nsec: int


class Errors(TypedDict):
    """Belief errors of one frame (m, rad; None without a belief); per-robot keys
    ``<team>_<id>_pose_error_m``, ``<team>_<id>_heading_error_rad``."""

    timestamp: Time
    t: float
    ball_error_m: float | None
    mean_pose_error_m: float | None
    max_pose_error_m: float | None


class MonitorFrameJSON(TypedDict):
    """``MonitorFrame.to_dict`` (monitor.frames' wire table)."""

    t: float
    score: list[int]
    clock: float
    half: int
    referee: str
    play_state: dict[str, str]
    field: str
    robots: list[dict[str, Any]]
    ball: list[float]
    ball_fused: list[float] | None
    ball_conf: float
    opponents: list[list[float]]
    camera: dict[str, Any] | None
    paused: bool
    speed: float


def json_schema(title: str, t: Any, **extra: Any) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) msgspec derives from ``t``, with ``t``'s own at the
    top (its nested types under ``$defs``), titled ``title``, plus ``extra`` keywords."""
    doc = msgspec.json.schema(t)
    defs = doc.pop("$defs", {})
    top = defs.pop(doc.pop("$ref").rsplit("/", 1)[1], doc)
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", **top, "title": title}
    return schema | extra | ({"$defs": defs} if defs else {})


SCHEMAS: dict[str, dict[str, Any]] = {
    "omnisoccer.Errors": json_schema(
        "omnisoccer.Errors", Errors, additionalProperties={"type": ["number", "null"]}
    ),
    "omnisoccer.MonitorFrame": json_schema("omnisoccer.MonitorFrame", MonitorFrameJSON),
    "omnisoccer.FieldView": json_schema("omnisoccer.FieldView", FieldView),
}
"""Schema name -> JSON Schema of our own (JSON-encoded) channels."""

TOPICS: dict[str, str] = {
    "/monitor/field": "omnisoccer.FieldView",
    "/monitor/frame": "omnisoccer.MonitorFrame",
    "/field": "foxglove.SceneUpdate",
    "/robots": "foxglove.SceneUpdate",
    "/scene": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransforms",
    "/camera/image": "foxglove.CompressedImage",
    "/errors": "omnisoccer.Errors",
}
"""Topic -> schema name, for every channel a match log has."""
