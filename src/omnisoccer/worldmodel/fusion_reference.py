"""Readable twins of the compiled kernels in :mod:`omnisoccer.worldmodel.fusion`.

:func:`known_at_reference` computes what ``_known_at`` (behind ``KnownRobots.at_frames``)
computes, in NumPy, and :func:`track_frames_reference` what ``_track_frames`` (a station
cycle's obstacle steps) computes, from the twins of the kernels it calls, so a reader can
check them; the kernels stay the ones that run. ``tests/worldmodel/test_fusion_reference.py``
checks that both agree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from omnisoccer.worldmodel.frames import INFO_ROBOT, INFO_T
from omnisoccer.worldmodel.frames_reference import admissible_obstacles_reference
from omnisoccer.worldmodel.tracks_reference import (
    TrackRows,
    exclude_reference,
    prune_reference,
    update_frames_reference,
)


def known_at_reference(
    rows: NDArray[np.float64],
    t: NDArray[np.float64],
    exclude: NDArray[np.float64],
    lag_min: float,
    lag_max: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The teammates ``rows`` (q, 7) ``[id, t, x, y, vx, vy, var]`` as frame ``f`` sees them at
    ``t[f]`` (s), without robot ``exclude[f]``: position ``(x, y) + (vx, vy) lag`` with
    ``lag = clip(t[f] - t_report, lag_min, lag_max)`` (s), and variance ``var`` (m^2).

    Returns:
        Positions (Q, 2) (m) and variances (Q,) of every frame, frame ``f``'s in rows
        ``first[f]:first[f + 1]``, and ``first`` (m + 1,).
    """
    pos, var, counts = [], [], [0]
    for tf, ex in zip(t, exclude, strict=True):
        mine = rows[rows[:, 0] != ex]
        lag = np.clip(tf - mine[:, 1], lag_min, lag_max)
        pos.append(mine[:, 2:4] + mine[:, 4:6] * lag[:, None])
        var.append(mine[:, 6])
        counts.append(len(mine))
    first = np.cumsum(counts).astype(np.int64)
    return np.concatenate(pos).reshape(-1, 2), np.concatenate(var), first


def track_frames_reference(
    obstacles: NDArray[np.float64],
    obstacle_first: NDArray[np.int64],
    info: NDArray[np.float64],
    range_max: float,
    min_conf: float,
    hx: float,
    hy: float,
    team: float,
    known_rows: NDArray[np.float64],
    t: float,
    exclude_mates: bool,
    radius: float,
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
) -> tuple[TrackRows, int, float] | None:
    """A station cycle's obstacle steps at ``t`` (s): the admissible sightings of every frame
    (``admissible_obstacles_reference``; frame ``f``'s rows ``obstacle_first[f]:
    obstacle_first[f + 1]``, its time and robot in ``info``) frame by frame against the other
    teammates (``known_rows`` (q, 7), as :func:`known_at_reference` moves them to the frame's
    time) and the tracks (``update_frames_reference``); then, if ``exclude_mates``, the tracks
    within ``radius`` (m) of a teammate at ``t`` (moved on by at most 0.3 s) dropped, and the
    tracks pruned at ``t`` (``prune_reference``).

    Returns:
        The new tracks, next id and tracker time; None for a non-finite sighting (nothing
        changed).
    """
    z, sigma, mk, first = admissible_obstacles_reference(
        obstacles, obstacle_first, info, range_max, min_conf, hx, hy, team
    )
    tf = info[:, INFO_T]
    known, kvar, kfirst = known_at_reference(known_rows, tf, info[:, INFO_ROBOT], -0.3, 0.3)
    done = update_frames_reference(
        tracks,
        next_id,
        t_now,
        q,
        tf,
        first,
        z,
        sigma,
        mk,
        known,
        kvar,
        kfirst,
        gate,
        speed_max,
        lowpass,
        init_vel_var,
    )
    if done is None:
        return None
    tracks, next_id, t_now, _ = done
    if exclude_mates:
        pts, _, _ = known_at_reference(known_rows, np.array([t]), np.array([-1.0]), 0.0, 0.3)
        if len(tracks.ids) and len(pts):
            tracks = exclude_reference(tracks, pts, radius)
    tracks = prune_reference(tracks, t, timeout, merge_distance, confirm_hits, max_tracks, tau)
    return tracks, next_id, t_now
