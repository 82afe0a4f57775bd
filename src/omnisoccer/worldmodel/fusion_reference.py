"""Readable twin of the compiled kernel in :mod:`omnisoccer.worldmodel.fusion`.

:func:`known_at_reference` computes what ``_known_at`` (behind ``KnownRobots.at_frames``)
computes, in NumPy, so a reader can check it; the kernel stays the one that runs.
``tests/worldmodel/test_fusion_reference.py`` checks that both agree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def known_at_reference(
    rows: NDArray[np.float64],
    t: NDArray[np.float64],
    exclude: NDArray[np.float64],
    lag_min: float,
    lag_max: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """The teammates ``rows`` (q, 7) ``[id, t, x, y, vx, vy, var]`` as frame ``f`` sees them at
    ``t[f]`` (s), without robot ``exclude[f]``: position ``(x, y) + (vx, vy) lag`` with
    ``lag = clip(t[f] - t_report, lag_min, lag_max)`` (s), and variance ``var`` (m^2).

    Returns:
        Positions (Q, 2) (m) and variances (Q,) of every frame, frame ``f``'s in rows
        ``first[f]:first[f + 1]``, and ``first`` (m + 1,).
    """
    pos, var, counts = [], [], [0]
    for tf, ex in zip(t, exclude, strict=True):
        mine = rows[rows[:, 0] != ex]
        lag = np.clip(tf - mine[:, 1], lag_min, lag_max)
        pos.append(mine[:, 2:4] + mine[:, 4:6] * lag[:, None])
        var.append(mine[:, 6])
        counts.append(len(mine))
    first = np.cumsum(counts).astype(np.int64)
    return np.concatenate(pos).reshape(-1, 2), np.concatenate(var), first
