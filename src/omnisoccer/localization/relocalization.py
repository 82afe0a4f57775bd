"""Global relocalization from field lines: many hypotheses, random restarts, and the field's
180-degree symmetry.

Used at start-up and when the filter has lost the robot (a kidnapping). Every pose of a coarse
grid over the field (``grid_step_m`` apart, ``n_headings`` headings, or a window around a
heading hint) is scored by the mean line-matching kernel error of the seen points
(:func:`omnisoccer.localization.line_matching.batch_errors`, one compiled pass). The best
``n_refine`` distinct grid cells and ``n_random`` random restarts drawn from the caller's
generator are refined by RPROP (:func:`match_lines`) and returned best first.

*Symmetry.* A field without coloured goals is point-symmetric about the centre spot: the pose
``(x, y, theta)`` and its mirror ``(-x, -y, theta + pi)`` explain the lines equally well. The
tie is broken by history: encoder odometry keeps measuring the heading while the robot is
carried or shoved (its wheels barely turn, and the direct method's heading does not drift), so
a heading hint admits only the hypothesis within ``heading_window_rad`` of it and rejects its
mirror, which is half a turn away. With coloured goals the tie never arises (triangulation
knows which goal is which).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.localization.line_matching import (
    DistanceMap,
    LineMatch,
    LineMatchParams,
    batch_errors,
    match_lines,
    subsample,
)
from omnisoccer.localization.validation import check_points


@dataclass(frozen=True)
class RelocalizationParams:
    """Settings of the global search.

    Attributes:
        grid_step_m: spacing of the coarse position grid (m).
        n_headings: headings tried per cell without a hint.
        heading_window_rad: with a hint, headings within this of it (rad), 5 of them.
        n_refine: best distinct grid poses refined by RPROP.
        n_random: random restarts refined too.
        refine_iterations: RPROP iterations per refinement.
        distinct_m: grid poses closer than this (m) count as one hypothesis.
        points: line points used for the coarse scoring (subsampled).
    """

    grid_step_m: float = 0.5
    n_headings: int = 16
    heading_window_rad: float = 0.35
    n_refine: int = 6
    n_random: int = 3
    refine_iterations: int = 40
    distinct_m: float = 0.75
    points: int = 60


def mirror_pose(pose: ArrayLike) -> NDArray[np.float64]:
    """The pose (3,) that sees a point-symmetric field exactly as ``pose`` does."""
    p = np.asarray(pose, dtype=float)
    return np.array([-p[0], -p[1], wrap_pi(p[2] + np.pi)])


def _headings(hint: float | None, params: RelocalizationParams) -> NDArray[np.float64]:
    if hint is None:
        return np.arange(params.n_headings) * (2 * np.pi / params.n_headings)
    return hint + np.linspace(-params.heading_window_rad, params.heading_window_rad, 5)


def coarse_grid(field: FieldGeometry, headings: NDArray[np.float64], step: float) -> NDArray:
    """(m, 3) poses on a grid over the field inside the outer lines, every heading."""
    xs = np.arange(-field.half_length, field.half_length + 1e-9, step)
    ys = np.arange(-field.half_width, field.half_width + 1e-9, step)
    gx, gy, gh = np.meshgrid(xs, ys, headings, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), gh.ravel()])


def _distinct_best(poses: NDArray, errors: NDArray, n: int, min_dist: float) -> list[NDArray]:
    order = np.argsort(errors)
    chosen: list[NDArray] = []
    for k in order:
        p = poses[k]
        if all(
            np.hypot(*(p[:2] - c[:2])) > min_dist or abs(wrap_pi(p[2] - c[2])) > 0.5 for c in chosen
        ):
            chosen.append(p)
            if len(chosen) >= n:
                break
    return chosen


def global_hypotheses(
    points_rcs: ArrayLike,
    field: FieldGeometry,
    dmap: DistanceMap,
    rng: np.random.Generator,
    heading_hint: float | None = None,
    params: RelocalizationParams = RelocalizationParams(),
    line_params: LineMatchParams | None = None,
) -> list[LineMatch]:
    """Candidate poses explaining the line points, best (lowest error) first.

    Args:
        points_rcs: (k, 2) line points in the robot frame (m), k >= 3.
        field: the field (extent of the search).
        dmap: its distance map.
        rng: generator for the random restarts.
        heading_hint: heading (rad) the robot is believed to have, e.g. from odometry; None
            searches all headings and leaves the mirror ambiguity to the caller.
        params: search settings.
        line_params: matcher settings.

    Returns:
        Refined hypotheses, distinct, sorted by ``error``; with a hint only those whose heading
        lies within ``heading_window_rad`` (plus 0.2 rad) of it.
    """
    line_params = line_params or LineMatchParams()
    q_all = check_points(points_rcs, "relocalization", "line points")
    if len(q_all) < 3:
        raise ValueError(f"relocalization needs at least 3 line points, got {len(q_all)}")
    q = kernel_array(subsample(q_all, params.points))  # decoded points are read-only
    heads = _headings(heading_hint, params)
    grid = coarse_grid(field, heads, params.grid_step_m)
    c2 = line_params.c**2
    err = batch_errors(
        dmap.grid, dmap.x0, dmap.y0, 1.0 / dmap.resolution, q, np.ones(len(q)), grid, c2
    )
    seeds = _distinct_best(grid, err, params.n_refine, params.distinct_m)
    for _ in range(params.n_random):
        x = rng.uniform(-field.half_length, field.half_length)
        y = rng.uniform(-field.half_width, field.half_width)
        h = (
            rng.uniform(-np.pi, np.pi)
            if heading_hint is None
            else heading_hint + rng.uniform(-params.heading_window_rad, params.heading_window_rad)
        )
        seeds.append(np.array([x, y, h]))
    fits = [
        match_lines(q_all, s, dmap, line_params, iterations=params.refine_iterations) for s in seeds
    ]
    if heading_hint is not None:
        limit = params.heading_window_rad + 0.2
        fits = [f for f in fits if abs(wrap_pi(f.pose[2] - heading_hint)) <= limit]
    fits.sort(key=lambda f: f.error)
    out: list[LineMatch] = []
    for f in fits:
        if all(np.hypot(*(f.pose[:2] - o.pose[:2])) > 0.3 for o in out):
            out.append(f)
    return out
