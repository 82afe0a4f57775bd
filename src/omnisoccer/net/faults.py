"""Seeded fault injection for transports: loss (random and bursty), delay, jitter,
duplication and reordering.

The injector only *plans*: for each packet sent it returns the delays (s) after which copies of
it arrive; an empty plan means the packet is lost, two entries mean it was duplicated. The
transports (``net.transport``) carry out the plan, in simulation time (in-process) or with
``loop.call_later`` (UDP). Reordering follows from jitter and from the extra hold applied with
probability ``reorder``.

Burst loss is a Gilbert-Elliott chain: from the good state a packet enters the bad state with
probability ``burst_enter`` and leaves it with ``burst_exit``; every packet sent in the bad state
is lost (mean burst length ``1 / burst_exit``). Competition Wi-Fi has been reported at
1.4-1.9% loss with bursts of up to 86 packets (docs/references.md, "Networks").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class FaultConfigError(ValueError):
    """A fault parameter is out of its range."""


@dataclass(frozen=True)
class FaultConfig:
    """Fault parameters of one direction of one link.

    Attributes:
        loss: probability that a packet is lost independently (0..1).
        delay_s: mean one-way delay added (s).
        jitter_s: half-width of the uniform delay spread (s): delay in
            ``[delay_s - jitter_s, delay_s + jitter_s]``, clipped at 0.
        duplicate: probability that a packet arrives twice (0..1); the copy gets its own delay.
        reorder: probability that a packet is held back an extra ``reorder_delay_s`` (0..1).
        reorder_delay_s: the extra hold (s).
        burst_enter: per-packet probability of entering a loss burst (0..1).
        burst_exit: per-packet probability of leaving a loss burst (0..1].
    """

    loss: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    reorder_delay_s: float = 0.05
    burst_enter: float = 0.0
    burst_exit: float = 0.5

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder", "burst_enter", "burst_exit"):
            p = getattr(self, name)
            if not (math.isfinite(p) and 0.0 <= p <= 1.0):
                raise FaultConfigError(f"FaultConfig.{name} must be in [0, 1], got {p!r}")
        for name in ("delay_s", "jitter_s", "reorder_delay_s"):
            d = getattr(self, name)
            if not (math.isfinite(d) and d >= 0.0):
                raise FaultConfigError(f"FaultConfig.{name} must be >= 0 s, got {d!r}")
        if self.burst_enter > 0.0 and self.burst_exit == 0.0:
            raise FaultConfigError("FaultConfig.burst_exit must be > 0 when bursts are enabled")

    @property
    def is_clean(self) -> bool:
        """True if this config never changes a packet's fate."""
        return (
            self.loss == 0.0
            and self.delay_s == 0.0
            and self.jitter_s == 0.0
            and self.duplicate == 0.0
            and self.reorder == 0.0
            and self.burst_enter == 0.0
        )


class FaultInjector:
    """Draws each packet's fate from a seeded generator.

    Args:
        config: the fault parameters.
        rng: the generator every draw comes from (deterministic for a seed).

    Attributes:
        sent, lost, duplicated, reordered: counts so far.
    """

    def __init__(self, config: FaultConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._in_burst = False
        self.sent = self.lost = self.duplicated = self.reordered = 0

    def _delay(self, u_jitter: float, held: bool) -> float:
        c = self.config
        d = c.delay_s + c.jitter_s * (2.0 * u_jitter - 1.0) + (c.reorder_delay_s if held else 0.0)
        return max(d, 0.0)

    def plan(self) -> tuple[float, ...]:
        """Delays (s) of the copies of one packet; ``()`` if it is lost."""
        c = self.config
        self.sent += 1
        if c.is_clean:
            return (0.0,)
        u = self._rng.random(6)
        if c.burst_enter > 0.0:
            self._in_burst = (u[0] >= c.burst_exit) if self._in_burst else (u[0] < c.burst_enter)
        if self._in_burst or u[1] < c.loss:
            self.lost += 1
            return ()
        held = bool(u[2] < c.reorder)
        self.reordered += held
        first = self._delay(u[3], held)
        if u[4] < c.duplicate:
            self.duplicated += 1
            return (first, self._delay(u[5], False))
        return (first,)

    def plan_batch(self, n: int) -> np.ndarray:
        """Plans of ``n`` packets at once (vectorised; same statistics as :meth:`plan`).

        Returns:
            (n, 2) delays (s); column 0 is the first copy, column 1 the duplicate; NaN where no
            copy arrives (both NaN = lost).
        """
        c = self.config
        u = self._rng.random((n, 6))
        lost = u[:, 1] < c.loss
        if c.burst_enter > 0.0:  # the Markov chain is sequential; a cheap loop over n
            state = np.empty(n, dtype=bool)
            b = self._in_burst
            for i, x in enumerate(u[:, 0]):
                b = (x >= c.burst_exit) if b else (x < c.burst_enter)
                state[i] = b
            self._in_burst = b
            lost |= state
        held = (u[:, 2] < c.reorder) & ~lost
        base = c.delay_s + c.jitter_s * (2.0 * u[:, [3, 5]] - 1.0)
        base[:, 0] += np.where(held, c.reorder_delay_s, 0.0)
        out = np.maximum(base, 0.0)
        dup = (u[:, 4] < c.duplicate) & ~lost
        out[lost, :] = np.nan
        out[~dup, 1] = np.nan
        self.sent += n
        self.lost += int(lost.sum())
        self.duplicated += int(dup.sum())
        self.reordered += int(held.sum())
        return out
