"""Multi-target tracking of obstacles (opponents): constant-velocity tracks, assignment by
the Hungarian method, confidence that decays with age, merging of duplicates.

Each track is an isotropic constant-velocity Kalman filter (see ``kalman.py``), stored as rows
of arrays so that prediction and gating of all tracks are single numpy expressions.

Association: the sightings of **one** robot in one frame show each object at most once, so
they are matched to the tracks by ``scipy.optimize.linear_sum_assignment`` on the squared
Mahalanobis distance, gated at 4 sigma (Falcons, REFERENCES.md). Sightings of several robots
are folded in one robot after another, which merges their duplicates by assignment rather
than by a bare distance threshold. Tracks closer than ``merge_distance`` (two robots cannot
overlap) are merged. An unmatched sighting starts a tentative track; it is reported once it
has ``confirm_hits`` updates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from omnisoccer.net.messages import TrackedObject
from omnisoccer.worldmodel.kalman import TrackerError


@dataclass(frozen=True)
class TrackParams:
    """Obstacle tracker parameters.

    Attributes:
        accel_sigma: process acceleration noise (m/s^2, 1 sigma).
        speed_max: robot speed limit (m/s); velocities are clipped to it.
        gate: squared Mahalanobis gate (16.0 = 4 sigma).
        init_vel_sigma: velocity sigma (m/s) of a new track.
        timeout: a track not seen for this long (s) is dropped (Falcons use 0.5 s).
        confidence_tau: confidence decays as ``exp(-age / tau)`` (s).
        confirm_hits: updates before a track is reported.
        merge_distance: tracks closer than this (m) are one object.
        max_tracks: keep at most this many reported tracks (the opponent team size).
        velocity_lowpass: weight of the new value in the reported velocity's low-pass filter.
    """

    accel_sigma: float = 3.0
    speed_max: float = 5.0
    gate: float = 16.0
    init_vel_sigma: float = 1.5
    timeout: float = 3.0
    confidence_tau: float = 2.0
    confirm_hits: int = 3
    merge_distance: float = 0.35
    max_tracks: int = 8
    velocity_lowpass: float = 0.3


class ObstacleTracker:
    """Tracks of point obstacles in the field frame.

    Args:
        params: tracker parameters.
    """

    def __init__(self, params: TrackParams = TrackParams()) -> None:
        self.params = params
        self.t: float | None = None
        self._next_id = 0
        self.ids = np.zeros(0, int)
        self.pos = np.zeros((0, 2))
        self.vel = np.zeros((0, 2))
        self.vel_smooth = np.zeros((0, 2))
        self.p = np.zeros((0, 3))  # per track [p00, p01, p11]
        self.hits = np.zeros(0, int)
        self.t_seen = np.zeros(0)

    def __len__(self) -> int:
        return len(self.ids)

    # ------------------------------------------------------------ verbs
    def predict(self, t: float) -> None:
        """Propagate every track to ``t`` (s); earlier times are ignored."""
        if self.t is None:
            self.t = t
            return
        dt = t - self.t
        if dt <= 0:
            return
        q = self.params.accel_sigma ** 2
        self.pos = self.pos + dt * self.vel
        p00, p01, p11 = self.p[:, 0], self.p[:, 1], self.p[:, 2]
        self.p = np.column_stack([
            p00 + 2 * dt * p01 + dt * dt * p11 + q * dt ** 3 / 3,
            p01 + dt * p11 + q * dt * dt / 2,
            p11 + q * dt,
        ])
        self.t = t

    def update(self, t: float, z: ArrayLike, sigma: ArrayLike, known: ArrayLike | None = None,
               known_var: ArrayLike | None = None, may_be_known: ArrayLike | None = None
               ) -> NDArray[np.int64]:
        """Fold in one robot's sightings of one frame.

        ``known`` objects (teammates, from their own reports) compete with the tracks in the
        same assignment; a sighting assigned to one is consumed and tracks nothing, so an
        opponent beside an unseen teammate still goes to its own track.

        Args:
            t: capture time (s).
            z: (k, 2) positions (m, FCS).
            sigma: (k,) isotropic 1-sigma errors (m).
            known: (q, 2) positions of known non-track objects at ``t``, default none.
            known_var: (q,) their position variances (m^2).
            may_be_known: (k,) False for sightings that cannot be a known object (e.g. an
                opponent's marker was seen), default all True.

        Returns:
            (k,) the track id each sighting went to (new tracks included), -2 if consumed by
            a known object.
        """
        z = np.asarray(z, float).reshape(-1, 2)
        sigma = np.broadcast_to(np.asarray(sigma, float), (len(z),))
        if not (np.isfinite(z).all() and (sigma > 0).all()):
            raise TrackerError("ObstacleTracker.update: non-finite positions or sigma <= 0")
        self.predict(t)
        out = np.full(len(z), -1, int)
        if len(z) == 0:
            return out
        kp = np.zeros((0, 2)) if known is None else np.asarray(known, float).reshape(-1, 2)
        kv = np.zeros(0) if known is None else np.asarray(known_var, float).reshape(-1)
        q = len(kp)
        n_rows = q + len(self)
        rows = cols = np.zeros(0, int)
        if n_rows:
            rp = np.concatenate([kp, self.pos]) if q else self.pos
            rv = np.concatenate([kv, self.p[:, 0]]) if q else self.p[:, 0]
            dx = rp[:, 0][:, None] - z[:, 0][None, :]
            dy = rp[:, 1][:, None] - z[:, 1][None, :]
            m2 = (dx * dx + dy * dy) / (rv[:, None] + (sigma * sigma)[None, :])
            cost = np.where(m2 <= self.params.gate, m2, 1e6)
            if q and may_be_known is not None:
                cost[:q, ~np.asarray(may_be_known, bool)] = 1e6
            rows, cols = linear_sum_assignment(cost)
            ok = cost[rows, cols] < 1e6
            rows, cols = rows[ok], cols[ok]
        consumed = cols[rows < q]
        out[consumed] = -2
        trk = rows >= q
        rows, cols = rows[trk] - q, cols[trk]
        if len(rows):
            self._kalman_update(rows, z[cols], sigma[cols], t)
            out[cols] = self.ids[rows]
        new = np.flatnonzero(out == -1)
        if len(new):
            out[new] = self._spawn(z[new], sigma[new], t)
        return out

    def prune(self, t: float) -> None:
        """Drop timed-out tracks, merge duplicates and keep at most ``max_tracks`` confirmed."""
        pr = self.params
        keep = (t - self.t_seen) <= pr.timeout
        self._select(keep)
        if len(self) > 1:
            d = np.linalg.norm(self.pos[:, None] - self.pos[None], axis=-1)
            np.fill_diagonal(d, np.inf)
            keep = np.ones(len(self), bool)
            # merge the younger of each close pair into the older one (fewer hits -> dropped)
            for i, j in zip(*np.nonzero(np.triu(d < pr.merge_distance)), strict=True):
                if keep[i] and keep[j]:
                    drop = j if self.hits[i] >= self.hits[j] else i
                    stay = i + j - drop
                    self.hits[stay] = self.hits[stay] + self.hits[drop]
                    self.t_seen[stay] = max(self.t_seen[stay], self.t_seen[drop])
                    keep[drop] = False
            self._select(keep)
        conf = self.confidence(t)
        confirmed = self.hits >= pr.confirm_hits
        if confirmed.sum() > pr.max_tracks:
            order = np.argsort(-(conf * confirmed))
            keep = np.zeros(len(self), bool)
            keep[order[: pr.max_tracks]] = True
            keep |= ~confirmed
            self._select(keep)

    def exclude(self, points: ArrayLike, radius: float) -> None:
        """Drop tracks within ``radius`` (m) of any of ``points`` (k, 2): places known to be
        taken by something else (a teammate), where no obstacle of this kind can be."""
        pts = np.asarray(points, float).reshape(-1, 2)
        if len(self) and len(pts):
            d = np.linalg.norm(self.pos[:, None] - pts[None], axis=-1)
            self._select(np.min(d, axis=1) > radius)

    def confidence(self, t: float) -> NDArray[np.float64]:
        """(n,) confidence in [0, 1]: grows with hits, decays with age since the last sighting."""
        grow = np.minimum(1.0, self.hits / (2.0 * self.params.confirm_hits))
        return grow * np.exp(-np.maximum(0.0, t - self.t_seen) / self.params.confidence_tau)

    def objects(self, t: float, min_confidence: float = 0.2) -> tuple[TrackedObject, ...]:
        """Confirmed tracks predicted to ``t`` (s) as messages, most confident first."""
        conf = self.confidence(t)
        ok = (self.hits >= self.params.confirm_hits) & (conf >= min_confidence)
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        out = []
        for i in np.flatnonzero(ok)[np.argsort(-conf[ok])]:
            out.append(TrackedObject(
                track=int(self.ids[i]),
                pos_fcs=self.pos[i] + dt * self.vel[i],
                vel_fcs=self.vel_smooth[i],
                sigma=math.sqrt(self.p[i, 0]),
                confidence=float(min(1.0, conf[i])),
            ))
        return tuple(out)

    # ------------------------------------------------------------ internals
    def _kalman_update(self, rows: NDArray[np.int64], z: NDArray[np.float64],
                       sigma: NDArray[np.float64], t: float) -> None:
        _kf_rows(self.pos, self.vel, self.vel_smooth, self.p, self.hits, self.t_seen,
                 np.ascontiguousarray(rows, np.int64), np.ascontiguousarray(z, float),
                 np.ascontiguousarray(sigma, float), float(t), self.params.speed_max,
                 self.params.velocity_lowpass)

    def _spawn(self, z: NDArray[np.float64], sigma: NDArray[np.float64], t: float
               ) -> NDArray[np.int64]:
        n = len(z)
        ids = np.arange(self._next_id, self._next_id + n)
        self._next_id += n
        vs = self.params.init_vel_sigma ** 2
        self.ids = np.concatenate([self.ids, ids])
        self.pos = np.concatenate([self.pos, z])
        self.vel = np.concatenate([self.vel, np.zeros((n, 2))])
        self.vel_smooth = np.concatenate([self.vel_smooth, np.zeros((n, 2))])
        p_new = np.column_stack([sigma**2, np.zeros(n), np.full(n, vs)])
        self.p = np.concatenate([self.p, p_new])
        self.hits = np.concatenate([self.hits, np.ones(n, int)])
        self.t_seen = np.concatenate([self.t_seen, np.full(n, t)])
        return ids

    def _select(self, keep: NDArray[np.bool_]) -> None:
        for name in ("ids", "pos", "vel", "vel_smooth", "p", "hits", "t_seen"):
            setattr(self, name, getattr(self, name)[keep])


@njit(cache=True)
def _kf_rows(pos, vel, vel_smooth, p, hits, t_seen, rows, z, sigma, t, speed_max,
             lowpass):  # pragma: no cover - compiled
    """In place, per matched track ``rows[i]`` and sighting ``z[i]`` (m, sigma m):

    S = p00 + r;  K = [p00, p01] / S;  x += K (z - p);  P = (I - K H) P;  |v| <= speed_max;
    the reported velocity is low-passed with weight ``lowpass``.
    """
    for i in range(rows.shape[0]):
        j = rows[i]
        p00, p01, p11 = p[j, 0], p[j, 1], p[j, 2]
        s = p00 + sigma[i] * sigma[i]
        k0, k1 = p00 / s, p01 / s
        ix, iy = z[i, 0] - pos[j, 0], z[i, 1] - pos[j, 1]
        pos[j, 0] += k0 * ix
        pos[j, 1] += k0 * iy
        vx, vy = vel[j, 0] + k1 * ix, vel[j, 1] + k1 * iy
        sp = math.sqrt(vx * vx + vy * vy)
        if sp > speed_max:
            vx, vy = vx * speed_max / sp, vy * speed_max / sp
        vel[j, 0], vel[j, 1] = vx, vy
        vel_smooth[j, 0] = (1 - lowpass) * vel_smooth[j, 0] + lowpass * vx
        vel_smooth[j, 1] = (1 - lowpass) * vel_smooth[j, 1] + lowpass * vy
        p[j, 0], p[j, 1], p[j, 2] = (1 - k0) * p00, (1 - k0) * p01, p11 - k1 * p01
        hits[j] += 1
        if t > t_seen[j]:
            t_seen[j] = t
