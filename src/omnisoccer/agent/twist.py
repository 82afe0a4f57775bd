"""The robots' own velocity from their free-wheel encoders, for the controllers' derivative term.

Per sensor frame of robot ``i``: rim distances (m) since its last frame over the frame interval
give rim speeds, the kinematics give the body twist (RCS), the heading estimate rotates it into
the field frame, and a first-order low-pass with time constant ``tau`` (s) smooths
quantisation::

    twist_fcs <- twist_fcs + (dt / (tau + dt)) (R(theta) W^+ (d_rim / dt) - twist_fcs)

One :class:`TwistEstimator` keeps this state for ``n`` robots as arrays and updates the rows of
one instant in one compiled call (:func:`_twist_rows`); a robot alone is the case ``n = 1``
(:meth:`TwistEstimator.update`, one frame, the same kernel). :func:`twist_step` is the
formula in NumPy, the kernel's readable twin. The rows are independent: a batch update gives
each row the numbers its own update would, to the bit (``W^+`` is applied by ``np.dot``,
the BLAS matrix-vector product NumPy's ``ndarray.dot`` makes, inside the kernel too).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.hal.frames import SensorFrame
from omnisoccer.localization.odometry import EncoderWheels

MIN_DT_S = 1e-6  # a frame this close to a row's last one (s) updates nothing but the row's time


def twist_step(
    twist_fcs: NDArray[np.float64],
    dt: NDArray[np.float64],
    d_rim: NDArray[np.float64],
    inverse: NDArray[np.float64],
    heading: Sequence[float],
    tau: float,
) -> NDArray[np.float64]:
    """One low-pass step of ``k`` robots (the module's formula; the readable twin of
    :func:`_twist_rows`).

    Args:
        twist_fcs: (k, 3) the previous twists ``[vx, vy, omega]`` (m/s, rad/s, FCS).
        dt: (k,) the frame intervals (s), each > 0.
        d_rim: (k, m) rim distances rolled over the intervals (m).
        inverse: (3, m) or (k, 3, m) the kinematics' pseudo-inverse ``W^+`` (rim speeds to
            the body twist, RCS).
        heading: (k,) heading estimates (rad, FCS).
        tau: the low-pass time constant (s).

    Returns:
        (k, 3) the new twists (m/s, rad/s, FCS), a new array.
    """
    rates = d_rim / dt[:, None]
    # W^+ rates per row: a stacked matmul runs one BLAS matrix-vector product per row.
    body = np.matmul(inverse, rates[:, :, None])[:, :, 0]
    u, v, w = body[:, 0], body[:, 1], body[:, 2]
    c = np.array([math.cos(h) for h in heading])
    s = np.array([math.sin(h) for h in heading])
    a = dt / (tau + dt)
    vx, vy, om = twist_fcs[:, 0], twist_fcs[:, 1], twist_fcs[:, 2]
    out = np.empty_like(twist_fcs)
    out[:, 0] = vx + a * (c * u - s * v - vx)
    out[:, 1] = vy + a * (s * u + c * v - vy)
    out[:, 2] = om + a * (w - om)
    return out


@numba.njit(cache=True)
def _twist_rows(
    t, ticks, robots, rows, heading, twists, t_last, rim_last, q, inverse, tau, out
):  # pragma: no cover - compiled
    """:func:`twist_step` of the rows ``rows`` in one call, with their bookkeeping.

    Row ``rows[k]`` takes the counts ``ticks[robots[k], :m]`` sampled at ``t`` (s) and the
    heading ``heading[k]`` (rad, FCS): its rim distances ``counts * q[row]`` (m); if ``t`` is
    more than :data:`MIN_DT_S` after its last frame ``t_last[row]`` (never for NaN: no frame
    yet), its twist takes one low-pass step with the rim distances since then. ``t_last`` and
    ``rim_last`` (n, m) are updated in place; the twists are written into ``out`` (n, 3), the
    caller's new array (the other rows copied; a compiled call boxes every array it
    returns). ``inverse`` (n, 3, m) is every row's ``W^+``, ``tau`` (s) the low-pass time
    constant.
    """
    out[:, :] = twists
    m = rim_last.shape[1]
    rim = np.empty(m)
    rates = np.empty(m)
    for k in range(rows.shape[0]):
        r, i = rows[k], robots[k]
        for j in range(m):
            rim[j] = ticks[i, j] * q[r]
        dt = t - t_last[r]
        if dt > MIN_DT_S:
            for j in range(m):
                rates[j] = (rim[j] - rim_last[r, j]) / dt
            body = np.dot(inverse[r], rates)  # BLAS, as ndarray.dot
            u, v, w = body[0], body[1], body[2]
            c, s = math.cos(heading[k]), math.sin(heading[k])
            a = dt / (tau + dt)
            vx, vy, om = twists[r, 0], twists[r, 1], twists[r, 2]
            out[r, 0] = vx + a * (c * u - s * v - vx)
            out[r, 1] = vy + a * (s * u + c * v - vy)
            out[r, 2] = om + a * (w - om)
        t_last[r] = t
        for j in range(m):
            rim_last[r, j] = rim[j]


# Row 0 / counts row 0: a single robot's update. (Writable, as the batch's index arrays are, so
# both calls share one compiled signature; the kernel only reads it.)
_ROW0 = np.zeros(1, np.int64)


class TwistEstimator:
    """Low-passed body velocity in the field frame from encoder frames, of ``n`` robots with
    the same number of encoder wheels.

    Args:
        wheels: the encoder set to use (free wheels on omni3), one for all rows or one per row.
        tau: low-pass time constant (s).
        n: number of robots (rows); with a sequence of ``wheels``, its length.

    Attributes:
        twists_fcs: (n, 3) every row's twist ``[vx, vy, omega]`` (m/s, rad/s, FCS). Each
            update makes a new array (an array handed out is never changed afterwards).
    """

    def __init__(
        self,
        wheels: EncoderWheels | Sequence[EncoderWheels],
        tau: float = 0.02,
        n: int | None = None,
    ) -> None:
        sets = [wheels] * (n or 1) if isinstance(wheels, EncoderWheels) else list(wheels)
        if n is not None and len(sets) != n:
            raise ValueError(f"twist estimator: {len(sets)} wheel sets for {n} robots")
        m = sets[0].n
        if any(w.n != m for w in sets):
            raise ValueError("twist estimator: the robots' encoder sets differ in size")
        self.wheels = sets[0]
        self.wheel_sets = sets
        self.tau = float(tau)
        self.n, self.n_wheels = len(sets), m
        self.free = [w.source == "free" for w in sets]
        # (n,) rim distance of one count (m); (n, 3, m) rim speeds -> twist_rcs per row.
        self._metres_per_tick = np.array([w.metres_per_tick for w in sets], float)
        self._inverse = np.ascontiguousarray(np.stack([w.geometry.inverse for w in sets]))
        self.twists_fcs = np.zeros((self.n, 3))
        self._t = np.full(self.n, np.nan)  # time of each row's last frame (s); NaN: none yet
        self._rim = np.zeros((self.n, m))  # each row's rim distances then (m)
        self._all_rows = np.arange(self.n, dtype=np.int64)

    @property
    def twist_fcs(self) -> NDArray[np.float64]:
        """(3,) the twist of a single robot (row 0; m/s, rad/s, FCS)."""
        return self.twists_fcs[0]

    def update(self, frame: SensorFrame, heading: float) -> NDArray[np.float64]:
        """Fold in one frame of a single robot (already validated by localization); returns
        its (3,) twist, FCS."""
        self._update_row(frame, heading, _ROW0)
        return self.twist_fcs

    def _update_row(self, frame: SensorFrame, heading: float, row: NDArray[np.int64]) -> None:
        """Fold ``frame`` into the one row ``row`` (1,)."""
        ticks = frame.free_ticks if self.free[int(row[0])] else frame.drive_ticks
        out = np.empty_like(self.twists_fcs)
        _twist_rows(
            float(frame.t),
            np.asarray(ticks)[None, :],
            _ROW0,
            row,
            np.array((float(heading),)),
            self.twists_fcs,
            self._t,
            self._rim,
            self._metres_per_tick,
            self._inverse,
            self.tau,
            out,
        )
        self.twists_fcs = out

    def update_rows(
        self,
        t: float,
        ticks: ArrayLike,
        heading: ArrayLike,
        rows: ArrayLike | None = None,
        robots: ArrayLike | None = None,
    ) -> None:
        """Fold in one frame per row of ``rows`` (default all, in order), all sampled at
        ``t``, in one compiled call.

        Args:
            t: the frames' time (s).
            ticks: (k, m) the rows' encoder counts of this wheel set, or with ``robots`` an
                (N, W >= m) array of which row ``robots[j]`` (first ``m`` columns) is the
                counts of ``rows[j]``.
            heading: (k,) the rows' heading estimates (rad, FCS).
            rows: (k,) the row indices, distinct (None: all ``n`` rows).
            robots: (k,) the rows of ``ticks`` to read (None: ``0..k-1``).
        """
        sel = self._all_rows if rows is None else np.asarray(rows, dtype=np.int64)
        src = np.arange(len(sel), dtype=np.int64) if robots is None else robots
        out = np.empty_like(self.twists_fcs)
        _twist_rows(
            float(t),
            np.asarray(ticks),
            np.asarray(src, dtype=np.int64),
            sel,
            np.asarray(heading, dtype=float),
            self.twists_fcs,
            self._t,
            self._rim,
            self._metres_per_tick,
            self._inverse,
            self.tau,
            out,
        )
        self.twists_fcs = out

    @classmethod
    def sharing(cls, estimators: Sequence[TwistEstimator | TwistRow]) -> TwistEstimator:
        """One estimator whose rows start as ``estimators`` (single robots: estimators of one
        robot or rows of another shared one; of one wheel count, source and ``tau``) are now:
        for several robots in one process, one update per tick instead of one per robot;
        :meth:`row` gives each robot's view of its row.

        Raises:
            ValueError: an estimator of several robots, or of another wheel set size, source
                or time constant.
        """
        parts = []  # (estimator, row) of each
        for e in estimators:
            if isinstance(e, TwistRow):
                parts.append((e.batch, e.row))
            elif e.n != 1:
                raise ValueError(f"sharing: a twist estimator of {e.n} robots, need 1 each")
            else:
                parts.append((e, 0))
        keys = {(b.n_wheels, b.free[k], b.tau) for b, k in parts}
        if len(keys) != 1:
            raise ValueError("sharing: the twist estimators differ in wheels or tau")
        batch = cls([b.wheel_sets[k] for b, k in parts], parts[0][0].tau)
        batch.twists_fcs = np.array([b.twists_fcs[k] for b, k in parts])
        batch._t = np.array([b._t[k] for b, k in parts])
        batch._rim = np.array([b._rim[k] for b, k in parts])
        return batch

    def row(self, k: int) -> TwistRow:
        """Robot ``k``'s view of its row: a single robot's estimator (``twist_fcs``,
        ``update``) whose state is this one's row ``k``."""
        return TwistRow(self, k)


class TwistRow:
    """One robot's :class:`TwistEstimator` interface on its row of a shared one
    (:meth:`TwistEstimator.row`): ``update`` updates the row alone, ``twist_fcs`` reads it.

    Args:
        batch: the shared estimator.
        row: the robot's row in it.
    """

    __slots__ = ("_rows", "batch", "row")

    def __init__(self, batch: TwistEstimator, row: int) -> None:
        self.batch, self.row = batch, row
        self._rows = np.array([row], np.int64)

    @property
    def twist_fcs(self) -> NDArray[np.float64]:
        """(3,) the robot's twist (m/s, rad/s, FCS)."""
        return self.batch.twists_fcs[self.row]

    def update(self, frame: SensorFrame, heading: float) -> NDArray[np.float64]:
        """:meth:`TwistEstimator.update` on this row."""
        self.batch._update_row(frame, heading, self._rows)
        return self.twist_fcs
