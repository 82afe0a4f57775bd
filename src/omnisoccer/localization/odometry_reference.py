"""Readable twins of the compiled kernels in :mod:`omnisoccer.localization.odometry`.

Each function here computes what its kernel computes, with matrices, so a reader can check the
direct method of the module doc; the kernels stay the ones that run. ``tests/localization/
test_odometry_reference.py`` checks that both agree.

Twins: ``_max_speed`` :func:`max_speed_reference`; ``_direct`` :func:`direct_reference`;
``_direct_rows`` :func:`direct_rows_reference`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def _wrap(a: float) -> float:
    """Angle ``a`` (rad) wrapped into (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


def max_speed_reference(
    rim: NDArray[np.float64], prev_rim: NDArray[np.float64], dt: float
) -> float:
    """``max_i |rim_i - prev_rim_i| / dt``: the fastest rim speed (m/s) over ``dt`` (s)
    (0 for no wheels)."""
    return float(np.max(np.abs(rim - prev_rim) / dt, initial=0.0))


def direct_reference(
    rim: NDArray[np.float64],
    prev_rim: NDArray[np.float64],
    rim0: NDArray[np.float64],
    theta0: float,
    pose: NDArray[np.float64],
    inv: NDArray[np.float64],
    rel_noise: float,
    q_tick: float,
    dt: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]:
    """One step of the direct method, rim distances ``rim`` (n,) (m) after ``prev_rim``, with
    ``W+ = inv`` (3, n):

    - heading from the totals: ``theta = wrap(theta_0 + W+[2] . (s - s_0))``,
      ``dtheta = wrap(theta - theta_prev)``;
    - increment ``delta = (R(dtheta / 2) W+[:2] ds, dtheta)`` with ``ds = s - s_prev``, in
      the previous pose's frame; new pose ``(p + R(theta_prev) delta_xy, theta)``;
    - covariance ``J diag(var) J'``, ``J = R3(dtheta / 2) W+`` (``R3`` rotates x, y and keeps
      theta), ``var_i = (rel_noise |ds_i|)^2 + q_tick^2 / 6`` (rolling noise and the
      quantisation of a tick of ``q_tick`` m).

    Returns:
        (new pose (3,), delta (3,), cov (3, 3), :func:`max_speed_reference`).
    """
    theta = _wrap(theta0 + inv[2] @ (rim - rim0))
    dtheta = _wrap(theta - pose[2])
    ds = rim - prev_rim
    c, s = np.cos(dtheta / 2), np.sin(dtheta / 2)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    j = rot @ inv
    delta = np.append(j[:2] @ ds, dtheta)
    cp, sp = np.cos(pose[2]), np.sin(pose[2])
    new_pose = np.array(
        [
            pose[0] + cp * delta[0] - sp * delta[1],
            pose[1] + sp * delta[0] + cp * delta[1],
            theta,
        ]
    )
    var = (rel_noise * np.abs(ds)) ** 2 + q_tick * q_tick / 6.0
    return new_pose, delta, (j * var) @ j.T, max_speed_reference(rim, prev_rim, dt)


def direct_rows_reference(
    rim: NDArray[np.float64],
    prev_rim: NDArray[np.float64],
    rim0: NDArray[np.float64],
    theta0: NDArray[np.float64],
    pose: NDArray[np.float64],
    inv: NDArray[np.float64],
    rel_noise: NDArray[np.float64],
    q_tick: NDArray[np.float64],
    dt: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`direct_reference` of ``k`` robots, row ``r`` of every argument robot ``r``'s
    (``rim`` (k, n), ``inv`` (k, 3, n), the rest (k,) or (k, 3)): the rows are independent.

    Returns:
        (new poses (k, 3), deltas (k, 3), covs (k, 3, 3), max speeds (k,)).
    """
    rows = [
        direct_reference(
            rim[r],
            prev_rim[r],
            rim0[r],
            float(theta0[r]),
            pose[r],
            inv[r],
            float(rel_noise[r]),
            float(q_tick[r]),
            float(dt[r]),
        )
        for r in range(len(rim))
    ]
    return tuple(np.array([row[j] for row in rows]) for j in range(4))  # type: ignore[return-value]
