"""Field-line matching after Lauer, Lange and Riedmiller, "Calculating the perfect match"
(RoboCup 2005, LNAI 4020).

The camera reports white line points ``q_i`` (m, RCS). A pose ``(x, y, phi)`` maps them to the
field, ``p_i = (x, y) + R(phi) q_i``, and the fit error is::

    E(x, y, phi) = sum_i w_i (1 - c^2 / (c^2 + d_i^2)),     d_i = D(p_i)

with ``D`` the distance to the nearest line centre, precomputed once per field on a grid
(:class:`DistanceMap`, values from :meth:`FieldGeometry.distance_to_lines`, bilinear in between)
and ``c`` ~ 0.25 m ("2c is about the largest usual error"): points far from every line saturate
at ``w_i`` and cannot drag the fit. The gradient is analytic (chain rule through the bilinear
map)::

    dE/dd_i = w_i 2 c^2 d_i / (c^2 + d_i^2)^2
    dp_i/dphi = R'(phi) q_i

and ``E`` is minimised by RPROP: each coordinate has its own step (initially 40 mm, 40 mm,
0.1 rad), grown x1.2 while its gradient keeps its sign and halved when it flips; the move is
``-sign(g) step`` (iRPROP-, the gradient is forgotten after a flip). 10 iterations, 20 with
few points.

*Variance from curvature.* Near the optimum ``rho(d) ~ d^2 / c^2``, so for line points with
noise ``sigma_p`` the negative log-likelihood is ``E c^2 / (2 sigma_p^2)`` and the covariance
of the fit is ``(2 sigma_p^2 / c^2) H^-1`` with ``H`` the Hessian of ``E`` (central differences
of the gradient). Eigenvalues of ``H`` are floored, so a direction the lines do not constrain
(only parallel lines seen) gets a large variance instead of a singular matrix.

*Far points.* Each point carries a weight ``w_i`` below 1 the farther it is, by the distance
law of its error (:func:`~omnisoccer.localization.line_noise.line_point_weights`): far points
pull the fit less, and ``H`` shrinks with the weights, so a fit on far points only gets the
larger covariance it deserves. Errors that do not average out over the points (a tilted
mirror reads every far point short) add ``systematic_m^2 n / sum(w)`` to both position
variances: the systematic error of a weight-1 point, scaled up as the fix's points lie
farther.

The inner loops are compiled with numba (one call per fit). The gradient, evaluated about
fifty times per frame (RPROP's steps and the Hessian's differences), works on the points as two
contiguous columns and splits its point loop so that the compiler vectorises the arithmetic
(:func:`_grad_cols`); per point the operations and the order of the sums are those of one
loop, so the floats are the same.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.localization.line_matching_reference``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import FieldConfig
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.kernel_args import kernel_array
from omnisoccer.localization.validation import all_finite, check_points


@dataclass(frozen=True)
class DistanceMap:
    """Distance (m) to the nearest field line on a regular grid over the field and its border.

    Attributes:
        grid: (ny, nx) distances (m); ``grid[j, i]`` is at ``(x0 + i res, y0 + j res)``.
        x0: x of column 0 (m, FCS).
        y0: y of row 0 (m, FCS).
        resolution: cell size (m).
    """

    grid: NDArray[np.float64] = field(repr=False)
    x0: float
    y0: float
    resolution: float

    @classmethod
    def from_field(
        cls, geometry: FieldGeometry, resolution: float = 0.04, margin: float = 1.5
    ) -> DistanceMap:
        """Sample ``geometry.distance_to_lines`` every ``resolution`` m out to ``margin`` m
        beyond the outer lines."""
        if not resolution > 0:
            raise ValueError(f"distance map resolution must be > 0 m, got {resolution}")
        hx, hy = geometry.half_length + margin, geometry.half_width + margin
        xs = np.arange(-hx, hx + resolution / 2, resolution)
        ys = np.arange(-hy, hy + resolution / 2, resolution)
        grid = np.empty((len(ys), len(xs)))
        rows = max(1, 20000 // len(xs))  # chunks of ~20k points keep the temporaries small
        for j0 in range(0, len(ys), rows):
            yy = ys[j0 : j0 + rows]
            pts = np.stack(np.broadcast_arrays(xs[None, :], yy[:, None]), axis=-1)
            grid[j0 : j0 + rows] = geometry.distance_to_lines(pts)
        return cls(np.ascontiguousarray(grid), float(xs[0]), float(ys[0]), float(resolution))

    def distance(self, points_fcs: ArrayLike) -> NDArray[np.float64]:
        """Interpolated distance (m) at field points (k, 2)."""
        p = np.asarray(points_fcs, dtype=float).reshape(-1, 2)
        out = np.empty(len(p))
        _distances(self.grid, self.x0, self.y0, 1.0 / self.resolution, p, out)
        return out


@functools.lru_cache(maxsize=4)
def distance_map_for(config: FieldConfig, resolution: float = 0.04) -> DistanceMap:
    """The (cached) distance map of a field preset."""
    return DistanceMap.from_field(FieldGeometry(config), resolution)


@dataclass(frozen=True)
class LineMatchParams:
    """Settings of the matcher (defaults from Lauer et al. 2005).

    Attributes:
        c: width of the error kernel (m).
        steps: initial RPROP steps (m, m, rad).
        max_steps: largest RPROP steps (m, m, rad).
        iterations: RPROP iterations with many points.
        iterations_few: with fewer than ``few_points`` points.
        few_points: see ``iterations_few``.
        max_points: at most this many points are used (evenly subsampled).
        point_sigma: line-point noise, 1 sigma (m), for the covariance.
        cov_inflation: factor on the covariance for correlated errors (camera tilt, mirror).
        max_std: (m, m, rad) largest standard deviation reported along any direction.
        systematic_m: position error (m, 1 sigma) of a weight-1 point that does not average
            out over the points; see the module docs (0: white noise only).
    """

    c: float = 0.25
    steps: tuple[float, float, float] = (0.04, 0.04, 0.1)
    max_steps: tuple[float, float, float] = (0.5, 0.5, 0.4)
    iterations: int = 10
    iterations_few: int = 20
    few_points: int = 30
    max_points: int = 100
    point_sigma: float = 0.06
    cov_inflation: float = 3.0
    max_std: tuple[float, float, float] = (2.0, 2.0, 0.5)
    systematic_m: float = 0.0


@dataclass(frozen=True)
class LineMatch:
    """A line-matching fix.

    Attributes:
        pose: (3,) ``[x, y, theta]`` (m, rad, FCS).
        cov: (3, 3) covariance from the curvature (m^2, rad^2).
        error: ``E / sum(w)``, the mean kernel error in [0, 1).
        inlier_fraction: share of points within ``c`` of a line at the fit.
        n_points: points used.
    """

    pose: NDArray[np.float64]
    cov: NDArray[np.float64]
    error: float
    inlier_fraction: float
    n_points: int


# ------------------------------------------------------------------ compiled kernels
@numba.njit(cache=True)
def _lookup(grid, x0, y0, inv_res, wx, wy):  # pragma: no cover - compiled
    ny, nx = grid.shape
    gx = (wx - x0) * inv_res
    gy = (wy - y0) * inv_res
    i = int(np.floor(gx))
    j = int(np.floor(gy))
    i = min(max(i, 0), nx - 2)
    j = min(max(j, 0), ny - 2)
    fx = min(max(gx - i, 0.0), 1.0)
    fy = min(max(gy - j, 0.0), 1.0)
    d00, d10 = grid[j, i], grid[j, i + 1]
    d01, d11 = grid[j + 1, i], grid[j + 1, i + 1]
    d = (d00 * (1 - fx) + d10 * fx) * (1 - fy) + (d01 * (1 - fx) + d11 * fx) * fy
    ddx = ((d10 - d00) * (1 - fy) + (d11 - d01) * fy) * inv_res
    ddy = ((d01 - d00) * (1 - fx) + (d11 - d10) * fx) * inv_res
    return d, ddx, ddy


@numba.njit(cache=True)
def _distances(grid, x0, y0, inv_res, pts, out):  # pragma: no cover - compiled
    for k in range(pts.shape[0]):
        out[k] = _lookup(grid, x0, y0, inv_res, pts[k, 0], pts[k, 1])[0]


@numba.njit(cache=True)
def _error_grad(
    grid, x0, y0, inv_res, q, w, x, y, phi, c2, grad, with_error, c_in
):  # pragma: no cover
    """The gradient of E at ``(x, y, phi)`` into ``grad`` (3,); with ``with_error`` also E and
    the number of points within ``c_in`` (m) of a line, else (0, 0): the RPROP steps and the
    Hessian need only the gradient, and E's division per point is a third of the work.
    :func:`_grad_cols` on the points' columns (RPROP and the Hessian make them once per fit)."""
    qx, qy, work = _columns(q)
    return _grad_cols(grid, x0, y0, inv_res, qx, qy, w, x, y, phi, c2, grad, with_error, c_in, work)


@numba.njit(cache=True)
def _columns(q):  # pragma: no cover - compiled
    """The points (k, 2) as two contiguous columns (k,) and :func:`_grad_cols`' work array."""
    n = q.shape[0]
    qx, qy = np.empty(n), np.empty(n)
    for k in range(n):
        qx[k], qy[k] = q[k, 0], q[k, 1]
    return qx, qy, np.empty((_WORK_ROWS, n))


_WORK_ROWS = 12  # rows of _grad_cols' work array


@numba.njit(cache=True, error_model="numpy")
def _grad_cols(
    grid, x0, y0, inv_res, qx, qy, w, x, y, phi, c2, grad, with_error, c_in, work
):  # pragma: no cover
    """:func:`_error_grad` for points given as columns ``qx``, ``qy`` (k,), with a work array
    (12, k): per point the same operations in the same order, so the same floats.

    The point loop is split in four: the points moved to grid coordinates and floored, their
    cells clamped and looked up (the grid's four corners copied out), each point's terms
    (in-cell fractions, bilinear distance, its gradient, the kernel's derivative), and the
    sums in point order. Contiguous columns and no running sum in the first and third loops
    let the compiler use vector instructions there. The divisor ``c^2 + d^2`` is positive
    (``c > 0``): the numpy error model only drops the division's zero check.
    """
    ny, nx = grid.shape
    n = qx.shape[0]
    cs, sn = np.cos(phi), np.sin(phi)
    gxs, gys, fxs, fys = work[0], work[1], work[2], work[3]
    d00s, d10s, d01s, d11s = work[4], work[5], work[6], work[7]
    t0s, t1s, t2s, ds = work[8], work[9], work[10], work[11]
    for k in range(n):
        wx = x + cs * qx[k] - sn * qy[k]
        wy = y + sn * qx[k] + cs * qy[k]
        gx = (wx - x0) * inv_res
        gy = (wy - y0) * inv_res
        gxs[k], gys[k] = gx, gy
        fxs[k], fys[k] = np.floor(gx), np.floor(gy)
    for k in range(n):
        i = min(max(int(fxs[k]), 0), nx - 2)
        j = min(max(int(fys[k]), 0), ny - 2)
        fxs[k], fys[k] = i, j  # the cell, exactly as a float: gx - i subtracts float(i)
        d00s[k], d10s[k] = grid[j, i], grid[j, i + 1]
        d01s[k], d11s[k] = grid[j + 1, i], grid[j + 1, i + 1]
    for k in range(n):
        fx = min(max(gxs[k] - fxs[k], 0.0), 1.0)
        fy = min(max(gys[k] - fys[k], 0.0), 1.0)
        d00, d10, d01, d11 = d00s[k], d10s[k], d01s[k], d11s[k]
        d = (d00 * (1 - fx) + d10 * fx) * (1 - fy) + (d01 * (1 - fx) + d11 * fx) * fy
        ddx = ((d10 - d00) * (1 - fy) + (d11 - d01) * fy) * inv_res
        ddy = ((d01 - d00) * (1 - fx) + (d11 - d10) * fx) * inv_res
        den = c2 + d * d
        de = w[k] * 2.0 * c2 * d / (den * den)
        px, py = qx[k], qy[k]
        t0s[k] = de * ddx
        t1s[k] = de * ddy
        t2s[k] = de * (ddx * (-sn * px - cs * py) + ddy * (cs * px - sn * py))
        ds[k] = d
    g0, g1, g2 = 0.0, 0.0, 0.0
    for k in range(n):
        g0 += t0s[k]
        g1 += t1s[k]
        g2 += t2s[k]
    grad[0], grad[1], grad[2] = g0, g1, g2
    e = 0.0
    n_in = 0
    if with_error:
        for k in range(n):
            d = ds[k]
            e += w[k] * d * d / (c2 + d * d)
            n_in += d < c_in
    return e, n_in


@numba.njit(cache=True)
def _rprop(
    grid, x0, y0, inv_res, q, w, pose, c2, steps0, max_steps, iters, c_in
):  # pragma: no cover
    """RPROP from ``pose``; returns the pose, E there and the points within ``c_in`` (m)."""
    qx, qy, work = _columns(q)
    p = pose.copy()
    step = steps0.copy()
    g = np.zeros(3)
    g_prev = np.zeros(3)
    for _ in range(iters):
        _grad_cols(grid, x0, y0, inv_res, qx, qy, w, p[0], p[1], p[2], c2, g, False, c_in, work)
        for a in range(3):
            s = g[a] * g_prev[a]
            if s > 0:
                step[a] = min(step[a] * 1.2, max_steps[a])
            elif s < 0:
                step[a] = max(step[a] * 0.5, 1e-5)
                g[a] = 0.0
            if g[a] > 0:
                p[a] -= step[a]
            elif g[a] < 0:
                p[a] += step[a]
            g_prev[a] = g[a]
    e, n_in = _grad_cols(
        grid, x0, y0, inv_res, qx, qy, w, p[0], p[1], p[2], c2, g, True, c_in, work
    )
    return p, e, n_in


@numba.njit(cache=True)
def _hessian(grid, x0, y0, inv_res, q, w, pose, c2, h):  # pragma: no cover - compiled
    qx, qy, work = _columns(q)
    hess = np.zeros((3, 3))
    gp = np.zeros(3)
    gm = np.zeros(3)
    for a in range(3):
        pp = pose.copy()
        pm = pose.copy()
        pp[a] += h[a]
        pm[a] -= h[a]
        _grad_cols(grid, x0, y0, inv_res, qx, qy, w, pp[0], pp[1], pp[2], c2, gp, False, 0.0, work)
        _grad_cols(grid, x0, y0, inv_res, qx, qy, w, pm[0], pm[1], pm[2], c2, gm, False, 0.0, work)
        for b in range(3):
            hess[a, b] = (gp[b] - gm[b]) / (2.0 * h[a])
    return 0.5 * (hess + hess.T)


@numba.njit(cache=True)
def batch_errors(grid, x0, y0, inv_res, q, w, poses, c2):  # pragma: no cover - compiled
    """Mean kernel error (m,) of points ``q`` (k, 2) at each of ``poses`` (m, 3)."""
    out = np.empty(poses.shape[0])
    wsum = w.sum()
    for m in range(poses.shape[0]):
        cs, sn = np.cos(poses[m, 2]), np.sin(poses[m, 2])
        e = 0.0
        for k in range(q.shape[0]):
            wx = poses[m, 0] + cs * q[k, 0] - sn * q[k, 1]
            wy = poses[m, 1] + sn * q[k, 0] + cs * q[k, 1]
            d = _lookup(grid, x0, y0, inv_res, wx, wy)[0]
            e += w[k] * d * d / (c2 + d * d)
        out[m] = e / wsum
    return out


@numba.njit(cache=True)
def _cov_from_hessian(hess, k, scale):  # pragma: no cover - compiled
    """``(2 sigma_p^2 / c^2) H^-1`` with eigenvalues floored at ``k`` after scaling the
    coordinates by ``scale`` (3,) (see :func:`covariance_from_hessian`)."""
    hs = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            hs[a, b] = hess[a, b] * (scale[a] * scale[b])
    vals, vecs = np.linalg.eigh(0.5 * (hs + hs.T))
    vals = np.maximum(vals, k)  # at most max_std along any direction
    cov_s = (vecs / vals) @ vecs.T * k
    cov = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            cov[a, b] = cov_s[a, b] * (scale[a] * scale[b])
    return cov


@numba.njit(cache=True)
def _fit(
    grid,
    x0,
    y0,
    inv_res,
    q_all,
    w_all,
    max_points,
    pose0,
    c,
    steps0,
    max_steps,
    iters,
    h,
    k,
    scale,
    sys_var,
):  # pragma: no cover
    """One whole fit: at most ``max_points`` of the points (evenly subsampled), RPROP from
    ``pose0``, the curvature covariance plus ``sys_var n / sum(w)`` (m^2) on both position
    variances, and the inlier share.

    Returns (pose (3,), cov (3, 3), mean kernel error, inlier fraction, points used).
    """
    q, w = _fit_points(q_all, w_all, max_points)
    c2 = c * c
    pose, e, n_in = _rprop(grid, x0, y0, inv_res, q, w, pose0, c2, steps0, max_steps, iters, c)
    return _fit_finish(grid, x0, y0, inv_res, q, w, pose, e, n_in, c2, h, k, scale, sys_var)


@numba.njit(cache=True)
def _fit_points(q_all, w_all, max_points):  # pragma: no cover - compiled
    """At most ``max_points`` of the points (k, 2) and their weights (k,), evenly subsampled."""
    if q_all.shape[0] > max_points:
        idx = _subsample_index(q_all.shape[0], max_points)
        q, w = np.empty((max_points, 2)), np.empty(max_points)
        for j in range(max_points):
            q[j, 0], q[j, 1], w[j] = q_all[idx[j], 0], q_all[idx[j], 1], w_all[idx[j]]
    else:
        q, w = np.ascontiguousarray(q_all), np.ascontiguousarray(w_all)
    return q, w


@numba.njit(cache=True)
def _fit_finish(
    grid, x0, y0, inv_res, q, w, pose, e, n_in, c2, h, k, scale, sys_var
):  # pragma: no cover
    """The end of :func:`_fit` after RPROP: the covariance at ``pose``, the heading wrapped."""
    cov = _cov_from_hessian(_hessian(grid, x0, y0, inv_res, q, w, pose, c2, h), k, scale)
    if sys_var > 0.0:
        extra = sys_var * q.shape[0] / max(w.sum(), 1e-12)
        cov[0, 0] += extra
        cov[1, 1] += extra
    pose[2] = np.arctan2(np.sin(pose[2]), np.cos(pose[2]))
    return pose, cov, e / w.sum(), n_in / q.shape[0], q.shape[0]


# ------------------------------------------------------------------ public functions
def subsample(points_rcs: NDArray[np.float64], max_points: int) -> NDArray[np.float64]:
    """At most ``max_points`` of ``points_rcs`` (k, 2), evenly spread over the input order."""
    if len(points_rcs) <= max_points:
        return np.ascontiguousarray(points_rcs)
    return points_rcs[_subsample_index(len(points_rcs), max_points)]


@numba.njit(cache=True)
def _subsample_index(n, m):  # pragma: no cover - compiled
    """Indices (m,) of ``m`` of ``n`` points evenly spread over the input order:
    ``np.linspace(0, n - 1, m).round()``, with the same arithmetic."""
    idx = np.empty(m, dtype=np.int64)
    if m == 1:
        idx[0] = 0
        return idx
    step = (n - 1) / (m - 1)
    for i in range(m - 1):
        idx[i] = np.int64(np.rint(i * step))
    idx[m - 1] = n - 1
    return idx


def _kernel_constants(params: LineMatchParams) -> tuple[NDArray, NDArray, NDArray, float]:
    """The arrays and the eigenvalue floor :func:`_fit` needs, made once per settings object
    (looked up by identity: hashing the frozen settings costs more than the fit's set-up)."""
    hit = _CONSTANTS.get(id(params))
    if hit is None or hit[0] is not params:
        if len(_CONSTANTS) > 64:
            _CONSTANTS.clear()
        k = params.cov_inflation * 2.0 * params.point_sigma**2 / params.c**2
        steps, max_steps = np.array(params.steps, float), np.array(params.max_steps, float)
        hit = (params, (steps, max_steps, np.array(params.max_std, float), k))
        _CONSTANTS[id(params)] = hit
    return hit[1]


_CONSTANTS: dict[int, tuple[LineMatchParams, tuple[NDArray, NDArray, NDArray, float]]] = {}
_HESSIAN_STEPS = np.array([0.01, 0.01, 0.005])  # central-difference steps (m, m, rad)


def _weights(q: NDArray[np.float64], weights: ArrayLike | None) -> NDArray[np.float64]:
    if weights is None:
        return np.ones(len(q))
    w = np.asarray(weights, dtype=float)
    if w.shape != (len(q),) or not all_finite(w) or np.any(w < 0):
        raise ValueError(f"line-point weights must be {len(q)} finite numbers >= 0")
    return np.ascontiguousarray(w)


def match_lines(
    points_rcs: ArrayLike,
    initial_pose: ArrayLike,
    dmap: DistanceMap,
    params: LineMatchParams = LineMatchParams(),
    weights: ArrayLike | None = None,
    iterations: int | None = None,
) -> LineMatch:
    """Fit a pose to line points by RPROP, starting at ``initial_pose``.

    Args:
        points_rcs: (k, 2) line points in the robot frame (m), k >= 3.
        initial_pose: (3,) start ``[x, y, theta]`` (m, rad, FCS), e.g. the predicted pose.
        dmap: the field's distance map.
        params: matcher settings.
        weights: (k,) per-point weights (default 1).
        iterations: override the RPROP iteration count.

    Returns:
        The fit, with its curvature covariance.

    Raises:
        LocalizationInputError: malformed points (NaN, wrong shape).
        ValueError: fewer than 3 points, or bad weights.
    """
    q = check_points(points_rcs, "line matching", "line points")
    if len(q) < 3:
        raise ValueError(f"line matching needs at least 3 points, got {len(q)}")
    return match_checked(q, _weights(q, weights), initial_pose, dmap, params, iterations)


def match_checked(
    q: NDArray[np.float64],
    w: NDArray[np.float64],
    initial_pose: ArrayLike,
    dmap: DistanceMap,
    params: LineMatchParams = LineMatchParams(),
    iterations: int | None = None,
) -> LineMatch:
    """:func:`match_lines` for points (k, 2), k >= 3, and weights (k,) the caller has already
    checked (finite, weights >= 0): the per-frame path of the :class:`Localizer`."""
    n_used = min(len(q), params.max_points)
    n_it = iterations or (
        params.iterations if n_used >= params.few_points else params.iterations_few
    )
    steps, max_steps, scale, k = _kernel_constants(params)
    pose, cov, error, inliers, n = _fit(
        dmap.grid,
        dmap.x0,
        dmap.y0,
        1.0 / dmap.resolution,
        kernel_array(q),
        w,
        params.max_points,
        kernel_array(initial_pose),
        params.c,
        steps,
        max_steps,
        n_it,
        _HESSIAN_STEPS,
        k,
        scale,
        params.systematic_m**2,
    )
    return LineMatch(pose, cov, float(error), float(inliers), n)


def covariance_from_hessian(
    hess: NDArray[np.float64], params: LineMatchParams
) -> NDArray[np.float64]:
    """``(2 sigma_p^2 / c^2) H^-1`` with the eigenvalues of ``H`` floored (see module docs).

    The coordinates are scaled by ``max_std`` before the floor to make them comparable, so no
    direction gets a standard deviation above ``max_std``.
    """
    _, _, scale, k = _kernel_constants(params)
    return _cov_from_hessian(np.ascontiguousarray(hess, dtype=float), k, scale)
