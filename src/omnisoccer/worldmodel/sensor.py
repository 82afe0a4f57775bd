"""A robot's sensor model: what it believes one of its camera's sightings is worth.

The robot turns each detection's distance ``d`` (m) into the 1-sigma error of the sighting
along its line of sight (radial, m) and across it (tangential, m), and sends both with the
sighting (``net.messages``: ``COL_SIGMA_RADIAL``, ``COL_SIGMA_TANGENTIAL``); the ground
station and the robot's own world model weigh the sighting with them and never with a noise
model of their own. The numbers are the robot's belief, its own data (a measured calibration
or a published law), never the simulator's truth:

    ball      radial     max(interp(d, ball_sigma_d, ball_sigma_m), 1e-3)
              tangential d ball_bearing_sigma (or interp(d, ball_sigma_d, ball_tangential_m))
              partly hidden (detector confidence < 0.8): both d ball_occluded_rel_sigma
    obstacle  radial     max(interp(d, obstacle_sigma_d, obstacle_sigma_m), 1e-3)
              tangential d obstacle_bearing_sigma (or its ``obstacle_tangential_m`` table)

each at least :data:`MIN_SIGMA_M`. Tables are interpolated linearly and held flat beyond
their ends (``np.interp``). The default (:meth:`SensorModel.shipped`) is the robot's
shipped calibration (``vision/detection-calibration.json``) for the ball, and for an obstacle's
centre :data:`OBSTACLE_SIGMA_FACTOR` times CAMBADA's law in every direction: the
calibration's robot sigma is measured on lone robots, and a tracker must live with what it
leaves out (two robots seen as one, a body half hidden, its centre judged from its visible
edges). A robot takes another through ``AgentParams.sensor`` (:meth:`SensorModel.load`
reads a calibration file, :meth:`SensorModel.from_law` builds one from a published law).

Worked example: CAMBADA's ball law ``sigma = 0.01 d^2 - 0.01 d + 0.039`` m with a 1 deg
bearing sigma (``SensorModel.from_law((0.01, -0.01, 0.039), math.radians(1.0))``) gives a
ball 3.5 m away 12.6 cm along and 6.1 cm across its line of sight.
"""

from __future__ import annotations

import bisect
import dataclasses
import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from omnisoccer.vision.noise import NoiseCalibration

#: The smallest sigma (m) a sighting is given along or across its line of sight.
MIN_SIGMA_M = 1e-4
#: Confidence below which the detector flags a ball as partly hidden (it reports 0.45).
OCCLUDED_CONFIDENCE = 0.8
#: The shipped obstacle belief: this times CAMBADA's ball law (m), along and across.
OBSTACLE_SIGMA_FACTOR = 1.5
CAMBADA_LAW = (0.01, -0.01, 0.039)  # CAMBADA's ball sigma a d^2 + b d + c (m, d in m)


class SensorModelError(ValueError):
    """A sensor model with a malformed table or an out-of-range value; says which and why."""


@dataclass(frozen=True)
class SensorModel:
    """The robot's belief about its camera's sighting errors (m, rad). See the module.

    Attributes:
        ball_sigma_d: distances (m) of the ball's radial sigma table, non-decreasing.
        ball_sigma_m: radial 1-sigma error (m) at each, > 0.
        ball_bearing_sigma: the ball's bearing sigma (rad), >= 0.
        ball_occluded_rel_sigma: a partly hidden ball's sigma per metre of distance, >= 0.
        obstacle_sigma_d: distances (m) of an obstacle centre's radial sigma table.
        obstacle_sigma_m: its radial 1-sigma error (m) at each, > 0.
        obstacle_bearing_sigma: an obstacle's bearing sigma (rad), >= 0.
        ball_tangential_m: the ball's tangential sigma (m) at each of ``ball_sigma_d``, in
            place of ``d ball_bearing_sigma``; empty (the default): from the bearing sigma.
        obstacle_tangential_m: the same for an obstacle, on ``obstacle_sigma_d``.
        source: where the numbers come from (a file, a law), for the record.
    """

    ball_sigma_d: tuple[float, ...]
    ball_sigma_m: tuple[float, ...]
    ball_bearing_sigma: float
    ball_occluded_rel_sigma: float
    obstacle_sigma_d: tuple[float, ...]
    obstacle_sigma_m: tuple[float, ...]
    obstacle_bearing_sigma: float
    ball_tangential_m: tuple[float, ...] = ()
    obstacle_tangential_m: tuple[float, ...] = ()
    source: str = ""

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "source":
                continue
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            ok = all(isinstance(x, int | float) and math.isfinite(x) for x in vals)
            if not ok or min(vals, default=0.0) < 0:
                raise SensorModelError(f"SensorModel.{f.name} = {v!r}: must be finite numbers >= 0")
        for d, y in (("ball_sigma_d", "ball_sigma_m"), ("obstacle_sigma_d", "obstacle_sigma_m")):
            xs, ys = getattr(self, d), getattr(self, y)
            if not xs or len(xs) != len(ys):
                raise SensorModelError(
                    f"SensorModel.{d} ({len(xs)} values) and .{y} ({len(ys)}): need equal, "
                    "non-empty tables"
                )
            if any(b < a for a, b in itertools.pairwise(xs)):
                raise SensorModelError(f"SensorModel.{d} = {xs!r}: must not decrease")
            if min(ys) <= 0:
                raise SensorModelError(f"SensorModel.{y} = {ys!r}: sigmas must be > 0")
        for d, y in (
            ("ball_sigma_d", "ball_tangential_m"),
            ("obstacle_sigma_d", "obstacle_tangential_m"),
        ):
            xs, ys = getattr(self, d), getattr(self, y)
            if ys and (len(ys) != len(xs) or min(ys) <= 0):
                raise SensorModelError(
                    f"SensorModel.{y} = {ys!r}: empty, or one sigma > 0 per .{d} ({len(xs)})"
                )

    # ------------------------------------------------------------ builders
    @classmethod
    def from_calibration(cls, cal: NoiseCalibration) -> SensorModel:
        """The sensor model of a measured detection-noise calibration (its ball sigma table,
        bearing and partly-hidden sigmas; its robot sigma table and bearing for obstacles)."""
        return cls(
            ball_sigma_d=tuple(float(x) for x in cal.ball_sigma_d),
            ball_sigma_m=tuple(float(x) for x in cal.ball_sigma_m),
            ball_bearing_sigma=float(cal.ball_bearing_sigma),
            ball_occluded_rel_sigma=float(cal.ball_occluded_rel_sigma),
            obstacle_sigma_d=tuple(float(x) for x in cal.robot_sigma_d),
            obstacle_sigma_m=tuple(float(x) for x in cal.robot_sigma_m),
            obstacle_bearing_sigma=float(cal.robot_bearing_sigma),
            source=cal.source or "calibration",
        )

    @classmethod
    def load(cls, path: str | Path | None = None) -> SensorModel:
        """The sensor model of a calibration file (``omnisoccer vision calibrate``'s JSON;
        default: the shipped one). Raises ``vision.noise.CalibrationError`` for a missing
        or malformed file."""
        return cls.from_calibration(NoiseCalibration.load(path))

    @classmethod
    @functools.cache
    def shipped(cls) -> SensorModel:
        """The robot's shipped belief (read once): the shipped calibration for the ball,
        :data:`OBSTACLE_SIGMA_FACTOR` times CAMBADA's law along and across for an obstacle's
        centre (see the module)."""
        cal = cls.load()
        law = cls.from_law(CAMBADA_LAW, 0.0)
        d = law.ball_sigma_d
        s = tuple(OBSTACLE_SIGMA_FACTOR * x for x in law.ball_sigma_m)
        return dataclasses.replace(
            cal,
            obstacle_sigma_d=d,
            obstacle_sigma_m=s,
            obstacle_tangential_m=s,
            source=f"{cal.source}; obstacles {OBSTACLE_SIGMA_FACTOR} x CAMBADA",
        )

    @classmethod
    def from_law(
        cls,
        radial: Sequence[float],
        bearing_sigma: float,
        occluded_rel_sigma: float | None = None,
        obstacle_radial: Sequence[float] | None = None,
        obstacle_bearing_sigma: float | None = None,
        d_max: float = 12.0,
        step: float = 0.25,
    ) -> SensorModel:
        """A sensor model from polynomial laws ``sigma(d)`` (m), their coefficients highest
        power first as ``np.polyval`` takes them (``(a, b, c)``: ``a d^2 + b d + c``),
        tabulated every ``step`` (m) up to ``d_max`` (m).

        Args:
            radial: the ball's radial law's coefficients, highest power first.
            bearing_sigma: the ball's bearing sigma (rad).
            occluded_rel_sigma: a partly hidden ball's sigma per metre (default: the law's
                relative sigma at 4 m, ``sigma(4) / 4``).
            obstacle_radial: an obstacle's radial law (default: the ball's times 1.5).
            obstacle_bearing_sigma: an obstacle's bearing sigma (default: the ball's).
            d_max: the tables' last distance (m).
            step: their spacing (m).
        """
        d = np.arange(0.0, d_max + step / 2, step)
        ball = np.polyval(np.asarray(radial, float), d)
        obst = (
            1.5 * ball
            if obstacle_radial is None
            else np.polyval(np.asarray(obstacle_radial, float), d)
        )
        rel = float(np.interp(4.0, d, ball)) / 4.0 if occluded_rel_sigma is None else None
        table = tuple(d.tolist())
        return cls(
            ball_sigma_d=table,
            ball_sigma_m=tuple(np.maximum(ball, 1e-3).tolist()),
            ball_bearing_sigma=float(bearing_sigma),
            ball_occluded_rel_sigma=float(occluded_rel_sigma if rel is None else rel),
            obstacle_sigma_d=table,
            obstacle_sigma_m=tuple(np.maximum(obst, 1e-3).tolist()),
            obstacle_bearing_sigma=float(
                bearing_sigma if obstacle_bearing_sigma is None else obstacle_bearing_sigma
            ),
            source=f"law radial {tuple(radial)}, bearing {bearing_sigma:.4g} rad",
        )

    # ------------------------------------------------------------ lookups
    @functools.cached_property
    def _ball_lookup(self) -> _Lookup:
        return _Lookup.of(self.ball_sigma_d, self.ball_sigma_m, self.ball_tangential_m)

    @functools.cached_property
    def _obstacle_lookup(self) -> _Lookup:
        return _Lookup.of(self.obstacle_sigma_d, self.obstacle_sigma_m, self.obstacle_tangential_m)

    @functools.cached_property
    def tables(self) -> tuple[tuple[NDArray[np.float64], ...], tuple[float, ...]]:
        """The lookups as arrays for a compiled caller (``worldmodel.sightings``): per kind
        (ball, then obstacle) the :class:`_Lookup`'s distances, radial sigmas and slopes,
        tangential sigmas and slopes (empty without a table), ten read-only float64 arrays;
        and ``(ball_bearing_sigma, ball_occluded_rel_sigma, obstacle_bearing_sigma)``."""
        arrays = []
        for lookup in (self._ball_lookup, self._obstacle_lookup):
            for values in lookup:
                a = np.array(values, dtype=np.float64)
                a.setflags(write=False)
                arrays.append(a)
        scalars = (
            self.ball_bearing_sigma,
            self.ball_occluded_rel_sigma,
            self.obstacle_bearing_sigma,
        )
        return tuple(arrays), tuple(float(v) for v in scalars)

    def ball_sigmas(self, d: float, confidence: float = 1.0) -> tuple[float, float]:
        """Radial and tangential 1-sigma errors (m) of a ball sighting at distance ``d`` (m)
        with detector ``confidence``."""
        if confidence < OCCLUDED_CONFIDENCE:
            s = max(d * self.ball_occluded_rel_sigma, MIN_SIGMA_M)
            return s, s
        sr, st = self._ball_lookup.at(d)
        sr = max(sr, 1e-3)
        if st is None:
            st = d * self.ball_bearing_sigma
        return max(sr, MIN_SIGMA_M), max(st, MIN_SIGMA_M)

    def obstacle_sigmas(self, d: float) -> tuple[float, float]:
        """Radial and tangential 1-sigma errors (m) of an obstacle centre seen at ``d`` (m)."""
        sr, st = self._obstacle_lookup.at(d)
        sr = max(sr, 1e-3)
        if st is None:
            st = d * self.obstacle_bearing_sigma
        return max(sr, MIN_SIGMA_M), max(st, MIN_SIGMA_M)


class _Lookup(NamedTuple):
    """A radial sigma table and an optional tangential one on the same distances, with each
    segment's slope worked out once: ``np.interp`` at one distance in Python arithmetic (a
    robot looks up a few values per frame, for which a NumPy or compiled call costs more than
    the sum), both tables from one search, held flat beyond the ends.

    Attributes:
        xs: the distances (m), non-decreasing.
        radial: radial sigmas (m) at ``xs``.
        radial_slope: per segment ``j``, ``(radial[j + 1] - radial[j]) / (xs[j + 1] - xs[j])``
            (0 for a segment of no width, which the search never lands in).
        tangential: tangential sigmas (m) at ``xs``, or empty.
        tangential_slope: the same for ``tangential`` (empty with it).
    """

    xs: tuple[float, ...]
    radial: tuple[float, ...]
    radial_slope: tuple[float, ...]
    tangential: tuple[float, ...]
    tangential_slope: tuple[float, ...]

    @classmethod
    def of(
        cls, xs: tuple[float, ...], radial: tuple[float, ...], tangential: tuple[float, ...]
    ) -> _Lookup:
        def slopes(ys: tuple[float, ...]) -> tuple[float, ...]:
            return tuple(
                (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]) if xs[j + 1] > xs[j] else 0.0
                for j in range(len(ys) - 1)
            )

        return cls(xs, radial, slopes(radial), tangential, slopes(tangential) if tangential else ())

    def at(self, d: float) -> tuple[float, float | None]:
        """The radial and tangential (None without a table) sigma (m) at ``d`` (m):
        ``slope_j (d - xs[j]) + ys[j]`` on the segment ``xs[j] <= d < xs[j + 1]``."""
        xs, ts = self.xs, self.tangential
        if d <= xs[0]:
            return self.radial[0], (ts[0] if ts else None)
        j = bisect.bisect_right(xs, d) - 1
        if j >= len(xs) - 1:
            return self.radial[-1], (ts[-1] if ts else None)
        dx = d - xs[j]
        r = self.radial_slope[j] * dx + self.radial[j]
        return r, (self.tangential_slope[j] * dx + ts[j] if ts else None)
