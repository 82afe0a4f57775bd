"""Starting formations: where robots stand at kick-off."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.field import FieldGeometry


def kickoff_formation(field: FieldGeometry, teams: ArrayLike) -> NDArray[np.float64]:
    """(N, 3) kick-off poses: each team in its own half (home at -x), facing the other goal.

    The first robot of a team keeps goal; the others stand on an arc outside the centre circle.
    """
    teams = np.asarray(teams)
    poses = np.zeros((len(teams), 3))
    hx, hy = field.half_length, field.half_width
    for team in (0, 1):
        idx = np.flatnonzero(teams == team)
        side = -1.0 if team == 0 else 1.0
        for k, i in enumerate(idx):
            if k == 0:
                x, y = side * (hx - 0.6), 0.0
            else:
                n_field = len(idx) - 1
                frac = (k - 0.5) / n_field - 0.5  # spread in (-0.5, 0.5)
                x = side * (field.config.centre_circle_radius + 0.5 + 0.25 * hx * (k % 2))
                y = frac * 1.4 * hy
            poses[i] = (x, y, 0.0 if team == 0 else np.pi)
    return poses
