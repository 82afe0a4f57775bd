"""The MuJoCo world, built from presets: field with lines, goals, safety border, ball, robots.

Entities describe, nothing here holds a physics handle: :func:`build_mjcf` returns the model
text and the names the simulator looks up.

Robots are planar bodies (slide x, slide y, hinge z in the field frame) floating just above the
carpet: their wheels are not MuJoCo contacts but the traction model of ``traction.py``, which
applies forces on these three joints every physics step. Their bodies collide with each other,
the ball, the goals and the border.

Collision bits (contype = own bit, conaffinity = the bits it collides with):

| bit | what    | collides with            |
|-----|---------|--------------------------|
| 1   | carpet  | ball                     |
| 2   | ball    | carpet, robots, static   |
| 4   | robots  | ball, robots, static     |
| 8   | static  | ball, robots             |
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omnisoccer.core.config import FieldConfig, RobotConfig, SimConfig
from omnisoccer.core.field import FieldGeometry

_FLOOR, _BALL, _ROBOT, _STATIC = 1, 2, 4, 8
# Robot bodies float this high (m) so that no part of them touches the carpet.
ROBOT_CLEARANCE_M = 0.02
# magenta (home), cyan (away): the team markers of vision.colour.TEAM_MARKERS
TEAM_RGBA = ("0.9 0.1 0.8 1", "0 0.8 0.9 1")
GOAL_RGBA = {"yellow": "1 0.85 0 1", "blue": "0.1 0.3 1 1", "white": "1 1 1 1"}


@dataclass(frozen=True)
class WorldNames:
    """Names of the MJCF elements the simulator addresses: ``robots[i]`` is robot i's body."""

    robots: tuple[str, ...]
    ball: str = "ball"


def _geom(
    name: str, typ: str, size: str, pos: str, rgba: str, contype: int, conaff: int, **kw: str
) -> str:
    extra = "".join(f' {k}="{v}"' for k, v in kw.items())
    return (
        f'<geom name="{name}" type="{typ}" size="{size}" pos="{pos}" rgba="{rgba}" '
        f'contype="{contype}" conaffinity="{conaff}"{extra}/>'
    )


def _lines_xml(geom: FieldGeometry) -> list[str]:
    lw = geom.config.line_width
    out = []
    for k, ((x0, y0), (x1, y1)) in enumerate(geom.segments):
        length = float(np.hypot(x1 - x0, y1 - y0))
        yaw = float(np.degrees(np.arctan2(y1 - y0, x1 - x0)))
        out.append(
            _geom(
                f"line{k}",
                "box",
                f"{length / 2 + lw / 2:.4f} {lw / 2:.4f} 0.0005",
                f"{(x0 + x1) / 2:.4f} {(y0 + y1) / 2:.4f} 0.0005",
                "1 1 1 1",
                0,
                0,
                euler=f"0 0 {yaw:.3f}",
                group="1",
            )
        )
    for k, arc in enumerate(geom.arcs):
        n = max(8, int(24 * (arc.end - arc.start) / np.pi))
        ang = np.linspace(arc.start, arc.end, n + 1)
        for j in range(n):
            a0, a1 = ang[j], ang[j + 1]
            p0 = np.array([arc.cx + arc.radius * np.cos(a0), arc.cy + arc.radius * np.sin(a0)])
            p1 = np.array([arc.cx + arc.radius * np.cos(a1), arc.cy + arc.radius * np.sin(a1)])
            mid, d = (p0 + p1) / 2, p1 - p0
            out.append(
                _geom(
                    f"arc{k}_{j}",
                    "box",
                    f"{np.hypot(*d) / 2:.4f} {lw / 2:.4f} 0.0005",
                    f"{mid[0]:.4f} {mid[1]:.4f} 0.0005",
                    "1 1 1 1",
                    0,
                    0,
                    euler=f"0 0 {np.degrees(np.arctan2(d[1], d[0])):.3f}",
                    group="1",
                )
            )
    return out


def _goal_xml(geom: FieldGeometry, goal: int) -> list[str]:
    g = geom.config.goal
    sign = -1.0 if goal == 0 else 1.0
    gx = geom.goal_x(goal)
    rgba = GOAL_RGBA.get(geom.goal_colour(goal), "1 1 1 1")
    pw, half_in = g.post_width, g.inner_width / 2
    t = 0.02  # net panel thickness (m)
    back_x = gx + sign * (g.depth + t / 2)
    mid_x = gx + sign * g.depth / 2
    s = _STATIC, _BALL | _ROBOT
    # The net swallows the ball: a soft, over-damped contact that wins over the ball's own.
    net = {"priority": "1", "solref": "0.03 3"}
    out = []
    for k, y in enumerate((-half_in - pw / 2, half_in + pw / 2)):
        out.append(
            _geom(
                f"goal{goal}_post{k}",
                "box",
                f"{pw / 2} {pw / 2} {g.height / 2}",
                f"{gx + sign * pw / 2} {y} {g.height / 2}",
                rgba,
                *s,
            )
        )
        out.append(
            _geom(
                f"goal{goal}_side{k}",
                "box",
                f"{g.depth / 2} {t / 2} {g.height / 2}",
                f"{mid_x} {y} {g.height / 2}",
                rgba,
                *s,
                **net,
            )
        )
    out.append(
        _geom(
            f"goal{goal}_bar",
            "box",
            f"{pw / 2} {half_in + pw} {pw / 2}",
            f"{gx + sign * pw / 2} 0 {g.height - pw / 2}",
            rgba,
            *s,
        )
    )
    out.append(
        _geom(
            f"goal{goal}_back",
            "box",
            f"{t / 2} {half_in + pw} {g.height / 2}",
            f"{back_x} 0 {g.height / 2}",
            rgba,
            *s,
            **net,
        )
    )
    return out


def _border_xml(geom: FieldGeometry) -> list[str]:
    hx = geom.half_length + geom.config.border
    hy = geom.half_width + geom.config.border
    h, t = 0.5, 0.1
    s = _STATIC, _BALL | _ROBOT
    rgba = "0.3 0.3 0.3 1"
    return [
        _geom("border_n", "box", f"{hx + t} {t / 2} {h / 2}", f"0 {hy + t / 2} {h / 2}", rgba, *s),
        _geom("border_s", "box", f"{hx + t} {t / 2} {h / 2}", f"0 {-hy - t / 2} {h / 2}", rgba, *s),
        _geom("border_e", "box", f"{t / 2} {hy} {h / 2}", f"{hx + t / 2} 0 {h / 2}", rgba, *s),
        _geom("border_w", "box", f"{t / 2} {hy} {h / 2}", f"{-hx - t / 2} 0 {h / 2}", rgba, *s),
    ]


def _robot_xml(i: int, robot: RobotConfig, team: int) -> str:
    r, h = robot.radius, robot.height
    z = ROBOT_CLEARANCE_M + h / 2
    marker = TEAM_RGBA[team]
    kick = "".join(
        _geom(
            f"r{i}_kicker{j}",
            "box",
            "0.02 0.06 0.03",
            f"{(r - 0.015) * np.cos(np.radians(a)):.4f} {(r - 0.015) * np.sin(np.radians(a)):.4f} "
            f"{-h / 2 + 0.08:.3f}",
            "0.8 0.8 0.8 1",
            0,
            0,
            euler=f"0 0 {a}",
            group="2",
        )
        for j, a in enumerate(robot.kickers.angles_deg)
    )
    return (
        f'<body name="robot{i}" pos="0 0 {z:.4f}">'
        f'<joint name="r{i}_x" type="slide" axis="1 0 0"/>'
        f'<joint name="r{i}_y" type="slide" axis="0 1 0"/>'
        f'<joint name="r{i}_yaw" type="hinge" axis="0 0 1" ref="0"/>'
        f'<inertial pos="0 0 0" mass="{robot.mass}" '
        f'diaginertia="{robot.inertia} {robot.inertia} {robot.inertia}"/>'
        + _geom(
            f"r{i}_body",
            "cylinder",
            f"{r} {h / 2}",
            "0 0 0",
            "0.05 0.05 0.05 1",
            _ROBOT,
            _BALL | _ROBOT | _STATIC,
            mass="0",
        )
        + _geom(
            f"r{i}_marker",
            "cylinder",
            f"{r * 0.6} 0.01",
            f"0 0 {h / 2 + 0.01}",
            marker,
            0,
            0,
            mass="0",
            group="2",
        )
        + kick
        + "</body>"
    )


def build_mjcf(
    field: FieldConfig,
    robots: list[RobotConfig],
    teams: list[int],
    sim: SimConfig,
) -> tuple[str, WorldNames]:
    """The MJCF text of a match world.

    Args:
        field: field preset.
        robots: one preset per robot.
        teams: team (0 home, 1 away) per robot.
        sim: rates and ball model.

    Robot i's joints ``r{i}_x, r{i}_y, r{i}_yaw`` hold its field pose directly.

    Returns:
        The XML text and the element names.
    """
    geom = FieldGeometry(field)
    hx = geom.half_length + field.border
    hy = geom.half_width + field.border
    ball_r = field.ball.diameter / 2
    # A hollow ball: I = 2/3 m r^2.
    ball_i = 2.0 / 3.0 * field.ball.mass * ball_r**2
    restitution_damping = max(0.05, 1.0 - sim.ball_restitution)
    parts = [
        '<mujoco model="omnisoccer">',
        f'<option timestep="{1.0 / sim.physics_hz:.8f}" gravity="0 0 -9.81" integrator="Euler" '
        'cone="elliptic" iterations="8" ls_iterations="6" tolerance="1e-6">'
        '<flag energy="disable" warmstart="enable"/></option>',
        '<size memory="4M"/>',
        '<visual><global offwidth="640" offheight="480"/></visual>',
        "<worldbody>",
        _geom(
            "carpet",
            "plane",
            f"{hx} {hy} 0.1",
            "0 0 0",
            "0.1 0.5 0.1 1",
            _FLOOR,
            _BALL,
            friction=f"0.8 0.005 {sim.ball_rolling_friction}",
        ),
        *_lines_xml(geom),
        *_goal_xml(geom, 0),
        *_goal_xml(geom, 1),
        *_border_xml(geom),
        f'<body name="ball" pos="0 0 {ball_r:.4f}"><freejoint name="ball_free"/>'
        f'<inertial pos="0 0 0" mass="{field.ball.mass}" diaginertia="{ball_i} {ball_i} {ball_i}"/>'
        + _geom(
            "ball_geom",
            "sphere",
            f"{ball_r}",
            "0 0 0",
            "1 0.5 0 1",
            _BALL,
            _FLOOR | _ROBOT | _STATIC,
            condim="6",
            mass="0",
            friction=f"0.8 0.005 {sim.ball_rolling_friction}",
            solref=f"0.005 {restitution_damping:.3f}",
        )
        + "</body>",
        *(_robot_xml(i, r, t) for i, (r, t) in enumerate(zip(robots, teams, strict=True))),
        "</worldbody>",
        "</mujoco>",
    ]
    return "\n".join(parts), WorldNames(robots=tuple(f"robot{i}" for i in range(len(robots))))
