"""What the match loop hands the monitor each tick: :class:`MonitorFrame`, and the static field.

Frames: every pose and position is in the *world* frame, i.e. the home team's FCS (origin at
the centre spot, +x towards the away goal, +y to the left, heading CCW from +x, rad). Kicker
angles are in the robot frame (RCS, rad, 0 along kicker 0). Times are simulation seconds.

Wire form (``to_dict`` / ``to_json``), one JSON object per frame:

| key | type (unit) | meaning |
|---|---|---|
| ``t`` | float (s) | simulation time |
| ``score`` | [int, int] | home, away |
| ``clock`` / ``half`` | float (s) / int | game clock of the half, half number (1, 2, ...) |
| ``referee`` | str | last referee command |
| ``play_state`` | {team: str} | AI Core play state per team |
| ``field`` | str | field preset name (the lines come once, as :class:`FieldView`) |
| ``robots`` | [robot] | id, team, preset, kickers (rad RCS), truth/belief/target [x, y, th] |
| ``ball`` | [x, y, z] (m) | ball truth |
| ``ball_fused`` / ``ball_conf`` | [x, y] or null (m) / float 0..1 | fused world-model ball |
| ``opponents`` | [[x, y], ...] (m) | fused opponents |
| ``camera`` | object or null | robot id, mime, detections (image bytes travel separately) |
"""

from __future__ import annotations

import base64
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.detections import Detections

TEAMS = ("home", "away")


class FrameError(ValueError):
    """A monitor frame (or part of one) is malformed; the message names the field."""


def _vec(value: ArrayLike | None, shape: tuple[int, ...], where: str, optional: bool = False):
    if value is None:
        if optional:
            return None
        raise FrameError(f"{where}: required, got None")
    try:
        arr = np.array(value, dtype=float)  # a private, read-only copy
    except (TypeError, ValueError) as exc:
        raise FrameError(f"{where}: not numeric ({exc})") from None
    if len(shape) == 2 and shape[0] == -1 and arr.size == 0:
        arr = arr.reshape(0, shape[1])
    ok = arr.ndim == len(shape) and all(s in (-1, a) for s, a in zip(shape, arr.shape, strict=True))
    if not ok:
        raise FrameError(f"{where}: expected shape {shape}, got {arr.shape}")
    finite = (
        all(map(math.isfinite, arr.tolist())) if arr.ndim == 1 else bool(np.isfinite(arr).all())
    )
    if not finite:
        raise FrameError(f"{where}: contains NaN or inf")
    arr.setflags(write=False)
    return arr


def _round(arr: NDArray[np.float64] | None, digits: int = 4) -> list | None:
    if arr is None:
        return None
    if arr.ndim == 1:  # the common (3,) case: plain floats are faster than np.round here
        return [round(v, digits) for v in arr.tolist()]
    return np.round(arr, digits).tolist()


@dataclass(frozen=True, eq=False)
class RobotView:
    """One robot as the monitor draws it.

    Attributes:
        robot_id: number shown on the robot (unique within its team).
        team: ``"home"`` or ``"away"``.
        preset: robot preset name (``omni3``, ``diff2``...).
        kicker_angles_rcs: kicker directions (rad, RCS), e.g. (0, 2pi/3, 4pi/3).
        pose_truth: (3,) ground truth [x (m), y (m), heading (rad)], world frame.
        pose_belief: (3,) the robot's own estimate, same frame, or None.
        role / behaviour: strategy labels ("" when unknown).
        target: (3,) the pose it is driving to, or None.
        radius: footprint radius (m), for drawing.
    """

    robot_id: int
    team: str
    preset: str
    kicker_angles_rcs: tuple[float, ...]
    pose_truth: NDArray[np.float64]
    pose_belief: NDArray[np.float64] | None = None
    role: str = ""
    behaviour: str = ""
    target: NDArray[np.float64] | None = None
    radius: float = 0.25

    def __post_init__(self) -> None:
        where = f"robot {self.team}/{self.robot_id}"
        if self.team not in TEAMS:
            raise FrameError(f"{where}.team: expected one of {TEAMS}, got {self.team!r}")
        set_ = object.__setattr__
        set_(self, "pose_truth", _vec(self.pose_truth, (3,), f"{where}.pose_truth"))
        set_(self, "pose_belief", _vec(self.pose_belief, (3,), f"{where}.pose_belief", True))
        set_(self, "target", _vec(self.target, (3,), f"{where}.target", True))
        kick = tuple(float(a) for a in self.kicker_angles_rcs)
        if not all(math.isfinite(a) for a in kick):
            raise FrameError(f"{where}.kicker_angles_rcs: contains NaN or inf")
        set_(self, "kicker_angles_rcs", kick)
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise FrameError(f"{where}.radius: expected > 0 m, got {self.radius}")

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (see the module table)."""
        return {
            "id": int(self.robot_id),
            "team": self.team,
            "preset": self.preset,
            "kickers": [round(a, 4) for a in self.kicker_angles_rcs],
            "truth": _round(self.pose_truth),
            "belief": _round(self.pose_belief),
            "role": self.role,
            "behaviour": self.behaviour,
            "target": _round(self.target),
            "radius": self.radius,
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RobotView:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                robot_id=int(d["id"]),
                team=d["team"],
                preset=d.get("preset", ""),
                kicker_angles_rcs=tuple(d.get("kickers", ())),
                pose_truth=d["truth"],
                pose_belief=d.get("belief"),
                role=d.get("role", ""),
                behaviour=d.get("behaviour", ""),
                target=d.get("target"),
                radius=float(d.get("radius", 0.25)),
            )
        except KeyError as exc:
            raise FrameError(f"robot dict: missing key {exc}") from None


def image_mime(data: bytes) -> str:
    """MIME type of JPEG or PNG ``data`` from its magic bytes.

    Raises:
        FrameError: when it is neither.
    """
    if data[:3] == b"\xff\xd8\xff":
        return "image/jpeg"
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "image/png"
    raise FrameError(f"camera.image: not JPEG or PNG (starts {data[:8]!r})")


def detections_to_dict(det: Detections | None) -> dict[str, Any] | None:
    """JSON-able form of one camera frame's :class:`Detections` (bearings rad RCS, m)."""
    if det is None:
        return None
    return {
        "t": det.t,
        "balls": [[b.bearing, b.distance, b.confidence] for b in det.balls],
        "goals": [[g.colour, g.left_bearing, g.right_bearing] for g in det.goals],
        "obstacles": [[o.bearing, o.distance, o.width] for o in det.obstacles],
        "lines": np.round(np.asarray(det.line_points_rcs, float), 3).tolist(),
    }


@dataclass(frozen=True, eq=False)
class CameraView:
    """One robot's omni-camera image (JPEG or PNG bytes) and what vision found in it."""

    robot_id: int
    team: str
    image: bytes
    detections: Detections | dict[str, Any] | None = None
    mime: str = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.image, bytes | bytearray | memoryview):
            raise FrameError(f"camera.image: expected bytes, got {type(self.image).__name__}")
        object.__setattr__(self, "image", bytes(self.image))
        object.__setattr__(self, "mime", image_mime(self.image))
        if isinstance(self.detections, Detections):
            object.__setattr__(self, "detections", detections_to_dict(self.detections))

    def meta(self) -> dict[str, Any]:
        """Everything but the bytes."""
        return {
            "robot": self.robot_id,
            "team": self.team,
            "mime": self.mime,
            "bytes": len(self.image),
            "detections": self.detections,
        }


@dataclass(frozen=True, eq=False)
class MonitorFrame:
    """The state of the match at one tick, as the monitor and the logs see it.

    Attributes:
        t: simulation time (s).
        score: (home, away) goals.
        clock: game clock of the current half (s).
        half: half number (1, 2, ...).
        referee: last referee command (``"STOP"``, ``"KICKOFF_HOME"`` ...).
        play_state: AI Core play state per team, e.g. ``{"home": "attack"}``.
        field: field preset name.
        robots: every robot on the field.
        ball_truth: (3,) ball centre (m), world frame.
        ball_fused: (2,) world-model ball (m) or None; ``ball_confidence`` in [0, 1].
        opponents_fused: (k, 2) world-model opponents (m).
        camera: one robot's camera image, or None.
        paused / speed: match-loop state (speed = simulated s per wall s).
    """

    t: float
    score: tuple[int, int]
    clock: float
    half: int
    referee: str
    play_state: Mapping[str, str]
    field: str
    robots: tuple[RobotView, ...]
    ball_truth: NDArray[np.float64]
    ball_fused: NDArray[np.float64] | None = None
    ball_confidence: float = 0.0
    opponents_fused: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    camera: CameraView | None = None
    paused: bool = False
    speed: float = 1.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("t", "clock", "ball_confidence", "speed"):
            v = getattr(self, name)
            if not isinstance(v, int | float | np.floating) or not math.isfinite(v):
                raise FrameError(f"frame.{name}: expected a finite number, got {v!r}")
        if len(self.score) != 2:
            raise FrameError(f"frame.score: expected (home, away), got {self.score!r}")
        set_(self, "score", (int(self.score[0]), int(self.score[1])))
        if not 0.0 <= self.ball_confidence <= 1.0:
            raise FrameError(f"frame.ball_confidence: expected 0..1, got {self.ball_confidence}")
        set_(self, "robots", tuple(self.robots))
        for i, r in enumerate(self.robots):
            if not isinstance(r, RobotView):
                raise FrameError(f"frame.robots[{i}]: expected RobotView, got {type(r).__name__}")
        set_(self, "ball_truth", _vec(self.ball_truth, (3,), "frame.ball_truth"))
        set_(self, "ball_fused", _vec(self.ball_fused, (2,), "frame.ball_fused", True))
        set_(self, "opponents_fused", _vec(self.opponents_fused, (-1, 2), "frame.opponents_fused"))
        set_(self, "play_state", dict(self.play_state))

    def to_dict(self, include_image: bool = False) -> dict[str, Any]:
        """Plain JSON-able dict (module table). Image bytes only with ``include_image``
        (base64 under ``camera.data``); the live monitor sends them as a binary message."""
        cam = None
        if self.camera is not None:
            cam = self.camera.meta()
            if include_image:
                cam["data"] = base64.b64encode(self.camera.image).decode("ascii")
        return {
            "t": float(self.t),  # exact: it is the log's time key
            "score": list(self.score),
            "clock": round(float(self.clock), 3),
            "half": int(self.half),
            "referee": self.referee,
            "play_state": dict(self.play_state),
            "field": self.field,
            "robots": [r.to_dict() for r in self.robots],
            "ball": _round(self.ball_truth),
            "ball_fused": _round(self.ball_fused),
            "ball_conf": round(float(self.ball_confidence), 3),
            "opponents": _round(self.opponents_fused, 3),
            "camera": cam,
            "paused": bool(self.paused),
            "speed": float(self.speed),
        }

    def to_json(self, include_image: bool = False) -> str:
        """Compact JSON text of :meth:`to_dict`."""
        return json.dumps(self.to_dict(include_image), separators=(",", ":"))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], image: bytes | None = None) -> MonitorFrame:
        """Inverse of :meth:`to_dict`; ``image`` (or ``camera.data``) supplies the bytes."""
        try:
            cam_d = d.get("camera")
            camera = None
            if cam_d is not None:
                data = image if image is not None else cam_d.get("data")
                if isinstance(data, str):
                    data = base64.b64decode(data)
                if data:
                    camera = CameraView(
                        int(cam_d["robot"]), cam_d["team"], data, cam_d.get("detections")
                    )
            return cls(
                t=float(d["t"]),
                score=tuple(d["score"]),
                clock=float(d["clock"]),
                half=int(d["half"]),
                referee=d["referee"],
                play_state=d.get("play_state", {}),
                field=d["field"],
                robots=tuple(RobotView.from_dict(r) for r in d["robots"]),
                ball_truth=d["ball"],
                ball_fused=d.get("ball_fused"),
                ball_confidence=float(d.get("ball_conf", 0.0)),
                opponents_fused=d.get("opponents") or np.zeros((0, 2)),
                camera=camera,
                paused=bool(d.get("paused", False)),
                speed=float(d.get("speed", 1.0)),
            )
        except KeyError as exc:
            raise FrameError(f"frame dict: missing key {exc}") from None

    @classmethod
    def from_json(cls, text: str | bytes) -> MonitorFrame:
        """Inverse of :meth:`to_json`."""
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            raise FrameError(f"frame JSON: {exc}") from None


@dataclass(frozen=True)
class FieldView:
    """The static field, sent once to each client on connect (m, world frame).

    Attributes:
        name: preset name.
        length / width / line_width / border: outer lines' size, line width, safety border (m).
        segments: ((x0, y0, x1, y1), ...) straight line centres.
        arcs: ((cx, cy, r, start, end), ...) arcs, angles rad CCW.
        marks: ((x, y), ...) spots.
        goals: ((x, inner_width, depth, colour), ...) goal 0 (-x) then goal 1 (+x).
    """

    name: str
    length: float
    width: float
    line_width: float
    border: float
    segments: tuple[tuple[float, float, float, float], ...]
    arcs: tuple[tuple[float, float, float, float, float], ...]
    marks: tuple[tuple[float, float], ...]
    goals: tuple[tuple[float, float, float, str], ...]

    @classmethod
    def from_geometry(cls, geometry: FieldGeometry) -> FieldView:
        """Lines, arcs, spots and goals of ``geometry``."""
        c = geometry.config
        goals = tuple(
            (geometry.goal_x(g), c.goal.inner_width, c.goal.depth, geometry.goal_colour(g))
            for g in (0, 1)
        )
        return cls(
            name=c.name,
            length=c.length,
            width=c.width,
            line_width=c.line_width,
            border=c.border,
            segments=tuple(tuple(map(float, s.ravel())) for s in geometry.segments),
            arcs=tuple((a.cx, a.cy, a.radius, a.start, a.end) for a in geometry.arcs),
            marks=tuple(tuple(map(float, m)) for m in geometry.marks),
            goals=goals,
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict."""
        return {
            "name": self.name,
            "length": self.length,
            "width": self.width,
            "line_width": self.line_width,
            "border": self.border,
            "segments": [list(s) for s in self.segments],
            "arcs": [list(a) for a in self.arcs],
            "marks": [list(m) for m in self.marks],
            "goals": [list(g) for g in self.goals],
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> FieldView:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                name=d["name"],
                length=float(d["length"]),
                width=float(d["width"]),
                line_width=float(d["line_width"]),
                border=float(d["border"]),
                segments=tuple(tuple(s) for s in d["segments"]),
                arcs=tuple(tuple(a) for a in d["arcs"]),
                marks=tuple(tuple(m) for m in d["marks"]),
                goals=tuple(tuple(g) for g in d["goals"]),
            )
        except (KeyError, TypeError) as exc:
            raise FrameError(f"field dict: bad or missing key {exc}") from None


def robots_from_arrays(
    team: str,
    preset: str,
    kicker_angles_rcs: Sequence[float],
    truth: ArrayLike,
    belief: ArrayLike | None = None,
    roles: Sequence[str] = (),
    behaviours: Sequence[str] = (),
    targets: ArrayLike | None = None,
    radius: float = 0.25,
) -> tuple[RobotView, ...]:
    """Build one team's :class:`RobotView` s from stacked (n, 3) arrays (ids 1..n)."""
    tr = _vec(truth, (-1, 3), f"{team}.truth")
    n = tr.shape[0]
    be = None if belief is None else _vec(belief, (n, 3), f"{team}.belief")
    tg = None if targets is None else _vec(targets, (n, 3), f"{team}.targets")
    return tuple(
        RobotView(
            i + 1,
            team,
            preset,
            tuple(kicker_angles_rcs),
            tr[i],
            None if be is None else be[i],
            roles[i] if i < len(roles) else "",
            behaviours[i] if i < len(behaviours) else "",
            None if tg is None else tg[i],
            radius,
        )
        for i in range(n)
    )
