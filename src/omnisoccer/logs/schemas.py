"""JSON Schemas of the log's channels: Foxglove's well-known types and our own two.

Foxglove opens a channel whose schema is named ``foxglove.SceneUpdate`` (etc.) with
``jsonschema`` encoding and draws it with its built-in panels; the schema text itself only
has to describe the JSON. These follow Foxglove's published message definitions
(``foxglove.SceneUpdate``, ``foxglove.FrameTransform``, ``foxglove.CompressedImage``), field
for field, for the parts we write. Bytes are base64 strings in JSON encoding.

Channels written by :class:`omnisoccer.logs.MatchRecorder`:

| topic | schema | content |
|---|---|---|
| ``/monitor/field`` | ``omnisoccer.FieldView`` | the static field, once |
| ``/monitor/frame`` | ``omnisoccer.MonitorFrame`` | every frame, lossless (replay reads this) |
| ``/field`` | ``foxglove.SceneUpdate`` | the field's lines and goals, once, lifetime forever |
| ``/robots`` | ``foxglove.SceneUpdate`` | robot bodies, kicker heads, labels in robot frames |
|  |  | (frame-locked; re-sent when a label changes and every second) |
| ``/tf`` | ``foxglove.FrameTransform`` | one per robot per frame: ``field`` -> ``home_1`` ... |
| ``/scene`` | ``foxglove.SceneUpdate`` | beliefs, ball, fused ball and opponents, scoreboard |
| ``/camera/image`` | ``foxglove.CompressedImage`` | when a frame carries a (new) camera image |
| ``/errors`` | ``omnisoccer.Errors`` | belief and world-model errors (m, rad), for a Plot panel |
"""

from __future__ import annotations

import json
from typing import Any

_NUM = {"type": "number"}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_BOOL = {"type": "boolean"}


def _obj(title: str, props: dict[str, Any], **extra: Any) -> dict[str, Any]:
    """An object schema; Foxglove's own types require every field, as Foxglove's do."""
    if title.startswith("foxglove.") or title in ("time", "duration"):
        extra.setdefault("required", list(props))
    return {"title": title, "type": "object", "properties": props, **extra}


_NSEC = {"type": "integer", "minimum": 0, "maximum": 999_999_999}
TIME = _obj("time", {"sec": {"type": "integer", "minimum": 0}, "nsec": _NSEC})
DURATION = _obj("duration", {"sec": _INT, "nsec": _NSEC})
VECTOR3 = _obj("foxglove.Vector3", {"x": _NUM, "y": _NUM, "z": _NUM})
POINT3 = _obj("foxglove.Point3", {"x": _NUM, "y": _NUM, "z": _NUM})
QUATERNION = _obj("foxglove.Quaternion", {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM})
POSE = _obj("foxglove.Pose", {"position": VECTOR3, "orientation": QUATERNION})
COLOR = _obj("foxglove.Color", {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM})


def _array(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


ARROW = _obj(
    "foxglove.ArrowPrimitive",
    {
        "pose": POSE,
        "shaft_length": _NUM,
        "shaft_diameter": _NUM,
        "head_length": _NUM,
        "head_diameter": _NUM,
        "color": COLOR,
    },
)
CUBE = _obj("foxglove.CubePrimitive", {"pose": POSE, "size": VECTOR3, "color": COLOR})
SPHERE = _obj("foxglove.SpherePrimitive", {"pose": POSE, "size": VECTOR3, "color": COLOR})
CYLINDER = _obj(
    "foxglove.CylinderPrimitive",
    {"pose": POSE, "size": VECTOR3, "bottom_scale": _NUM, "top_scale": _NUM, "color": COLOR},
)
LINE = _obj(
    "foxglove.LinePrimitive",
    {
        "type": {"type": "integer", "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
        "pose": POSE,
        "thickness": _NUM,
        "scale_invariant": _BOOL,
        "points": _array(POINT3),
        "color": COLOR,
        "colors": _array(COLOR),
        "indices": _array(_INT),
    },
)
TRIANGLE = _obj(
    "foxglove.TriangleListPrimitive",
    {
        "pose": POSE,
        "points": _array(POINT3),
        "color": COLOR,
        "colors": _array(COLOR),
        "indices": _array(_INT),
    },
)
TEXT = _obj(
    "foxglove.TextPrimitive",
    {
        "pose": POSE,
        "billboard": _BOOL,
        "font_size": _NUM,
        "scale_invariant": _BOOL,
        "color": COLOR,
        "text": _STR,
    },
)
MODEL = _obj(
    "foxglove.ModelPrimitive",
    {
        "pose": POSE,
        "scale": VECTOR3,
        "color": COLOR,
        "override_color": _BOOL,
        "url": _STR,
        "media_type": _STR,
        "data": {"type": "string", "contentEncoding": "base64"},
    },
)
KEY_VALUE = _obj("foxglove.KeyValuePair", {"key": _STR, "value": _STR})

SCENE_ENTITY = _obj(
    "foxglove.SceneEntity",
    {
        "timestamp": TIME,
        "frame_id": _STR,
        "id": _STR,
        "lifetime": DURATION,
        "frame_locked": _BOOL,
        "metadata": _array(KEY_VALUE),
        "arrows": _array(ARROW),
        "cubes": _array(CUBE),
        "spheres": _array(SPHERE),
        "cylinders": _array(CYLINDER),
        "lines": _array(LINE),
        "triangles": _array(TRIANGLE),
        "texts": _array(TEXT),
        "models": _array(MODEL),
    },
)
SCENE_DELETION = _obj(
    "foxglove.SceneEntityDeletion",
    {
        "timestamp": TIME,
        "type": {"type": "integer", "description": "0 MATCHING_ID, 1 ALL"},
        "id": _STR,
    },
)

SCENE_UPDATE = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    **_obj(
        "foxglove.SceneUpdate",
        {"deletions": _array(SCENE_DELETION), "entities": _array(SCENE_ENTITY)},
    ),
}
FRAME_TRANSFORM = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    **_obj(
        "foxglove.FrameTransform",
        {
            "timestamp": TIME,
            "parent_frame_id": _STR,
            "child_frame_id": _STR,
            "translation": VECTOR3,
            "rotation": QUATERNION,
        },
    ),
}
COMPRESSED_IMAGE = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    **_obj(
        "foxglove.CompressedImage",
        {
            "timestamp": TIME,
            "frame_id": _STR,
            "data": {"type": "string", "contentEncoding": "base64"},
            "format": {"type": "string", "description": "jpeg or png"},
        },
    ),
}
ERRORS = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    **_obj(
        "omnisoccer.Errors",
        {
            "timestamp": TIME,
            "t": _NUM,
            "ball_error_m": {"type": ["number", "null"]},
            "mean_pose_error_m": {"type": ["number", "null"]},
            "max_pose_error_m": {"type": ["number", "null"]},
        },
        additionalProperties={"type": ["number", "null"]},
        description="per-robot keys: <team>_<id>_pose_error_m, <team>_<id>_heading_error_rad",
    ),
}
MONITOR_FRAME = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    **_obj(
        "omnisoccer.MonitorFrame",
        {
            "t": _NUM,
            "score": _array(_INT),
            "clock": _NUM,
            "half": _INT,
            "referee": _STR,
            "play_state": {"type": "object"},
            "field": _STR,
            "robots": _array({"type": "object"}),
            "ball": _array(_NUM),
            "ball_fused": {"type": ["array", "null"]},
            "ball_conf": _NUM,
            "opponents": _array(_array(_NUM)),
            "camera": {"type": ["object", "null"]},
            "paused": _BOOL,
            "speed": _NUM,
        },
        required=["t", "score", "clock", "half", "referee", "field", "robots", "ball"],
    ),
}
FIELD_VIEW = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    **_obj(
        "omnisoccer.FieldView",
        {
            "name": _STR,
            "length": _NUM,
            "width": _NUM,
            "line_width": _NUM,
            "border": _NUM,
            "segments": _array(_array(_NUM)),
            "arcs": _array(_array(_NUM)),
            "marks": _array(_array(_NUM)),
            "goals": _array({"type": "array"}),
        },
        required=["name", "length", "width", "segments", "arcs", "goals"],
    ),
}

SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.SceneUpdate": SCENE_UPDATE,
    "foxglove.FrameTransform": FRAME_TRANSFORM,
    "foxglove.CompressedImage": COMPRESSED_IMAGE,
    "omnisoccer.Errors": ERRORS,
    "omnisoccer.MonitorFrame": MONITOR_FRAME,
    "omnisoccer.FieldView": FIELD_VIEW,
}
"""Schema name -> JSON Schema (dict)."""

TOPICS: dict[str, str] = {
    "/monitor/field": "omnisoccer.FieldView",
    "/monitor/frame": "omnisoccer.MonitorFrame",
    "/field": "foxglove.SceneUpdate",
    "/robots": "foxglove.SceneUpdate",
    "/scene": "foxglove.SceneUpdate",
    "/tf": "foxglove.FrameTransform",
    "/camera/image": "foxglove.CompressedImage",
    "/errors": "omnisoccer.Errors",
}
"""Topic -> schema name, for every channel a match log has."""


def schema_bytes(name: str) -> bytes:
    """The schema ``name`` as compact JSON bytes (what goes into the MCAP Schema record)."""
    return json.dumps(SCHEMAS[name], separators=(",", ":")).encode()
