"""Monitor frames as Foxglove messages (plain dicts in Foxglove's JSON form).

Frames: Foxglove's 3D panel uses a right-handed z-up world; our world frame (home FCS) is
x, y on the ground and z up, so poses map directly: ``frame_id = "field"``, heading theta
becomes the quaternion (0, 0, sin(theta/2), cos(theta/2)). Times are nanoseconds.
"""

from __future__ import annotations

import base64
import math
from typing import Any

import numpy as np

from omnisoccer.core.geometry import wrap_pi
from omnisoccer.monitor.frames import FieldView, MonitorFrame, RobotView

WORLD = "field"
ROBOT_HEIGHT_M = 0.6
TEAM_RGBA = {"home": (0.31, 0.64, 1.0, 1.0), "away": (1.0, 0.42, 0.37, 1.0)}
GOAL_RGBA = {
    "yellow": (0.95, 0.9, 0.1, 1.0),
    "blue": (0.1, 0.2, 0.95, 1.0),
    "white": (0.95, 0.95, 0.95, 1.0),
}


def time_msg(t_ns: int) -> dict[str, int]:
    """Foxglove ``time`` from integer nanoseconds."""
    return {"sec": int(t_ns // 1_000_000_000), "nsec": int(t_ns % 1_000_000_000)}


def quat_z(theta: float) -> dict[str, float]:
    """Quaternion of a rotation by ``theta`` (rad) about +z."""
    return {
        "x": 0.0,
        "y": 0.0,
        "z": round(math.sin(theta / 2), 5),
        "w": round(math.cos(theta / 2), 5),
    }


def _pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> dict[str, Any]:
    return {
        "position": {"x": round(x, 4), "y": round(y, 4), "z": round(z, 4)},
        "orientation": quat_z(theta),
    }


def _color(rgba: tuple[float, float, float, float], alpha: float | None = None) -> dict:
    r, g, b, a = rgba
    return {"r": r, "g": g, "b": b, "a": a if alpha is None else alpha}


def _entity(t_ns: int, eid: str, **prims: list[dict[str, Any]]) -> dict[str, Any]:
    ent: dict[str, Any] = {
        "timestamp": time_msg(t_ns),
        "frame_id": WORLD,
        "id": eid,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
    }
    for kind in (
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ):
        ent[kind] = prims.get(kind, [])
    return ent


def field_scene(field: FieldView, t_ns: int = 0) -> dict[str, Any]:
    """``foxglove.SceneUpdate`` drawing the field's lines (LINE_LIST), arcs and goals."""
    pts: list[dict[str, float]] = []
    for x0, y0, x1, y1 in field.segments:
        pts += [{"x": x0, "y": y0, "z": 0.0}, {"x": x1, "y": y1, "z": 0.0}]
    for cx, cy, r, a0, a1 in field.arcs:
        ang = np.linspace(a0, a1, max(8, int(abs(a1 - a0) * r / 0.1) + 1))
        xs, ys = cx + r * np.cos(ang), cy + r * np.sin(ang)
        for i in range(len(ang) - 1):
            pts += [
                {"x": float(xs[i]), "y": float(ys[i]), "z": 0.0},
                {"x": float(xs[i + 1]), "y": float(ys[i + 1]), "z": 0.0},
            ]
    white = _color((1.0, 1.0, 1.0, 1.0))
    lines = [
        {
            "type": 2,
            "pose": _pose(0, 0),
            "thickness": field.line_width,
            "scale_invariant": False,
            "points": pts,
            "color": white,
            "colors": [],
            "indices": [],
        }
    ]
    grass = {
        "pose": _pose(0, 0, -0.01),
        "size": {
            "x": field.length + 2 * field.border,
            "y": field.width + 2 * field.border,
            "z": 0.01,
        },
        "color": _color((0.12, 0.42, 0.17, 1.0)),
    }
    goals = [
        {
            "pose": _pose(gx + math.copysign(depth / 2, gx), 0.0, 0.45),
            "size": {"x": depth, "y": w, "z": 0.9},
            "color": _color(GOAL_RGBA.get(colour, (0.8, 0.8, 0.8, 1.0)), 0.8),
        }
        for gx, w, depth, colour in field.goals
    ]
    return {
        "deletions": [],
        "entities": [_entity(t_ns, "field", lines=lines, cubes=[grass, *goals])],
    }


def _robot_entity(r: RobotView, t_ns: int) -> dict[str, Any]:
    """A robot drawn in its own frame (``<team>_<id>``, moved by /tf), frame-locked."""
    col = TEAM_RGBA[r.team]
    d = 2 * r.radius
    cyl = [
        {
            "pose": _pose(0.0, 0.0, ROBOT_HEIGHT_M / 2),
            "size": {"x": d, "y": d, "z": ROBOT_HEIGHT_M},
            "bottom_scale": 1.0,
            "top_scale": 1.0,
            "color": _color(col),
        }
    ]
    arrows = [
        {
            "pose": _pose(0.0, 0.0, ROBOT_HEIGHT_M + 0.02),
            "shaft_length": r.radius,
            "shaft_diameter": 0.03,
            "head_length": 0.08,
            "head_diameter": 0.08,
            "color": _color((1.0, 1.0, 1.0, 1.0)),
        }
    ]
    kick = [
        {
            "pose": _pose(r.radius * math.cos(k), r.radius * math.sin(k), 0.08, k),
            "size": {"x": 0.04, "y": 0.14, "z": 0.12},
            "color": _color((0.1, 0.1, 0.1, 1.0)),
        }
        for k in r.kicker_angles_rcs
    ]
    texts = [
        {
            "pose": _pose(0.0, 0.0, ROBOT_HEIGHT_M + 0.3),
            "billboard": True,
            "font_size": 14.0,
            "scale_invariant": True,
            "color": _color((1.0, 1.0, 1.0, 1.0)),
            "text": robot_label(r),
        }
    ]
    ent = _entity(
        t_ns, f"robot/{r.team}/{r.robot_id}", cylinders=cyl, arrows=arrows, cubes=kick, texts=texts
    )
    ent["frame_id"] = robot_frame_id(r)
    ent["frame_locked"] = True
    return ent


def robot_frame_id(r: RobotView) -> str:
    """Foxglove frame of a robot (its RCS): ``home_1`` ..."""
    return f"{r.team}_{r.robot_id}"


def robot_label(r: RobotView) -> str:
    """Text shown over a robot: team, number, role / behaviour."""
    return (
        f"{r.team} {r.robot_id}"
        + (f" {r.role}" if r.role else "")
        + (f" / {r.behaviour}" if r.behaviour else "")
    )


def robots_scene(frame: MonitorFrame, t_ns: int) -> dict[str, Any]:
    """``foxglove.SceneUpdate`` with every robot's body, heading arrow, kicker heads and label,
    each in its own frame (so /tf moves them). Re-sent whenever a label changes (and now and
    then), so the last message before any time holds the whole team."""
    return {"deletions": [], "entities": [_robot_entity(r, t_ns) for r in frame.robots]}


def frame_scene(frame: MonitorFrame, t_ns: int) -> dict[str, Any]:
    """``foxglove.SceneUpdate`` of what moves in the world frame: each robot's belief (a
    translucent disc with a heading arrow, beside the truth drawn via /tf), the ball, the fused
    ball and opponents, and a score/clock text."""
    discs, arrows = [], []
    for r in frame.robots:
        if r.pose_belief is None:
            continue
        bx, by, bth = (float(v) for v in r.pose_belief)
        d = 2 * r.radius
        discs.append(
            {
                "pose": _pose(bx, by, 0.02, bth),
                "size": {"x": d, "y": d, "z": 0.04},
                "bottom_scale": 1.0,
                "top_scale": 1.0,
                "color": _color((1.0, 0.88, 0.3, 1.0), 0.5),
            }
        )
        arrows.append(
            {
                "pose": _pose(bx, by, 0.05, bth),
                "shaft_length": r.radius,
                "shaft_diameter": 0.02,
                "head_length": 0.06,
                "head_diameter": 0.06,
                "color": _color((1.0, 0.88, 0.3, 1.0)),
            }
        )
    ents = [_entity(t_ns, "beliefs", cylinders=discs, arrows=arrows)]
    bx, by, bz = (float(v) for v in frame.ball_truth)
    balls = [
        {
            "pose": _pose(bx, by, bz),
            "size": {"x": 0.22, "y": 0.22, "z": 0.22},
            "color": _color((1.0, 0.55, 0.0, 1.0)),
        }
    ]
    if frame.ball_fused is not None:
        fx, fy = (float(v) for v in frame.ball_fused)
        balls.append(
            {
                "pose": _pose(fx, fy, 0.11),
                "size": {"x": 0.3, "y": 0.3, "z": 0.3},
                "color": _color((1.0, 0.8, 0.4, 1.0), 0.3 + 0.5 * frame.ball_confidence),
            }
        )
    ents.append(_entity(t_ns, "ball", spheres=balls))
    opp = [
        {
            "pose": _pose(float(x), float(y), 0.05),
            "size": {"x": 0.2, "y": 0.2, "z": 0.1},
            "color": _color((1.0, 0.2, 0.2, 1.0), 0.6),
        }
        for x, y in frame.opponents_fused
    ]
    ents.append(_entity(t_ns, "opponents_fused", cubes=opp))
    text = (
        f"{frame.score[0]}:{frame.score[1]}  half {frame.half}  "
        f"{int(frame.clock // 60)}:{int(frame.clock % 60):02d}  {frame.referee}"
    )
    ents.append(
        _entity(
            t_ns,
            "scoreboard",
            texts=[
                {
                    "pose": _pose(0.0, 0.0, 2.0),
                    "billboard": True,
                    "font_size": 18.0,
                    "scale_invariant": True,
                    "color": _color((1.0, 1.0, 1.0, 1.0)),
                    "text": text,
                }
            ],
        )
    )
    return {"deletions": [], "entities": ents}


def frame_transforms(frame: MonitorFrame, t_ns: int) -> list[dict[str, Any]]:
    """One ``foxglove.FrameTransform`` per robot: ``field`` -> ``<team>_<id>`` (truth)."""
    return [
        {
            "timestamp": time_msg(t_ns),
            "parent_frame_id": WORLD,
            "child_frame_id": robot_frame_id(r),
            "translation": {
                "x": round(float(r.pose_truth[0]), 4),
                "y": round(float(r.pose_truth[1]), 4),
                "z": 0.0,
            },
            "rotation": quat_z(float(r.pose_truth[2])),
        }
        for r in frame.robots
    ]


def frame_errors(frame: MonitorFrame, t_ns: int) -> dict[str, Any]:
    """``omnisoccer.Errors``: each robot's belief error (m, rad), their mean and max, and the
    fused ball's error (m); None where there is no belief."""
    out: dict[str, Any] = {"timestamp": time_msg(t_ns), "t": float(frame.t)}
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


def camera_image(frame: MonitorFrame, t_ns: int) -> dict[str, Any] | None:
    """``foxglove.CompressedImage`` of the frame's camera image, or None."""
    cam = frame.camera
    if cam is None:
        return None
    return {
        "timestamp": time_msg(t_ns),
        "frame_id": f"{cam.team}_{cam.robot_id}",
        "data": base64.b64encode(cam.image).decode("ascii"),
        "format": "jpeg" if cam.mime == "image/jpeg" else "png",
    }
