"""The team network's faults for the deployed processes (``--loss``, ``--delay-ms``,
``--jitter-ms``): each station and robot process puts a seeded ``net.FaultInjector`` on its
sending side of the team link (robot <-> station), so both directions see the faults. The HAL
link (simulator <-> robot) stands for the wires inside the robot and is never faulted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omnisoccer.net.faults import FaultConfig, FaultInjector


@dataclass(frozen=True)
class TeamNetFaults:
    """Loss probability (0..1), mean one-way delay and its half-width spread (ms)."""

    loss: float = 0.0
    delay_ms: float = 0.0
    jitter_ms: float = 0.0

    def config(self) -> FaultConfig:
        """The transport's fault parameters (validated there: ``FaultConfigError``)."""
        return FaultConfig(
            loss=self.loss, delay_s=self.delay_ms / 1000.0, jitter_s=self.jitter_ms / 1000.0
        )

    def injector(self, seed: int, stream: int) -> FaultInjector | None:
        """A seeded injector for one process (``stream``: its own sub-seed), None if clean."""
        cfg = self.config()
        if cfg.is_clean:
            return None
        return FaultInjector(cfg, np.random.default_rng([seed, 7919, stream]))
