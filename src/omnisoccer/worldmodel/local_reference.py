"""Readable twin of the compiled kernel in :mod:`omnisoccer.worldmodel.local`.

:func:`observe_frame_reference` computes what ``_observe_frame`` (one frame of a robot's own
sightings, behind ``LocalWorldModel.observe``) computes, from the twins of the kernels it
calls, so a reader can check it; the kernel stays the one that runs.
``tests/worldmodel/test_local_reference.py`` checks that both agree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from omnisoccer.worldmodel.frames import INFO_SCALE
from omnisoccer.worldmodel.frames_reference import (
    admissible_obstacles_reference,
    best_balls_reference,
)
from omnisoccer.worldmodel.tracks_reference import (
    TrackRows,
    prune_reference,
    update_frames_reference,
)


def observe_frame_reference(
    balls: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    t: float,
    scale: float,
    mate_pose: NDArray[np.float64],
    mate_vel: NDArray[np.float64],
    skip: int,
    mate_t: float,
    mate_var: float,
    ball_range_max: float,
    obstacle_range_max: float,
    min_conf: float,
    hx: float,
    hy: float,
    team: float,
    tracks: TrackRows,
    next_id: int,
    t_now: float,
    q: float,
    gate: float,
    speed_max: float,
    lowpass: float,
    init_vel_var: float,
    timeout: float,
    merge_distance: float,
    confirm_hits: int,
    max_tracks: int,
    tau: float,
) -> tuple[int, TrackRows | None, int, float]:
    """One frame of a robot's own sightings taken at ``t`` (s): the ball row it contributes
    (``best_balls_reference`` over ``balls`` (kb, 8), not limited to the field), its
    admissible obstacle sightings (``admissible_obstacles_reference`` over ``obstacles``
    (ko, 10), sigmas times the pose confidence scale ``scale``) against the fused teammates
    and the tracks (``update_frames_reference``), then the tracks pruned at ``t``
    (``prune_reference``). The teammates are the rows of ``mate_pose`` / ``mate_vel`` (q, 3)
    (m, m/s, FCS) but row ``skip``, reported at ``mate_t`` (s), at
    ``(x, y) + (vx, vy) clip(t - mate_t, -0.3, 0.3)`` with variance ``mate_var`` (m^2).

    Returns:
        The ball row (-1: none), the new tracks (None for a non-finite obstacle sighting:
        nothing changed), the next id and the tracker time.
    """
    best = int(
        best_balls_reference(
            balls, np.array([0, len(balls)]), ball_range_max, min_conf, hx, hy, False
        )[0]
    )
    info = np.zeros((1, 12))
    info[0, INFO_SCALE] = scale
    z, sigma, mk, first = admissible_obstacles_reference(
        obstacles, np.array([0, len(obstacles)]), info, obstacle_range_max, min_conf, hx, hy, team
    )
    keep = np.arange(len(mate_pose)) != skip
    lag = min(max(t - mate_t, -0.3), 0.3)
    known = mate_pose[keep, :2] + mate_vel[keep, :2] * lag
    kvar = np.full(len(known), mate_var)
    done = update_frames_reference(
        tracks,
        next_id,
        t_now,
        q,
        np.array([t]),
        first,
        z,
        sigma,
        mk,
        known,
        kvar,
        np.array([0, len(known)]),
        gate,
        speed_max,
        lowpass,
        init_vel_var,
    )
    if done is None:
        return best, None, next_id, t_now
    tracks, next_id, t_now, _ = done
    tracks = prune_reference(tracks, t, timeout, merge_distance, confirm_hits, max_tracks, tau)
    return best, tracks, next_id, t_now
