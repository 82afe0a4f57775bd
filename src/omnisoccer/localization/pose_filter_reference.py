"""Readable twins of the compiled kernels of the robot's pose filter
(:mod:`omnisoccer.localization.pose_filter`).

Each function here computes what its kernel computes, with 3 x 3 matrices and NumPy, as the
filter's module doc writes the maths; the kernels (written out element by element, for speed)
stay the ones that run. The history arrays ``hs``, ``hv``, ``hm`` are laid out as there: row
``k`` is ``hs[k] = (t, dt)``, ``hv[k] = (u, x)``, ``hm[k] = (Q, P)``; row ``lo - 1`` is the base.
``tests/localization/test_pose_filter_reference.py`` checks that both agree.

Twins: ``_predict`` :func:`predict_reference`; ``_correct`` :func:`correct_reference`;
``_predict_push`` :func:`predict_push_reference`; ``_replay`` :func:`replay_reference`;
``_nearest`` :func:`nearest_reference`; ``_motion`` :func:`motion_reference`; ``_cap``
:func:`cap_reference`; ``_inflate`` :func:`inflate_reference`; ``_moved``
:func:`moved_reference`; ``_fixes_at`` :func:`fixes_at_reference`. ``_wrap`` is covered by the
twins that wrap a heading.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _wrap(a: float) -> float:
    """Angle ``a`` (rad) wrapped into (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


def cap_reference(m: Array, factor: float, p_max: Array) -> Array:
    """``factor m`` with each variance capped at ``p_max`` (3,), the correlations kept:
    ``D (factor m) D`` with ``D = diag(sqrt(min(v_i, p_max_i) / max(v_i, 1e-300)))``,
    ``v_i = factor m_ii``."""
    v = np.diag(m) * factor
    d = np.sqrt(np.minimum(v, p_max) / np.maximum(v, 1e-300))
    return m * factor * np.outer(d, d)


def predict_reference(
    x: Array, P: Array, u: Array, Q: Array, dt: float, q_t: Array, p_max: Array
) -> tuple[Array, Array]:
    """One EKF prediction with the odometry increment ``u`` (3,) (RCS of the previous pose)
    and its covariance ``Q`` (3, 3):

    ``x' = x (+) u`` (heading wrapped), ``P' = cap(F P F' + G Q G' + diag(q_t) dt)`` with
    ``F = [[1, 0, -s u_x - c u_y], [0, 1, c u_x - s u_y], [0, 0, 1]]``, ``G = R3(theta)`` and
    ``cap`` :func:`cap_reference` at ``p_max`` (factor 1).
    """
    c, s = np.cos(x[2]), np.sin(x[2])
    F = np.array([[1.0, 0.0, -s * u[0] - c * u[1]], [0.0, 1.0, c * u[0] - s * u[1]], [0, 0, 1]])
    G = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    P_new = cap_reference(F @ P @ F.T + G @ Q @ G.T + np.diag(q_t * dt), 1.0, p_max)
    x_new = np.array([x[0] + c * u[0] - s * u[1], x[1] + s * u[0] + c * u[1], _wrap(x[2] + u[2])])
    return x_new, P_new


def correct_reference(
    x: Array, P: Array, z: Array, R: Array, gate_chi2: float
) -> tuple[bool, float, Array, Array]:
    """One gated pose fix ``z`` (3,) with covariance ``R`` (``H = I``):

    ``y = z - x`` (heading wrapped), ``S = P + R``, ``d2 = y' S^-1 y``; if ``d2 <= gate``:
    ``K = P S^-1``, ``x' = x + K y`` (heading wrapped), ``P' = (I - K) P (I - K)' + K R K'``
    (Joseph form).

    Returns:
        ``(True, d2, x', P')``; ``(True, d2, x, P)`` if gated (or ``S`` singular: d2 NaN);
        ``(False, NaN, x, P)`` if ``z`` or ``R`` is not finite.
    """
    if not (np.isfinite(z).all() and np.isfinite(R).all()):
        return False, np.nan, x, P
    y = z - x
    y[2] = _wrap(y[2])
    S = P + R
    with np.errstate(divide="ignore", invalid="ignore"):
        S_inv = np.linalg.inv(S) if np.linalg.det(S) != 0 else np.full((3, 3), np.nan)
    d2 = float(y @ S_inv @ y)
    if not d2 <= gate_chi2:
        return True, d2, x, P
    K = P @ S_inv
    x_new = x + K @ y
    x_new[2] = _wrap(x_new[2])
    A = np.eye(3) - K
    return True, d2, x_new, A @ P @ A.T + K @ R @ K.T


def predict_push_reference(
    x: Array,
    P: Array,
    u: Array,
    Q: Array,
    dt: float,
    t: float,
    q_t: Array,
    p_max: Array,
    history_s: float,
    hs: Array,
    hv: Array,
    hm: Array,
    lo: int,
    hi: int,
) -> tuple[bool, Array, Array, int, tuple[Array, Array, Array]]:
    """:func:`predict_reference`, remembered in history row ``hi`` (stamp ``t``, interval
    ``dt``, ``u``, the new state, ``Q`` and the new covariance); then ``lo`` moves past the
    rows stamped before ``t - history_s`` (the last of them becomes the base).

    Returns:
        ``(ok, x', P', lo', (hs', hv', hm'))``; not ok, nothing changed, for a non-finite
        ``u`` or ``Q``.
    """
    hs, hv, hm = hs.copy(), hv.copy(), hm.copy()
    if not (np.isfinite(u).all() and np.isfinite(Q).all()):
        return False, x, P, lo, (hs, hv, hm)
    x_new, P_new = predict_reference(x, P, u, Q, dt, q_t, p_max)
    hs[hi] = t, dt
    hv[hi] = u, x_new
    hm[hi] = Q, P_new
    while lo <= hi and hs[lo, 0] < t - history_s:
        lo += 1
    return True, x_new, P_new, lo, (hs, hv, hm)


def replay_reference(
    hs: Array, hv: Array, hm: Array, k: int, hi: int, x: Array, P: Array, q_t: Array, p_max: Array
) -> tuple[Array, Array, tuple[Array, Array]]:
    """The corrected state ``(x, P)`` stored in history row ``k``, then the remembered steps
    ``k + 1 .. hi - 1`` predicted again on top of it (:func:`predict_reference` with their own
    ``u``, ``Q`` and ``dt``), each row's state replaced.

    Returns:
        The newest state and the new ``(hv, hm)``.
    """
    hv, hm = hv.copy(), hm.copy()
    hv[k, 1], hm[k, 1] = x, P
    for j in range(k + 1, hi):
        x, P = predict_reference(x, P, hv[j, 0], hm[j, 0], hs[j, 1], q_t, p_max)
        hv[j, 1], hm[j, 1] = x, P
    return x.copy(), P.copy(), (hv, hm)


def nearest_reference(hs: Array, lo: int, hi: int, t_z: float) -> int:
    """The history row (the base ``lo - 1`` or a step ``lo .. hi - 1``) stamped nearest
    ``t_z`` (s); stamps increase, so the kernel may search from the newest and stop at the
    first row older than ``t_z`` that is no nearer. Of two rows exactly equally near this takes
    the older, the kernel the newer step but the base over a step."""
    rows = np.arange(lo - 1, hi)
    return int(rows[np.argmin(np.abs(hs[rows, 0] - t_z))])


def motion_reference(hs: Array, hv: Array, lo: int, hi: int, t_a: float, t_b: float) -> Array:
    """The composition ``u_1 (+) u_2 (+) ...`` from the zero pose of the increments of the
    steps ``lo .. hi - 1`` stamped in ``(t_a, t_b]`` (s), in order: the robot's motion between
    the two times, in the frame of its pose at ``t_a``."""
    m = np.zeros(3)
    for j in range(lo, hi):
        if t_a < hs[j, 0] <= t_b:
            u = hv[j, 0]
            c, s = np.cos(m[2]), np.sin(m[2])
            m = np.array(
                [m[0] + c * u[0] - s * u[1], m[1] + s * u[0] + c * u[1], _wrap(m[2] + u[2])]
            )
    return m


def inflate_reference(
    hm: Array, lo: int, hi: int, P: Array, factor: float, p_max: Array
) -> tuple[Array, Array]:
    """:func:`cap_reference` (``factor``, ``p_max``) on the state covariances ``hm[lo:hi, 1]``
    and on ``P``. Returns the new ``hm`` and ``P``."""
    hm = hm.copy()
    for k in range(lo, hi):
        hm[k, 1] = cap_reference(hm[k, 1], factor, p_max)
    return hm, cap_reference(P, factor, p_max)


def moved_reference(
    hs: Array, hv: Array, hm: Array, hi: int, k: int, t_z: float, z: Array, r: Array
) -> tuple[Array, Array]:
    """The fix ``z`` (3,) with covariance ``r`` (3, 3), captured at ``t_z`` (s), moved to the
    time ``t_k`` of history row ``k``: the step ``j`` spanning both times (row ``k``'s own if
    ``t_k > t_z``, else the next one, if there is one) is taken as uniform over its interval
    ``dt_j``, so its share ``f = min(|t_k - t_z| / dt_j, 1)`` of ``u_j`` is added to the fix
    (row ahead: ``z (+) f u_j``) or taken back (row behind: from the heading ``z_th - f u_th``,
    position moved by ``-f u_xy``), and ``f G Q_j G^T`` is added to ``r`` (``G`` the rotation
    by the heading the share starts from). Unchanged without such a step."""
    t_k = hs[k, 0]
    if t_k > t_z:
        j, ahead = k, True
    elif t_k < t_z and k + 1 < hi:
        j, ahead = k + 1, False
    else:
        return z.copy(), r.copy()
    if not hs[j, 1] > 0.0:
        return z.copy(), r.copy()
    f = min(abs(t_k - t_z) / hs[j, 1], 1.0)
    u = f * hv[j, 0]
    if ahead:
        th_from, th_to = z[2], z[2] + u[2]
    else:
        th_from = th_to = z[2] - u[2]
        u = -u
    c, s = np.cos(th_from), np.sin(th_from)
    g = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    moved = np.array([z[0] + c * u[0] - s * u[1], z[1] + s * u[0] + c * u[1], _wrap(th_to)])
    return moved, r + f * (g @ hm[j, 0] @ g.T)


def fixes_at_reference(
    hs: Array,
    hv: Array,
    hm: Array,
    hi: int,
    k: int,
    t_z: float,
    zs: Array,
    rs: Array,
    gate_chi2: float,
    q_t: Array,
    p_max: Array,
) -> tuple[list[int], list[float], Array, Array, Array, Array, bool, Array, Array, tuple]:
    """The fixes ``zs`` (n, 3), ``rs`` (n, 3, 3) of one frame captured at ``t_z`` (s) applied
    one after the other at history row ``k``, each first moved there (:func:`moved_reference`)
    and gated against the state the previous left (:func:`correct_reference`); then, if any
    was accepted, the later rows replayed once (:func:`replay_reference`).

    Returns:
        ``(status, d2, x_prior, P_prior, x_post, P_post, changed, x, P, (hv, hm))``: per fix
        0 (not finite), 1 (outlier) or 2 (accepted) and its d2 (NaN if not finite); the state
        before the last finite fix and after the last accepted one (row ``k``'s state if none);
        whether any was accepted; the newest state (row ``k``'s if none) and the history.
    """
    x, p = hv[k, 1].copy(), hm[k, 1].copy()
    status, d2s = [], []
    x_prior, p_prior, x_post, p_post = x.copy(), p.copy(), x.copy(), p.copy()
    for z, r in zip(zs, rs, strict=True):
        z, r = moved_reference(hs, hv, hm, hi, k, t_z, z, r)
        finite, d2, x_new, p_new = correct_reference(x, p, z, r, gate_chi2)
        if not finite:
            status.append(0)
            d2s.append(np.nan)
            continue
        x_prior, p_prior = x.copy(), p.copy()
        x, p = x_new, p_new
        d2s.append(d2)
        if not d2 <= gate_chi2:
            status.append(1)
            continue
        status.append(2)
        x_post, p_post = x.copy(), p.copy()
    changed = 2 in status
    if not changed:
        return status, d2s, x_prior, p_prior, x_post, p_post, False, x, p, (hv, hm)
    x, p, (hv, hm) = replay_reference(hs, hv, hm, k, hi, x, p, q_t, p_max)
    return status, d2s, x_prior, p_prior, x_post, p_post, True, x, p, (hv, hm)
