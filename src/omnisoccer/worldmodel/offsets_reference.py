"""Readable twins of the compiled kernels in :mod:`omnisoccer.worldmodel.offsets`.

The kernels update the ball-and-offsets filter in place, element by element; the twins write
the same Kalman steps with matrices, so a reader can check them; the kernels stay the ones that
run. ``tests/worldmodel/test_offsets_reference.py`` checks that both agree.

Twins: ``_predict`` :func:`predict_reference`; ``_correct`` :func:`correct_reference`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from omnisoccer.worldmodel.offsets import _B, _LAM


def predict_reference(
    x: NDArray[np.float64],
    P: NDArray[np.float64],
    var: NDArray[np.float64],
    dt: float,
    q: float,
    phi: float,
    q_lam: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``x' = F x``, ``P' = F P F' + Q`` for the state ``[px, py, vx, vy, lam, offsets...]``
    (n,): ``F`` moves ``p += dt v``, keeps ``lam`` (the pose time-stamp error, s) and scales
    every offset by ``phi``; ``Q`` is white acceleration ``q [[dt^3/3, dt^2/2], [dt^2/2, dt]]``
    per axis, ``q_lam dt`` on ``lam`` and ``(1 - phi^2) var_i`` on offset ``i`` (so its variance
    stays ``var_i``).

    Returns:
        The new ``x`` (n,) and ``P`` (n, n).
    """
    n = len(x)
    F = np.eye(n)
    F[0, 2] = F[1, 3] = dt
    F[_B:, _B:] *= phi
    Q = np.zeros((n, n))
    for a in range(2):
        Q[a, a] = q * dt**3 / 3
        Q[a, a + 2] = Q[a + 2, a] = q * dt * dt / 2
        Q[a + 2, a + 2] = q * dt
    Q[_LAM, _LAM] = q_lam * dt
    Q[_B:, _B:] += np.diag((1.0 - phi * phi) * var[_B:])
    return F @ x, F @ P @ F.T + Q


def correct_reference(
    x: NDArray[np.float64],
    P: NDArray[np.float64],
    j: int,
    z: NDArray[np.float64],
    u: NDArray[np.float64],
    r: float | NDArray[np.float64],
    gate: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """One ball sighting ``z`` (2,) (m) by a robot moving at ``u`` (2,) (m/s) whose offset is
    at rows ``j, j + 1``, with white covariance ``R`` (2, 2) (m^2; a number ``r``: ``r I``):
    the sighting is the ball plus the
    offset minus the robot's motion over the time-stamp error,
    ``H = [[1, 0, 0, 0, -u_x, .., 1, 0, ..], [0, 1, 0, 0, -u_y, .., 0, 1, ..]]``;
    ``S = H P H' + R``, ``e = z - H x``, ``m2 = e' S^-1 e``; if ``m2 <= gate``,
    ``K = P H' S^-1``, ``x += K e``, ``P -= K H P``.

    Returns:
        The new ``x``, ``P`` (unchanged if gated out) and ``m2``.
    """
    n = len(x)
    H = np.zeros((2, n))
    H[0, 0] = H[1, 1] = 1.0
    H[:, _LAM] = -u
    H[0, j] = H[1, j + 1] = 1.0
    S = H @ P @ H.T + (r * np.eye(2) if np.ndim(r) == 0 else np.asarray(r, float))
    e = z - H @ x
    S_inv = np.linalg.inv(S)
    m2 = float(e @ S_inv @ e)
    if m2 > gate:
        return x.copy(), P.copy(), m2
    K = P @ H.T @ S_inv
    return x + K @ e, P - K @ H @ P, m2
