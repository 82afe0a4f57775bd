"""Monitor frames as Foxglove messages (foxglove-sdk's typed messages), and the channels that
carry them to a log or to the live server.

Frames: Foxglove's 3D panel uses a right-handed z-up world; our world frame (home FCS) is
x, y on the ground and z up, so poses map directly: ``frame_id = "field"``, heading theta
becomes the quaternion (0, 0, sin(theta/2), cos(theta/2)). Times are nanoseconds.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import foxglove
import numpy as np
from foxglove import channels as fc
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CompressedImage,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    RawImage,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from omnisoccer.core.geometry import wrap_pi
from omnisoccer.logs.schemas import SCHEMAS
from omnisoccer.monitor.frames import FieldView, MonitorFrame, RobotView

WORLD = "field"
ROBOT_HEIGHT_M = 0.6
ROBOTS_RESEND_NS = 1_000_000_000  # re-send the robot models at least every second
TEAM_RGBA = {"home": (0.31, 0.64, 1.0, 1.0), "away": (1.0, 0.42, 0.37, 1.0)}
GOAL_RGBA = {
    "yellow": (0.95, 0.9, 0.1, 1),
    "blue": (0.1, 0.2, 0.95, 1),
    "white": (0.95,) * 3 + (1,),
}
WHITE, BELIEF, BALL = (1.0, 1.0, 1.0, 1.0), (1.0, 0.88, 0.3, 1.0), (1.0, 0.55, 0.0, 1.0)


class LogClock:
    """Log time (ns) of simulation times (s): when a match restarts (simulated time goes
    back) or repeats a time, later frames are shifted so log time keeps rising."""

    def __init__(self) -> None:
        self.last_ns, self.offset_ns = -1, 0

    def __call__(self, t: float) -> int:
        t_ns = round(t * 1e9) + self.offset_ns
        if t_ns <= self.last_ns:
            self.offset_ns += self.last_ns + 1 - t_ns
            t_ns = self.last_ns + 1
        self.last_ns = t_ns
        return t_ns


def stamp(t_ns: int) -> Timestamp:
    """Foxglove ``Timestamp`` from integer nanoseconds (>= 0)."""
    return Timestamp(int(t_ns // 1_000_000_000), int(t_ns % 1_000_000_000))


def quat_z(theta: float) -> Quaternion:
    """Quaternion of a rotation by ``theta`` (rad) about +z."""
    return Quaternion(z=math.sin(theta / 2), w=math.cos(theta / 2))


def _pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=float(x), y=float(y), z=float(z)), orientation=quat_z(theta))


def _color(rgba: tuple[float, ...], alpha: float | None = None) -> Color:
    r, g, b, a = rgba
    return Color(r=r, g=g, b=b, a=a if alpha is None else alpha)


def _cube(pose: Pose, size: tuple[float, float, float], rgba, alpha=None) -> CubePrimitive:
    x, y, z = size
    return CubePrimitive(pose=pose, size=Vector3(x=x, y=y, z=z), color=_color(rgba, alpha))


def _disc(pose: Pose, d: float, h: float, rgba, alpha=None) -> CylinderPrimitive:
    size, col = Vector3(x=d, y=d, z=h), _color(rgba, alpha)
    return CylinderPrimitive(pose=pose, size=size, bottom_scale=1, top_scale=1, color=col)


def _ball(pose: Pose, d: float, rgba, alpha=None) -> SpherePrimitive:
    return SpherePrimitive(pose=pose, size=Vector3(x=d, y=d, z=d), color=_color(rgba, alpha))


def _arrow(pose: Pose, length: float, shaft: float, head: float, rgba) -> ArrowPrimitive:
    return ArrowPrimitive(
        pose=pose, shaft_length=length, shaft_diameter=shaft, head_length=head,
        head_diameter=head, color=_color(rgba),
    )  # fmt: skip


def _text(text: str, z: float, size: float) -> TextPrimitive:
    pose, col = _pose(0.0, 0.0, z), _color(WHITE)
    return TextPrimitive(
        pose=pose, billboard=True, font_size=size, scale_invariant=True, color=col, text=text
    )


def _entity(t_ns: int, eid: str, frame_id: str = WORLD, **prims: Any) -> SceneEntity:
    return SceneEntity(timestamp=stamp(t_ns), frame_id=frame_id, id=eid, **prims)


def field_scene(field: FieldView, t_ns: int = 0) -> SceneUpdate:
    """``foxglove.SceneUpdate`` drawing the field's lines (LINE_LIST), arcs, grass and goals."""
    pts: list[Point3] = []
    for x0, y0, x1, y1 in field.segments:
        pts += [Point3(x=x0, y=y0), Point3(x=x1, y=y1)]
    for cx, cy, r, a0, a1 in field.arcs:
        ang = np.linspace(a0, a1, max(8, int(abs(a1 - a0) * r / 0.1) + 1))
        xy = np.column_stack([cx + r * np.cos(ang), cy + r * np.sin(ang)]).tolist()
        for (xa, ya), (xb, yb) in itertools.pairwise(xy):
            pts += [Point3(x=xa, y=ya), Point3(x=xb, y=yb)]
    line_list, white = LinePrimitiveLineType.LineList, _color(WHITE)
    lines = LinePrimitive(
        type=line_list, pose=_pose(0, 0), thickness=field.line_width, points=pts, color=white
    )
    grass = (field.length + 2 * field.border, field.width + 2 * field.border, 0.01)
    cubes = [_cube(_pose(0, 0, -0.01), grass, (0.12, 0.42, 0.17, 1.0))]
    for gx, w, depth, colour in field.goals:
        pose = _pose(gx + math.copysign(depth / 2, gx), 0.0, 0.45)
        cubes.append(_cube(pose, (depth, w, 0.9), GOAL_RGBA.get(colour, (0.8,) * 3 + (1,)), 0.8))
    return SceneUpdate(entities=[_entity(t_ns, "field", lines=[lines], cubes=cubes)])


def robot_frame_id(r: RobotView) -> str:
    """Foxglove frame of a robot (its RCS): ``home_1`` ..."""
    return f"{r.team}_{r.robot_id}"


def robot_label(r: RobotView) -> str:
    """Text shown over a robot: team, number, role / behaviour."""
    role = (f" {r.role}" if r.role else "") + (f" / {r.behaviour}" if r.behaviour else "")
    return f"{r.team} {r.robot_id}{role}"


def _robot_entity(r: RobotView, t_ns: int) -> SceneEntity:
    """A robot drawn in its own frame (``<team>_<id>``, moved by /tf), frame-locked."""
    kick = [
        _cube(_pose(r.radius * math.cos(k), r.radius * math.sin(k), 0.08, k), (0.04, 0.14, 0.12),
              (0.1, 0.1, 0.1, 1.0))
        for k in r.kicker_angles_rcs
    ]  # fmt: skip
    return _entity(
        t_ns,
        f"robot/{r.team}/{r.robot_id}",
        robot_frame_id(r),
        frame_locked=True,
        cylinders=[_disc(_pose(0, 0, ROBOT_HEIGHT_M / 2), 2 * r.radius, ROBOT_HEIGHT_M,
                         TEAM_RGBA[r.team])],
        arrows=[_arrow(_pose(0, 0, ROBOT_HEIGHT_M + 0.02), r.radius, 0.03, 0.08, WHITE)],
        cubes=kick,
        texts=[_text(robot_label(r), ROBOT_HEIGHT_M + 0.3, 14.0)],
    )  # fmt: skip


def robots_scene(frame: MonitorFrame, t_ns: int) -> SceneUpdate:
    """``foxglove.SceneUpdate`` with every robot's body, heading arrow, kicker heads and label,
    each in its own frame (so /tf moves them)."""
    return SceneUpdate(entities=[_robot_entity(r, t_ns) for r in frame.robots])


def frame_scene(frame: MonitorFrame, t_ns: int) -> SceneUpdate:
    """``foxglove.SceneUpdate`` of what moves in the world frame: each robot's belief (a
    translucent disc with a heading arrow, beside the truth drawn via /tf), the ball, the fused
    ball and opponents, and a score/clock text."""
    discs, arrows = [], []
    for r in frame.robots:
        if r.pose_belief is not None:
            bx, by, bth = (float(v) for v in r.pose_belief)
            discs.append(_disc(_pose(bx, by, 0.02, bth), 2 * r.radius, 0.04, BELIEF, 0.5))
            arrows.append(_arrow(_pose(bx, by, 0.05, bth), r.radius, 0.02, 0.06, BELIEF))
    balls = [_ball(_pose(*(float(v) for v in frame.ball_truth)), 0.22, BALL)]
    if frame.ball_fused is not None:
        fx, fy = (float(v) for v in frame.ball_fused)
        alpha = 0.3 + 0.5 * frame.ball_confidence
        balls.append(_ball(_pose(fx, fy, 0.11), 0.3, (1.0, 0.8, 0.4, 1.0), alpha))
    opp = [
        _cube(_pose(float(x), float(y), 0.05), (0.2, 0.2, 0.1), (1.0, 0.2, 0.2, 1.0), 0.6)
        for x, y in frame.opponents_fused
    ]
    text = (
        f"{frame.score[0]}:{frame.score[1]}  half {frame.half}  "
        f"{int(frame.clock // 60)}:{int(frame.clock % 60):02d}  {frame.referee}"
    )
    return SceneUpdate(
        entities=[
            _entity(t_ns, "beliefs", cylinders=discs, arrows=arrows),
            _entity(t_ns, "ball", spheres=balls),
            _entity(t_ns, "opponents_fused", cubes=opp),
            _entity(t_ns, "scoreboard", texts=[_text(text, 2.0, 18.0)]),
        ]
    )


def frame_transforms(frame: MonitorFrame, t_ns: int) -> FrameTransforms:
    """``foxglove.FrameTransforms``: ``field`` -> ``<team>_<id>`` (truth) for every robot."""
    ts, tfs = stamp(t_ns), []
    for r in frame.robots:
        x, y, theta = (float(v) for v in r.pose_truth)
        tfs.append(
            FrameTransform(
                timestamp=ts, parent_frame_id=WORLD, child_frame_id=robot_frame_id(r),
                translation=Vector3(x=x, y=y), rotation=quat_z(theta),
            )
        )  # fmt: skip
    return FrameTransforms(transforms=tfs)


def frame_errors(frame: MonitorFrame, t_ns: int) -> dict[str, Any]:
    """``omnisoccer.Errors``: each robot's belief error (m, rad), their mean and max, and the
    fused ball's error (m); None where there is no belief."""
    out: dict[str, Any] = {"timestamp": {"sec": t_ns // 10**9, "nsec": t_ns % 10**9}}
    out["t"] = float(frame.t)
    have = [r for r in frame.robots if r.pose_belief is not None]
    for r in frame.robots:
        if r.pose_belief is None:
            key = robot_frame_id(r)
            out[f"{key}_pose_error_m"] = out[f"{key}_heading_error_rad"] = None
    if have:
        truth = np.array([r.pose_truth for r in have])
        belief = np.array([r.pose_belief for r in have])
        pos = np.hypot(belief[:, 0] - truth[:, 0], belief[:, 1] - truth[:, 1])
        head = np.abs(wrap_pi(belief[:, 2] - truth[:, 2]))
        for r, e, h in zip(
            have, np.round(pos, 5).tolist(), np.round(head, 5).tolist(), strict=True
        ):
            key = robot_frame_id(r)
            out[f"{key}_pose_error_m"] = e
            out[f"{key}_heading_error_rad"] = h
        out["mean_pose_error_m"] = round(float(pos.mean()), 5)
        out["max_pose_error_m"] = round(float(pos.max()), 5)
    else:
        out["mean_pose_error_m"] = out["max_pose_error_m"] = None
    out["ball_error_m"] = (
        None
        if frame.ball_fused is None
        else round(float(np.hypot(*(frame.ball_fused - frame.ball_truth[:2]))), 5)
    )
    return out


def camera_image(frame: MonitorFrame, t_ns: int) -> CompressedImage | None:
    """``foxglove.CompressedImage`` of the frame's camera image (JPEG or PNG), or None."""
    cam = frame.camera
    if cam is None:
        return None
    fmt = "jpeg" if cam.mime == "image/jpeg" else "png"
    return CompressedImage(
        timestamp=stamp(t_ns), frame_id=f"{cam.team}_{cam.robot_id}", data=cam.image, format=fmt
    )


def raw_image(image: np.ndarray, t_ns: int, frame_id: str) -> RawImage:
    """``foxglove.RawImage`` (``rgb8``) of an (H, W, 3) uint8 RGB image, e.g. a robot's
    ``hal.CameraFrame.image``."""
    h, w = image.shape[:2]
    data = np.ascontiguousarray(image, dtype=np.uint8).tobytes()
    return RawImage(
        timestamp=stamp(t_ns), frame_id=frame_id, width=w, height=h, encoding="rgb8",
        step=3 * w, data=data,
    )  # fmt: skip


class SceneChannels:
    """The Foxglove channels of a match in one foxglove-sdk ``Context``: ``/field``,
    ``/robots``, ``/scene``, ``/tf``, ``/errors``; a log or a live server is the sink.

    Args:
        context: the ``foxglove.Context`` the channels log to.
        field: the static field (``/field``).
        field_every_ns: re-send ``/field`` this often (log time, ns); None: once. A live
            server needs it again for a viewer that connects later; a log does not.
    """

    def __init__(
        self, context: foxglove.Context, field: FieldView, field_every_ns: int | None = None
    ) -> None:
        self.field = field
        self._field_every = field_every_ns
        self._field_ns: int | None = None
        self._robots_key: tuple | None = None
        self._robots_ns = 0
        self.scene_field = fc.SceneUpdateChannel("/field", context=context)
        self.robots = fc.SceneUpdateChannel("/robots", context=context)
        self.scene = fc.SceneUpdateChannel("/scene", context=context)
        self.tf = fc.FrameTransformsChannel("/tf", context=context)
        self.errors = foxglove.Channel(
            "/errors", schema=SCHEMAS["omnisoccer.Errors"], context=context
        )
        self._all = (self.scene_field, self.robots, self.scene, self.tf, self.errors)

    def log(self, frame: MonitorFrame, t_ns: int) -> None:
        """Log ``frame``'s Foxglove messages at log time ``t_ns``."""
        if self._field_ns is None or (
            self._field_every is not None and t_ns - self._field_ns >= self._field_every
        ):
            self.scene_field.log(field_scene(self.field, t_ns), log_time=t_ns)
            self._field_ns = t_ns
        key = tuple(
            (r.team, r.robot_id, r.preset, r.role, r.behaviour, r.radius, r.kicker_angles_rcs)
            for r in frame.robots
        )
        if key != self._robots_key or t_ns - self._robots_ns >= ROBOTS_RESEND_NS:
            self.robots.log(robots_scene(frame, t_ns), log_time=t_ns)
            self._robots_key, self._robots_ns = key, t_ns
        self.scene.log(frame_scene(frame, t_ns), log_time=t_ns)
        self.tf.log(frame_transforms(frame, t_ns), log_time=t_ns)
        self.errors.log(frame_errors(frame, t_ns), log_time=t_ns)  # the SDK writes its JSON

    def close(self) -> None:
        """Close the channels (a live server unadvertises them)."""
        for ch in self._all:
            ch.close()
