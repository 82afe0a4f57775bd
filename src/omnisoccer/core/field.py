"""Field geometry derived from a :class:`FieldConfig`: lines, arcs, goals, and distances to them.

One source of truth for everything that needs the field's shape: the simulator builds its line
geoms from it, the synthetic camera paints lines with it and self-localization builds its
distance map from it.

Frame: FCS (metres). Goal 0 stands at x = -length/2 (colour ``goal.colours[0]``), goal 1 at
x = +length/2. Line coordinates are those of the line's centre; a line is ``line_width`` wide.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import FieldConfig


@dataclass(frozen=True)
class Arc:
    """A circular line: centre (m, FCS), radius (m), from ``start`` to ``end`` (rad, CCW)."""

    cx: float
    cy: float
    radius: float
    start: float
    end: float


@dataclass(frozen=True)
class FieldGeometry:
    """The lines, arcs and goals of a field.

    Attributes:
        config: the field's configuration.
        segments: (n, 2, 2) straight line centres, ``segments[i] = [[x0, y0], [x1, y1]]`` (m).
        arcs: circular lines (centre circle, corner arcs).
        marks: (k, 2) centre and penalty marks (m).
    """

    config: FieldConfig
    segments: NDArray[np.float64] = field(init=False, repr=False)
    arcs: tuple[Arc, ...] = field(init=False, repr=False)
    marks: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = self.config
        hx, hy = c.length / 2, c.width / 2
        segs = [
            [[-hx, -hy], [hx, -hy]],
            [[-hx, hy], [hx, hy]],
            [[-hx, -hy], [-hx, hy]],
            [[hx, -hy], [hx, hy]],
            [[0.0, -hy], [0.0, hy]],
        ]
        for sign in (-1.0, 1.0):
            gx = sign * hx
            for area in (c.goal_area, c.penalty_area):
                ix = gx - sign * area.depth
                w = area.width / 2
                segs += [[[gx, -w], [ix, -w]], [[gx, w], [ix, w]], [[ix, -w], [ix, w]]]
        r = c.corner_arc_radius
        arcs = [Arc(0.0, 0.0, c.centre_circle_radius, -np.pi, np.pi)]
        if r > 0:
            arcs += [
                Arc(-hx, -hy, r, 0.0, np.pi / 2),
                Arc(hx, -hy, r, np.pi / 2, np.pi),
                Arc(hx, hy, r, -np.pi, -np.pi / 2),
                Arc(-hx, hy, r, -np.pi / 2, 0.0),
            ]
        marks = [
            [0.0, 0.0],
            [-hx + c.penalty_mark_distance, 0.0],
            [hx - c.penalty_mark_distance, 0.0],
        ]
        object.__setattr__(self, "segments", np.array(segs, dtype=float))
        object.__setattr__(self, "arcs", tuple(arcs))
        object.__setattr__(self, "marks", np.array(marks, dtype=float))

    # ------------------------------------------------------------ goals
    def goal_x(self, goal: int) -> float:
        """x (m) of goal ``goal``'s line: 0 is the -x goal, 1 the +x goal."""
        return (-0.5 if goal == 0 else 0.5) * self.config.length

    def goal_posts(self, goal: int) -> NDArray[np.float64]:
        """(2, 2) centres of goal ``goal``'s posts, the right-hand one first as seen from the
        field (i.e. looking into the goal from the centre spot)."""
        gx = self.goal_x(goal)
        half = self.config.goal.inner_width / 2 + self.config.goal.post_width / 2
        # Looking into the +x goal from the centre, its right post is at -y; for -x, at +y.
        ys = (-half, half) if goal == 1 else (half, -half)
        return np.array([[gx, ys[0]], [gx, ys[1]]])

    def goal_colour(self, goal: int) -> str:
        """Colour name of goal ``goal``."""
        return self.config.goal.colours[goal]

    # ------------------------------------------------------------ regions
    @property
    def half_length(self) -> float:
        return self.config.length / 2

    @property
    def half_width(self) -> float:
        return self.config.width / 2

    @property
    def ball_radius(self) -> float:
        """The ball's radius (m), from the preset's ball diameter."""
        return self.config.ball.diameter / 2

    def in_field(self, points: ArrayLike, margin: float = 0.0) -> NDArray[np.bool_]:
        """Whether points (..., 2) lie inside the outer lines grown by ``margin`` (m)."""
        p = np.asarray(points, dtype=float)
        return (np.abs(p[..., 0]) <= self.half_length + margin) & (
            np.abs(p[..., 1]) <= self.half_width + margin
        )

    # ------------------------------------------------------------ lines
    def distance_to_lines(self, points: ArrayLike) -> NDArray[np.float64]:
        """Distance (m) from each point (..., 2) to the nearest line centre (segment or arc)."""
        p = np.asarray(points, dtype=float)
        flat = p.reshape(-1, 2)
        a, b = self.segments[:, 0], self.segments[:, 1]
        ab = b - a
        t = np.einsum("pnk,nk->pn", flat[:, None, :] - a[None], ab) / np.einsum("nk,nk->n", ab, ab)
        t = np.clip(t, 0.0, 1.0)
        nearest = a[None] + t[..., None] * ab[None]
        d = np.min(np.linalg.norm(flat[:, None, :] - nearest, axis=-1), axis=1)
        for arc in self.arcs:
            d = np.minimum(d, _distance_to_arc(flat, arc))
        return d.reshape(p.shape[:-1])

    def line_points(self, spacing: float = 0.05) -> NDArray[np.float64]:
        """Points (m, 2) sampled every ``spacing`` metres along every line centre."""
        pts = []
        for (x0, y0), (x1, y1) in self.segments:
            n = max(2, int(np.hypot(x1 - x0, y1 - y0) / spacing) + 1)
            s = np.linspace(0.0, 1.0, n)
            pts.append(np.stack([x0 + s * (x1 - x0), y0 + s * (y1 - y0)], axis=1))
        for arc in self.arcs:
            n = max(2, int(arc.radius * (arc.end - arc.start) / spacing) + 1)
            ang = np.linspace(arc.start, arc.end, n)
            pts.append(
                np.stack([arc.cx + arc.radius * np.cos(ang), arc.cy + arc.radius * np.sin(ang)], 1)
            )
        return np.concatenate(pts)


def _distance_to_arc(points: NDArray[np.float64], arc: Arc) -> NDArray[np.float64]:
    rel = points - np.array([arc.cx, arc.cy])
    ang = np.arctan2(rel[:, 1], rel[:, 0])
    on_arc = _angle_in(ang, arc.start, arc.end)
    radial = np.abs(np.linalg.norm(rel, axis=1) - arc.radius)
    ends = np.array([[np.cos(arc.start), np.sin(arc.start)], [np.cos(arc.end), np.sin(arc.end)]])
    ends = ends * arc.radius + np.array([arc.cx, arc.cy])
    to_end = np.min(np.linalg.norm(points[:, None, :] - ends[None], axis=-1), axis=1)
    return np.where(on_arc, radial, to_end)


def _angle_in(ang: NDArray[np.float64], start: float, end: float) -> NDArray[np.bool_]:
    span = end - start
    if span >= 2 * np.pi - 1e-9:
        return np.ones_like(ang, dtype=bool)
    return np.mod(ang - start, 2 * np.pi) <= span
