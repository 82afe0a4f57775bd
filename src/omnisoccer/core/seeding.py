"""Seeding: every random draw comes from a ``numpy.random.Generator`` handed down from one seed.

A match's streams are named (:func:`match_rngs`): the in-process match, the simulator process
and every robot process split one seed the same way, so robot ``i`` draws the same numbers in
every run mode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Robot ids a match may use (0 .. MAX_ROBOTS - 1): one agent stream each.
MAX_ROBOTS = 64


def make_rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    """A generator from a seed (or the generator itself, passed through)."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def spawn_rngs(rng: np.random.Generator, n: int) -> list[np.random.Generator]:
    """``n`` independent child generators, reproducible from the parent's state."""
    return list(rng.spawn(n))


@dataclass(frozen=True)
class MatchRngs:
    """A match's random streams, each independent of the others.

    Attributes:
        sim: the simulator's (physics noise, kicker spread, encoders).
        sensor: the cameras' (detection model noise).
        agents: (MAX_ROBOTS,) one per robot id: its agent's (localization, control).
    """

    sim: np.random.Generator
    sensor: np.random.Generator
    agents: tuple[np.random.Generator, ...]


def match_rngs(seed: int | np.random.Generator | None) -> MatchRngs:
    """The named streams of a match seeded with ``seed``: children 0 and 1 of the seed's
    generator are ``sim`` and ``sensor``, children ``2 + i`` robot ``i``'s agent."""
    sim, sensor, *agents = spawn_rngs(make_rng(seed), 2 + MAX_ROBOTS)
    return MatchRngs(sim=sim, sensor=sensor, agents=tuple(agents))
