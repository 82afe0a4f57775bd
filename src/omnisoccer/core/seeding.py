"""Seeding: every random draw comes from a ``numpy.random.Generator`` handed down from one seed."""

from __future__ import annotations

import numpy as np


def make_rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    """A generator from a seed (or the generator itself, passed through)."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def spawn_rngs(rng: np.random.Generator, n: int) -> list[np.random.Generator]:
    """``n`` independent child generators, reproducible from the parent's state."""
    return list(rng.spawn(n))
