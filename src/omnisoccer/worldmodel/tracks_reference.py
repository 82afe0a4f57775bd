"""Readable twins of the compiled kernels in :mod:`omnisoccer.worldmodel.tracks`.

The kernels work in place on preallocated buffers of which the first ``n`` rows are live; the
twins take the live rows as a :class:`TrackRows` and return new ones, in NumPy over all tracks
at once, so a reader can check the maths; the kernels stay the ones that run.
``tests/worldmodel/test_tracks_reference.py`` checks that both agree.

Twins: ``_predict`` :func:`predict_reference`; ``_assign_update``
:func:`assign_update_reference`; ``_update_frames`` :func:`update_frames_reference`;
``_confidence`` :func:`confidence_reference`; ``_report`` :func:`report_reference`;
``_compact`` :func:`TrackRows.take`; ``_prune`` :func:`prune_reference`; ``_exclude``
:func:`exclude_reference`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from omnisoccer.worldmodel.tracks import _BIG


class TrackRows(NamedTuple):
    """The live tracks: ``ids`` (n,), ``pos``, ``vel``, ``vel_smooth`` (n, 2) (m, m/s, FCS),
    ``p`` (n, 3) per-axis covariance ``[p00, p01, p11]`` (m^2, m^2/s, m^2/s^2), ``hits`` (n,),
    ``t_seen`` (n,) (s)."""

    ids: NDArray[np.int64]
    pos: NDArray[np.float64]
    vel: NDArray[np.float64]
    vel_smooth: NDArray[np.float64]
    p: NDArray[np.float64]
    hits: NDArray[np.int64]
    t_seen: NDArray[np.float64]

    def copy(self) -> TrackRows:
        return TrackRows(*(a.copy() for a in self))

    def take(self, keep: NDArray[np.bool_]) -> TrackRows:
        """The rows where ``keep``, in order (the twin of ``_compact``)."""
        return TrackRows(*(a[keep] for a in self))


def predict_reference(tracks: TrackRows, dt: float, q: float) -> TrackRows:
    """Constant-velocity prediction by ``dt`` (s) with white acceleration of spectral density
    ``q`` (m^2/s^3), per axis: ``x = F x``, ``P = F P F' + Q`` with ``F = [[1, dt], [0, 1]]``,
    ``Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``."""
    p00, p01, p11 = tracks.p.T
    p = np.column_stack(
        [
            p00 + 2 * dt * p01 + dt * dt * p11 + q * dt**3 / 3,
            p01 + dt * p11 + q * dt * dt / 2,
            p11 + q * dt,
        ]
    )
    return tracks._replace(pos=tracks.pos + dt * tracks.vel, p=p)


def assign_update_reference(
    tracks: TrackRows,
    next_id: int,
    dt: float,
    q: float,
    known: NDArray[np.float64],
    known_var: NDArray[np.float64],
    may_be_known: NDArray[np.bool_],
    z: NDArray[np.float64],
    sigma: NDArray[np.float64],
    t: float,
    gate: float,
    speed_max: float,
    lowpass: float,
    init_vel_var: float,
) -> tuple[TrackRows, int, NDArray[np.int64]]:
    """One frame's sightings ``z`` (k, 2) with sigmas ``sigma`` (k,) at time ``t`` (s).

    1. :func:`predict_reference` by ``dt`` if ``dt > 0``.
    2. Cost of row ``r`` (the known objects, then the tracks; position ``x_r``, variance
       ``v_r``: ``known_var`` or the track's ``p00``) and sighting ``c``: the squared
       Mahalanobis distance ``m2 = |x_r - z_c|^2 / (v_r + sigma_c^2)``, or ``_BIG`` if
       ``m2 > gate`` or a known object meets a sighting with ``may_be_known`` False.
    3. The optimal assignment of rows to sightings (``scipy.optimize.linear_sum_assignment``);
       pairs at ``_BIG`` do not count. A sighting paired with a known object is consumed
       (``-2``); one paired with a track updates it by the Kalman filter with ``H = [1, 0]``
       per axis: ``S = p00 + sigma^2``, ``K = [p00, p01] / S``, ``x += K (z - pos)``, the
       velocity then clipped to ``speed_max``, ``P = (I - K H) P``; the reported velocity
       low-passes ``vel_smooth += lowpass (vel - vel_smooth)``; ``hits += 1``; ``t_seen =
       max(t_seen, t)``.
    4. Every other sighting starts a track (new id, at ``z``, at rest, ``P = [sigma^2, 0,
       init_vel_var]``, one hit).

    Returns:
        The new tracks, the next free id and (k,) the id each sighting went to.
    """
    if dt > 0:
        tracks = predict_reference(tracks, dt, q)
    tr = tracks.copy()
    k, nq, n = len(z), len(known), len(tr.ids)
    out = np.full(k, -1, np.int64)
    if k == 0:
        return tr, next_id, out
    if nq + n:
        rows = np.concatenate([known, tr.pos])
        var = np.concatenate([known_var, tr.p[:, 0]])
        d2 = ((rows[:, None, :] - z[None, :, :]) ** 2).sum(axis=2)
        m2 = d2 / (var[:, None] + sigma[None, :] ** 2)
        ok = (m2 <= gate) & ((np.arange(nq + n) >= nq)[:, None] | may_be_known[None, :])
        cost = np.where(ok, m2, _BIG)
        for r, c in zip(*linear_sum_assignment(cost), strict=True):
            if cost[r, c] >= _BIG:
                continue
            if r < nq:
                out[c] = -2
                continue
            j = r - nq
            out[c] = tr.ids[j]
            p00, p01, p11 = tr.p[j]
            s = p00 + sigma[c] ** 2
            k0, k1 = p00 / s, p01 / s
            innovation = z[c] - tr.pos[j]
            tr.pos[j] += k0 * innovation
            v = tr.vel[j] + k1 * innovation
            speed = math.hypot(v[0], v[1])
            tr.vel[j] = v * speed_max / speed if speed > speed_max else v
            tr.vel_smooth[j] = (1 - lowpass) * tr.vel_smooth[j] + lowpass * tr.vel[j]
            tr.p[j] = (1 - k0) * p00, (1 - k0) * p01, p11 - k1 * p01
            tr.hits[j] += 1
            tr.t_seen[j] = max(tr.t_seen[j], t)
    new = np.flatnonzero(out == -1)
    new_ids = next_id + np.arange(len(new))
    out[new] = new_ids
    m = len(new)
    born = TrackRows(
        new_ids.astype(np.int64),
        z[new].copy(),
        np.zeros((m, 2)),
        np.zeros((m, 2)),
        np.column_stack([sigma[new] ** 2, np.zeros(m), np.full(m, init_vel_var)]),
        np.ones(m, np.int64),
        np.full(m, t),
    )
    tr = TrackRows(*(np.concatenate([a, b]) for a, b in zip(tr, born, strict=True)))
    return tr, next_id + m, out


def update_frames_reference(
    tracks: TrackRows,
    next_id: int,
    t_now: float,
    q: float,
    t: NDArray[np.float64],
    first: NDArray[np.int64],
    z: NDArray[np.float64],
    sigma: NDArray[np.float64],
    may_be_known: NDArray[np.bool_],
    known: NDArray[np.float64],
    known_var: NDArray[np.float64],
    known_first: NDArray[np.int64],
    gate: float,
    speed_max: float,
    lowpass: float,
    init_vel_var: float,
) -> tuple[TrackRows, int, float, NDArray[np.int64]] | None:
    """:func:`assign_update_reference` for frame after frame (frame ``f``: rows
    ``first[f]:first[f + 1]`` of the sightings, ``known_first[f]:known_first[f + 1]`` of the
    known objects), predicting by the time from the tracker's ``t_now`` (NaN: none yet) to
    ``t[f]`` when that is later; ``t_now`` then becomes the latest frame time.

    Returns:
        The new tracks, next id, time and (k,) the ids the sightings went to; None for a
        non-finite sighting or a sigma <= 0 (the kernel's count of -1).
    """
    if not (np.isfinite(z).all() and (sigma > 0).all()):
        return None
    out = np.empty(len(z), np.int64)
    for f, tf in enumerate(t):
        dt = 0.0 if np.isnan(t_now) or tf <= t_now else tf - t_now
        a, b, ka, kb = first[f], first[f + 1], known_first[f], known_first[f + 1]
        tracks, next_id, out[a:b] = assign_update_reference(
            tracks,
            next_id,
            dt,
            q,
            known[ka:kb],
            known_var[ka:kb],
            may_be_known[a:b],
            z[a:b],
            sigma[a:b],
            tf,
            gate,
            speed_max,
            lowpass,
            init_vel_var,
        )
        if np.isnan(t_now) or tf > t_now:
            t_now = tf
    return tracks, next_id, t_now, out


def confidence_reference(hits: float, t_seen: float, t: float, confirm_hits: int, tau: float):
    """``min(1, hits / (2 confirm_hits)) exp(-max(0, t - t_seen) / tau)``: grows with the
    sightings, decays with the time (s) since the last one."""
    return min(1.0, hits / (2.0 * confirm_hits)) * math.exp(-max(0.0, t - t_seen) / tau)


def _confidences(tracks: TrackRows, t: float, confirm_hits: int, tau: float) -> NDArray:
    return np.array(
        [
            confidence_reference(h, s, t, confirm_hits, tau)
            for h, s in zip(tracks.hits.tolist(), tracks.t_seen.tolist(), strict=True)
        ]
    )


def report_reference(
    tracks: TrackRows, t: float, dt: float, confirm_hits: int, tau: float, min_confidence: float
) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray, bool]:
    """The tracks with at least ``confirm_hits`` hits and confidence at least
    ``min_confidence`` at ``t``, most confident first (equal ones by row): ids, positions
    predicted ``dt`` (s) on ``pos + dt vel``, low-passed velocities, sigmas ``sqrt(p00)`` and
    confidences (capped at 1); and whether the last four are finite everywhere."""
    conf = _confidences(tracks, t, confirm_hits, tau)
    rows = np.flatnonzero((tracks.hits >= confirm_hits) & (conf >= min_confidence))
    rows = rows[np.argsort(-conf[rows], kind="stable")]
    floats = (
        tracks.pos[rows] + dt * tracks.vel[rows],
        tracks.vel_smooth[rows],
        np.sqrt(tracks.p[rows, 0]),
        np.minimum(1.0, conf[rows]),
    )
    finite = all(bool(np.isfinite(a).all()) for a in floats)
    return (tracks.ids[rows], *floats, finite)


def prune_reference(
    tracks: TrackRows,
    t: float,
    timeout: float,
    merge_distance: float,
    confirm_hits: int,
    max_tracks: int,
    tau: float,
) -> TrackRows:
    """Drop tracks unseen for longer than ``timeout`` (s); merge each pair closer than
    ``merge_distance`` (m), pairs in row order ``(i, j > i)``, the one with fewer hits (the
    later row of equals) into the other (hits summed, the later ``t_seen`` kept); then, if more
    than ``max_tracks`` are confirmed, keep the ``max_tracks`` most confident of them (stable
    by row) and every tentative one."""
    tracks = tracks.take(t - tracks.t_seen <= timeout).copy()
    n = len(tracks.ids)
    keep = np.ones(n, bool)
    for i in range(n):
        for j in range(i + 1, n):
            close = np.sum((tracks.pos[i] - tracks.pos[j]) ** 2) < merge_distance**2
            if close and keep[i] and keep[j]:
                drop = j if tracks.hits[i] >= tracks.hits[j] else i
                stay = i + j - drop
                tracks.hits[stay] += tracks.hits[drop]
                tracks.t_seen[stay] = max(tracks.t_seen[stay], tracks.t_seen[drop])
                keep[drop] = False
    tracks = tracks.take(keep)
    confirmed = tracks.hits >= confirm_hits
    if confirmed.sum() <= max_tracks:
        return tracks
    score = np.where(confirmed, -_confidences(tracks, t, confirm_hits, tau), 0.0)
    rank = np.empty(len(score), np.int64)
    rank[np.argsort(score, kind="stable")] = np.arange(len(score))
    return tracks.take((rank < max_tracks) | ~confirmed)


def exclude_reference(tracks: TrackRows, points: NDArray[np.float64], radius: float) -> TrackRows:
    """The tracks farther than ``radius`` (m) from every one of ``points`` (k, 2)."""
    d2 = ((tracks.pos[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
    return tracks.take(~(d2 <= radius * radius).any(axis=1))
