"""Time in the deployed system: the simulator paces simulation time to the wall clock, and
every other process reads simulation time off the messages it receives.

- :class:`Pacer` (simulator): simulation time ``t`` is due at wall time
  ``wall0 + t / speed``; :meth:`Pacer.delay` says how long to sleep (never negative, never a
  busy wait). When the CPU cannot keep up the simulator simply runs late; a backlog of more
  than ``max_lag_s`` wall seconds is forgiven (the schedule restarts from now) so that the
  simulation never bursts to catch up.
- :class:`SimClock` (station): the newest simulation time heard (an observation's capture
  time), extrapolated by the wall time since, at the rate simulation time was seen to advance
  (the nominal ``speed`` until measured). Monotonic.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field


class ClockError(ValueError):
    """A speed factor that is not a positive finite number."""


def _check_speed(speed: float) -> float:
    if not (math.isfinite(speed) and speed > 0):
        raise ClockError(f"speed factor {speed}: must be a positive finite number")
    return float(speed)


@dataclass
class Pacer:
    """Real-time pacing of simulation time.

    Args:
        speed: simulation seconds per wall second (1.0 = real time).
        max_lag_s: forgive a backlog larger than this (wall s).
        clock: wall clock (s), ``time.monotonic`` by default.
    """

    speed: float = 1.0
    max_lag_s: float = 0.25
    clock: Callable[[], float] = time.monotonic
    _wall0: float = field(default=math.nan, init=False)
    _t0: float = field(default=0.0, init=False)
    resyncs: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        self.speed = _check_speed(self.speed)

    def start(self, t: float) -> None:
        """Simulation time ``t`` (s) is now."""
        self._wall0, self._t0 = self.clock(), t

    def delay(self, t: float) -> float:
        """Wall seconds to wait before simulation time ``t`` is due (0 if late)."""
        if math.isnan(self._wall0):
            self.start(t)
        due = self._wall0 + (t - self._t0) / self.speed
        now = self.clock()
        if now - due > self.max_lag_s:
            self.resyncs += 1
            self._wall0, self._t0 = now, t
            return 0.0
        return max(0.0, due - now)


class SimClock:
    """Simulation time estimated from time-stamped messages.

    Args:
        speed: nominal simulation seconds per wall second (used until a rate is measured).
        clock: wall clock (s).
        rate_window_s: wall seconds between rate measurements.
    """

    def __init__(
        self,
        speed: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
        rate_window_s: float = 1.0,
    ) -> None:
        self.rate = _check_speed(speed)
        self.clock = clock
        self.rate_window_s = rate_window_s
        self._ref: tuple[float, float] | None = None  # (sim t, wall)
        self._anchor: tuple[float, float] | None = None
        self._last = -math.inf

    @property
    def started(self) -> bool:
        """True once any time stamp was heard."""
        return self._ref is not None

    def heard(self, t: float) -> None:
        """A message stamped with simulation time ``t`` (s) arrived now."""
        if not math.isfinite(t):
            return
        wall = self.clock()
        if self._ref is None or t > self._ref[0]:
            self._ref = (t, wall)
        if self._anchor is None:
            self._anchor = (t, wall)
        elif wall - self._anchor[1] >= self.rate_window_s:
            dt_sim, dt_wall = t - self._anchor[0], wall - self._anchor[1]
            if dt_sim > 0:
                self.rate = 0.5 * self.rate + 0.5 * dt_sim / dt_wall
            self._anchor = (t, wall)

    def now(self) -> float:
        """The simulation time now (s); -inf before anything was heard."""
        if self._ref is None:
            return -math.inf
        t_ref, wall_ref = self._ref
        est = t_ref + (self.clock() - wall_ref) * self.rate
        self._last = max(self._last, est)
        return self._last

    def wall_until(self, t: float) -> float:
        """Wall seconds until simulation time ``t`` (0 if past or unknown)."""
        now = self.now()
        if not math.isfinite(now):
            return 0.0
        return max(0.0, (t - now) / self.rate)
