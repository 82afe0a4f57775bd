"""Multi-target tracking of obstacles (opponents): constant-velocity tracks, assignment by
the Hungarian method, confidence that decays with age, merging of duplicates.

Each track is an isotropic constant-velocity Kalman filter (see ``kalman.py``), stored as rows
of preallocated arrays; predicting, gating, assigning and updating all the robot frames of a
station cycle is one compiled (numba) call (:meth:`ObstacleTracker.update_frames`), and so are
pruning and the report (:meth:`ObstacleTracker.objects`); a caller's own compiled kernel may
also run these kernels on the tracker's buffers in place (:meth:`ObstacleTracker.buffers`,
:meth:`ObstacleTracker.set_state`), as the station's and a robot's own model do with their
other per-frame steps in the same call: a cycle folds in ~10 frames of ~5
sightings, where Python's and numpy's per-call overhead on 2-vectors, not arithmetic, would be
the cost.

Association: the sightings of **one** robot in one frame show each object at most once, so
they are matched to the tracks by a linear sum assignment (``assignment.assign``, the method of
``scipy.optimize.linear_sum_assignment``) on the squared
Mahalanobis distance, gated at 4 sigma (Falcons, docs/references.md). Sightings of several robots
are folded in one robot after another, which merges their duplicates by assignment rather
than by a bare distance threshold. Tracks closer than ``merge_distance`` (two robots cannot
overlap) are merged. An unmatched sighting starts a tentative track; it is reported once it
has ``confirm_hits`` updates.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.worldmodel.tracks_reference``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from omnisoccer.net.messages import Opponents
from omnisoccer.worldmodel.assignment import assign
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


_FIELDS = ("ids", "pos", "vel", "vel_smooth", "p", "hits", "t_seen")


def track_rules(params: TrackParams) -> tuple:
    """The parameters as the compiled kernels take them, one tuple: ``(q, gate, speed_max,
    lowpass, init_vs, timeout, merge_distance, confirm_hits, max_tracks, tau)`` with ``q`` the
    acceleration noise's variance (m^2/s^4) and ``init_vs`` a new track's velocity variance
    (m^2/s^2), the others :class:`TrackParams`' (``lowpass`` its ``velocity_lowpass``, ``tau``
    its ``confidence_tau``); floats but the two counts (ints), so that every tracker's tuple
    has the one type a kernel is compiled for."""
    p = params
    return (
        float(p.accel_sigma**2),
        float(p.gate),
        float(p.speed_max),
        float(p.velocity_lowpass),
        float(p.init_vel_sigma**2),
        float(p.timeout),
        float(p.merge_distance),
        int(p.confirm_hits),
        int(p.max_tracks),
        float(p.confidence_tau),
    )


_BIG = 1e6  # cost of a gated-out pair (finite: the assignment needs finite costs)


#: The confidence a track needs to be reported (``ObstacleTracker.objects``).
REPORT_CONFIDENCE = 0.2


class ObstacleTracker:
    """Tracks of point obstacles in the field frame.

    ``ids`` (n,), ``pos`` / ``vel`` / ``vel_smooth`` (n, 2) (m, m/s, FCS), ``p`` (n, 3) per-axis
    covariance ``[p00, p01, p11]``, ``hits`` (n,) and ``t_seen`` (n,) (s) are views of the live
    rows of preallocated buffers (read them, do not keep them across updates).

    Args:
        params: tracker parameters.
    """

    def __init__(self, params: TrackParams = TrackParams()) -> None:
        self.params = params
        self.rules = track_rules(params)
        self.t: float | None = None
        self._next_id = 0
        self._n = 0
        self._alloc(max(16, 2 * params.max_tracks))

    def __len__(self) -> int:
        return self._n

    @property
    def next_id(self) -> int:
        """The id the next new track gets."""
        return self._next_id

    # ------------------------------------------------------------ state (views)
    @property
    def ids(self) -> NDArray[np.int64]:
        return self._ids[: self._n]

    @property
    def pos(self) -> NDArray[np.float64]:
        return self._pos[: self._n]

    @property
    def vel(self) -> NDArray[np.float64]:
        return self._vel[: self._n]

    @property
    def vel_smooth(self) -> NDArray[np.float64]:
        return self._vel_smooth[: self._n]

    @property
    def p(self) -> NDArray[np.float64]:
        return self._p[: self._n]

    @property
    def hits(self) -> NDArray[np.int64]:
        return self._hits[: self._n]

    @property
    def t_seen(self) -> NDArray[np.float64]:
        return self._t_seen[: self._n]

    # ------------------------------------------------------------ verbs
    def predict(self, t: float) -> None:
        """Propagate every track to ``t`` (s); earlier times are ignored."""
        if self.t is None:
            self.t = t
            return
        dt = t - self.t
        if dt <= 0:
            return
        _predict(self._pos, self._vel, self._p, self._n, dt, self.params.accel_sigma**2)
        self.t = t

    def update(
        self,
        t: float,
        z: ArrayLike,
        sigma: ArrayLike,
        known: ArrayLike | None = None,
        known_var: ArrayLike | None = None,
        may_be_known: ArrayLike | None = None,
    ) -> NDArray[np.int64]:
        """Fold in one robot's sightings of one frame (:meth:`update_frames` of one frame).

        ``known`` objects (teammates, from their own reports) compete with the tracks in the
        same assignment; a sighting assigned to one is consumed and tracks nothing, so an
        opponent beside an unseen teammate still goes to its own track.

        Args:
            t: capture time (s).
            z: (k, 2) positions (m, FCS).
            sigma: (k,) isotropic 1-sigma errors (m), or one for all.
            known: (q, 2) positions of known non-track objects at ``t``, default none.
            known_var: (q,) their position variances (m^2).
            may_be_known: (k,) False for sightings that cannot be a known object (e.g. an
                opponent's marker was seen), default all True.

        Returns:
            (k,) the track id each sighting went to (new tracks included), -2 if consumed by
            a known object.
        """
        z = np.ascontiguousarray(z, float).reshape(-1, 2)
        k = len(z)
        sigma = np.asarray(sigma, float)
        if sigma.ndim == 0:
            sigma = np.full(k, float(sigma))
        elif sigma.shape != (k,):
            raise TrackerError(f"ObstacleTracker.update: {sigma.shape} sigmas for {k} sightings")
        if known is None:
            kp, kv = np.zeros((0, 2)), np.zeros(0)
        else:
            kp = np.ascontiguousarray(known, float).reshape(-1, 2)
            kv = np.ascontiguousarray(known_var, float).reshape(-1)
        sigma = np.ascontiguousarray(sigma)
        mk = (
            np.ones(k, np.bool_)
            if may_be_known is None
            else np.ascontiguousarray(may_be_known, np.bool_)
        )
        return self.update_frames(
            np.array([float(t)]), np.array([0, k]), z, sigma, mk, kp, kv, np.array([0, len(kp)])
        )

    def update_frames(
        self,
        t: NDArray[np.float64],
        first: NDArray[np.int64],
        z: NDArray[np.float64],
        sigma: NDArray[np.float64],
        may_be_known: NDArray[np.bool_],
        known: NDArray[np.float64],
        known_var: NDArray[np.float64],
        known_first: NDArray[np.int64],
    ) -> NDArray[np.int64]:
        """Fold in ``m`` robot frames, one after another, each as :meth:`update` does (its
        sightings assigned jointly to its known objects and the tracks).

        The arrays go to the compiled kernel as they are: C-contiguous, of the dtypes below
        (as ``admissible_obstacles`` and ``KnownRobots.at_frames`` return them); another
        layout or dtype compiles another variant of the kernel.

        Frame ``f``'s sightings are rows ``first[f]:first[f + 1]`` of the per-sighting
        arrays, its known objects rows ``known_first[f]:known_first[f + 1]`` of the known
        ones; a frame without sightings only predicts the tracks to its time.

        Args:
            t: (m,) capture time of each frame (s), in the order to fold them in.
            first: (m + 1,) where each frame's sightings start, then their total ``k``.
            z: (k, 2) positions (m, FCS).
            sigma: (k,) isotropic 1-sigma errors (m).
            may_be_known: (k,) False for sightings that cannot be a known object.
            known: (q, 2) positions of known non-track objects (m, FCS) at their frame's time.
            known_var: (q,) their position variances (m^2).
            known_first: (m + 1,) where each frame's known objects start, then ``q``.

        Returns:
            (k,) the track id each sighting went to, -2 if consumed by a known object.

        Raises:
            TrackerError: non-finite positions or a sigma <= 0 (nothing is changed).
        """
        k = len(z)
        self.reserve(k)
        out = np.empty(k, np.int64)
        n, next_id, t_now = _update_frames(
            self.buffers(),
            self._n,
            self._next_id,
            math.nan if self.t is None else self.t,
            t,
            first,
            z,
            sigma,
            may_be_known,
            known,
            known_var,
            known_first,
            self.rules,
            out,
        )
        if n < 0:
            raise TrackerError("ObstacleTracker.update: non-finite positions or sigma <= 0")
        self.set_state(n, next_id, t_now)
        return out

    def reserve(self, k: int) -> None:
        """Room in the buffers for ``k`` tracks more than there are (before a kernel that
        may start that many updates them in place)."""
        if self._n + k > len(self._ids):
            self._grow(self._n + k)

    def buffers(self) -> tuple[NDArray, ...]:
        """The preallocated buffers ``(ids, pos, vel, vel_smooth, p, hits, t_seen)`` (live
        rows first), one tuple for a compiled kernel that updates the tracks in place (with
        :attr:`rules`, the tracker's parameters as the kernels take them); it then hands
        back the new state with :meth:`set_state`."""
        return (
            self._ids,
            self._pos,
            self._vel,
            self._vel_smooth,
            self._p,
            self._hits,
            self._t_seen,
        )

    def set_state(self, n: int, next_id: int, t: float) -> None:
        """After a kernel updated :meth:`buffers`: ``n`` live rows, the next track id and the
        tracker's time ``t`` (s; NaN: none yet)."""
        self._n, self._next_id = n, next_id
        self.t = None if math.isnan(t) else t

    def prune(self, t: float) -> None:
        """Drop timed-out tracks, merge duplicates and keep at most ``max_tracks`` confirmed.

        Of each pair closer than ``merge_distance`` the one with fewer hits is merged into the
        other (hits summed, latest sighting time kept)."""
        self._n = _prune(self.buffers(), self._n, float(t), self.rules)

    def exclude(self, points: ArrayLike, radius: float) -> None:
        """Drop tracks within ``radius`` (m) of any of ``points`` (k, 2): places known to be
        taken by something else (a teammate), where no obstacle of this kind can be."""
        pts = np.ascontiguousarray(points, float).reshape(-1, 2)
        if self._n and len(pts):
            self._n = _exclude(self.buffers(), self._n, pts, float(radius))

    def objects(self, t: float, min_confidence: float = REPORT_CONFIDENCE) -> Opponents:
        """Confirmed tracks at least ``min_confidence`` confident, predicted to ``t`` (s), as
        a table, most confident first."""
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        return opponents_table(
            _report(self.buffers(), self._n, float(t), dt, self.rules, min_confidence)
        )

    # ------------------------------------------------------------ internals
    def _alloc(self, cap: int) -> None:
        self._ids = np.zeros(cap, np.int64)
        self._pos = np.zeros((cap, 2))
        self._vel = np.zeros((cap, 2))
        self._vel_smooth = np.zeros((cap, 2))
        self._p = np.zeros((cap, 3))
        self._hits = np.zeros(cap, np.int64)
        self._t_seen = np.zeros(cap)

    def _grow(self, need: int) -> None:
        old = {name: getattr(self, name).copy() for name in _FIELDS}
        self._alloc(max(need, 2 * len(self._ids)))
        for name, a in old.items():
            getattr(self, "_" + name)[: len(a)] = a


@njit(cache=True)
def _predict(pos, vel, p, n, dt, q):  # pragma: no cover - compiled
    """x = F x;  P = F P F' + Q,  F = [[1, dt], [0, 1]],  Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]."""
    for j in range(n):
        pos[j, 0] += dt * vel[j, 0]
        pos[j, 1] += dt * vel[j, 1]
        p00, p01, p11 = p[j, 0], p[j, 1], p[j, 2]
        p[j, 0] = p00 + 2 * dt * p01 + dt * dt * p11 + q * dt**3 / 3
        p[j, 1] = p01 + dt * p11 + q * dt * dt / 2
        p[j, 2] = p11 + q * dt


@njit(cache=True)
def _assign_update(
    bufs, n, next_id, dt, kp, kv, mk, z, sigma, t, rules, out
):  # pragma: no cover - compiled
    """One frame: predict by ``dt``, assign sightings ``z`` jointly to the known objects (rows
    ``0..nq-1``) and the tracks (rows ``nq..nq+n-1``) on the gated squared Mahalanobis distance,
    update the matched tracks, spawn tracks for the rest. Fills ``out`` (see ``update``);
    returns the new track count (the inputs are checked by ``_update_frames``)."""
    ids, pos, vel, vel_smooth, p, hits, t_seen = bufs
    q, gate, speed_max, lowpass, init_vs, _, _, _, _, _ = rules
    k = z.shape[0]
    if dt > 0:
        _predict(pos, vel, p, n, dt, q)
    nq = kp.shape[0]
    out[:] = -1
    if k == 0:
        return n
    if nq + n:
        cost = np.empty((nq + n, k))
        for r in range(nq + n):
            if r < nq:
                rx, ry, rv = kp[r, 0], kp[r, 1], kv[r]
            else:
                rx, ry, rv = pos[r - nq, 0], pos[r - nq, 1], p[r - nq, 0]
            for c in range(k):
                dx, dy = rx - z[c, 0], ry - z[c, 1]
                m2 = (dx * dx + dy * dy) / (rv + sigma[c] * sigma[c])
                ok = m2 <= gate and (r >= nq or mk[c])
                cost[r, c] = m2 if ok else _BIG
        col = assign(cost)
        for r in range(nq + n):
            c = col[r]
            if c < 0 or cost[r, c] >= _BIG:
                continue
            if r < nq:
                out[c] = -2
                continue
            j = r - nq
            out[c] = ids[j]
            # S = p00 + r;  K = [p00, p01] / S;  x += K (z - x);  P = (I - K H) P
            p00, p01, p11 = p[j, 0], p[j, 1], p[j, 2]
            s = p00 + sigma[c] * sigma[c]
            k0, k1 = p00 / s, p01 / s
            ix, iy = z[c, 0] - pos[j, 0], z[c, 1] - pos[j, 1]
            pos[j, 0] += k0 * ix
            pos[j, 1] += k0 * iy
            vx, vy = vel[j, 0] + k1 * ix, vel[j, 1] + k1 * iy
            sp = math.sqrt(vx * vx + vy * vy)
            if sp > speed_max:  # |v| <= speed_max
                vx, vy = vx * speed_max / sp, vy * speed_max / sp
            vel[j, 0], vel[j, 1] = vx, vy
            vel_smooth[j, 0] = (1 - lowpass) * vel_smooth[j, 0] + lowpass * vx
            vel_smooth[j, 1] = (1 - lowpass) * vel_smooth[j, 1] + lowpass * vy
            p[j, 0], p[j, 1], p[j, 2] = (1 - k0) * p00, (1 - k0) * p01, p11 - k1 * p01
            hits[j] += 1
            if t > t_seen[j]:
                t_seen[j] = t
    for c in range(k):  # unmatched sightings start tentative tracks
        if out[c] != -1:
            continue
        ids[n] = next_id
        out[c] = next_id
        next_id += 1
        pos[n, 0], pos[n, 1] = z[c, 0], z[c, 1]
        vel[n, 0] = vel[n, 1] = vel_smooth[n, 0] = vel_smooth[n, 1] = 0.0
        p[n, 0], p[n, 1], p[n, 2] = sigma[c] * sigma[c], 0.0, init_vs
        hits[n] = 1
        t_seen[n] = t
        n += 1
    return n


@njit(cache=True)
def _update_frames(
    bufs, n, next_id, t_now, t, first, z, sigma, mk, kp, kv, kfirst, rules, out
):  # pragma: no cover - compiled
    """``_assign_update`` frame after frame, the tracker's time ``t_now`` (NaN: none yet)
    moving on to each; returns the new ``(track count, next id, time)``, or a count of -1
    for non-finite input (then nothing has changed)."""
    for c in range(z.shape[0]):
        if not (np.isfinite(z[c, 0]) and np.isfinite(z[c, 1]) and sigma[c] > 0):
            return -1, next_id, t_now
    for f in range(t.shape[0]):
        tf = t[f]
        dt = 0.0 if np.isnan(t_now) or tf <= t_now else tf - t_now
        a, b, ka, kb = first[f], first[f + 1], kfirst[f], kfirst[f + 1]
        m = _assign_update(
            bufs,
            n,
            next_id,
            dt,
            kp[ka:kb],
            kv[ka:kb],
            mk[a:b],
            z[a:b],
            sigma[a:b],
            tf,
            rules,
            out[a:b],
        )
        next_id += m - n
        n = m
        if np.isnan(t_now) or tf > t_now:
            t_now = tf
    return n, next_id, t_now


@njit(cache=True)
def _confidence(hits, t_seen, t, confirm_hits, tau):  # pragma: no cover - compiled
    """A track's confidence at ``t`` (s): ``min(1, hits / (2 confirm_hits)) * exp(-age / tau)``
    with ``age = max(0, t - t_seen)`` (s): it grows with the sightings and decays with the time
    since the last one."""
    return min(1.0, hits / (2.0 * confirm_hits)) * math.exp(-max(0.0, t - t_seen) / tau)


def opponents_table(report: tuple) -> Opponents:
    """The table of a report ``(ids, pos, vel, sigma, conf, finite)`` that ``_report`` just
    made."""
    ids, pos, vel, sigma, conf, finite = report
    # The kernel's fresh arrays: the table keeps them. Checked finite in the kernel: only the
    # table's other rules are checked here; else the constructor's checks (Opponents.owned).
    table = Opponents._sealed_arrays if finite else Opponents.owned
    return table(track=ids, pos_fcs=pos, vel_fcs=vel, sigma=sigma, confidence=conf)


@njit(cache=True)
def _report(bufs, n, t, dt, rules, min_confidence):  # pragma: no cover - compiled
    """The confirmed tracks at least ``min_confidence`` confident at ``t`` (s), most confident
    first (ties by row): their ids, positions predicted ``dt`` (s) on, low-passed
    velocities, sigmas and confidences (at most 1), the arrays fresh, and whether every
    value of those four float arrays is finite."""
    ids, pos, vel, vel_smooth, p, hits, t_seen = bufs
    _, _, _, _, _, _, _, confirm_hits, _, tau = rules
    rows = np.empty(n, np.int64)
    conf = np.empty(n)
    m = 0
    for i in range(n):
        if hits[i] < confirm_hits:
            continue
        c = _confidence(hits[i], t_seen[i], t, confirm_hits, tau)
        if c >= min_confidence:
            rows[m], conf[m] = i, c
            m += 1
    order = np.argsort(-conf[:m], kind="mergesort")  # stable: equal confidences by row
    rows, conf = rows[:m][order], np.minimum(1.0, conf[:m][order])
    out_pos, out_vel, sigma = np.empty((m, 2)), np.empty((m, 2)), np.empty(m)
    for r in range(m):
        i = rows[r]
        out_pos[r, 0] = pos[i, 0] + dt * vel[i, 0]
        out_pos[r, 1] = pos[i, 1] + dt * vel[i, 1]
        out_vel[r, 0], out_vel[r, 1] = vel_smooth[i, 0], vel_smooth[i, 1]
        sigma[r] = math.sqrt(p[i, 0])
    total = 0.0  # finite iff every value is (barring overflow: then the table's own checks)
    for r in range(m):
        total += out_pos[r, 0] + out_pos[r, 1] + out_vel[r, 0] + out_vel[r, 1]
        total += sigma[r] + conf[r]
    return ids[rows], out_pos, out_vel, sigma, conf, math.isfinite(total)


@njit(cache=True)
def _compact(bufs, n, keep):  # pragma: no cover - compiled
    """Move the kept rows to the front, in order; returns their count."""
    ids, pos, vel, vel_smooth, p, hits, t_seen = bufs
    m = 0
    for j in range(n):
        if not keep[j]:
            continue
        if m != j:
            ids[m], hits[m], t_seen[m] = ids[j], hits[j], t_seen[j]
            pos[m, :] = pos[j, :]
            vel[m, :] = vel[j, :]
            vel_smooth[m, :] = vel_smooth[j, :]
            p[m, :] = p[j, :]
        m += 1
    return m


@njit(cache=True)
def _prune(bufs, n, t, rules):  # pragma: no cover - compiled
    """:meth:`ObstacleTracker.prune` at ``t`` (s) on the buffers; returns the track count."""
    pos, hits, t_seen = bufs[1], bufs[5], bufs[6]
    _, _, _, _, _, timeout, merge_distance, confirm_hits, max_tracks, tau = rules
    keep = np.empty(n, np.bool_)
    for j in range(n):
        keep[j] = (t - t_seen[j]) <= timeout
    n = _compact(bufs, n, keep)
    # merge the younger of each close pair into the older one (fewer hits -> dropped)
    keep[:n] = True
    merged = False
    md2 = merge_distance * merge_distance
    for i in range(n):
        for j in range(i + 1, n):
            dx, dy = pos[i, 0] - pos[j, 0], pos[i, 1] - pos[j, 1]
            if dx * dx + dy * dy < md2 and keep[i] and keep[j]:
                drop = j if hits[i] >= hits[j] else i
                stay = i + j - drop
                hits[stay] += hits[drop]
                t_seen[stay] = max(t_seen[stay], t_seen[drop])
                keep[drop] = False
                merged = True
    if merged:
        n = _compact(bufs, n, keep)
    n_conf = 0
    for j in range(n):
        if hits[j] >= confirm_hits:
            n_conf += 1
    if n_conf <= max_tracks:
        return n
    # keep the max_tracks most confident confirmed tracks, and every tentative one
    score = np.empty(n)
    for j in range(n):
        if hits[j] >= confirm_hits:
            score[j] = -_confidence(hits[j], t_seen[j], t, confirm_hits, tau)
        else:
            score[j] = 0.0
    order = np.argsort(score, kind="mergesort")
    keep[:n] = False
    for r in range(n):
        j = order[r]
        keep[j] = r < max_tracks or hits[j] < confirm_hits
    return _compact(bufs, n, keep)


@njit(cache=True)
def _exclude(bufs, n, pts, radius):  # pragma: no cover - compiled
    pos = bufs[1]
    keep = np.ones(n, np.bool_)
    r2 = radius * radius
    for j in range(n):
        for i in range(pts.shape[0]):
            dx, dy = pos[j, 0] - pts[i, 0], pos[j, 1] - pts[i, 1]
            if dx * dx + dy * dy <= r2:
                keep[j] = False
                break
    return _compact(bufs, n, keep)
