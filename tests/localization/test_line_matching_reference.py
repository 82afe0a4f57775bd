"""The compiled line-matching kernels agree with their NumPy twins in
localization/line_matching_reference.py."""

import numba
import numpy as np

from omnisoccer.core.config import load_field
from omnisoccer.localization import LineMatchParams, distance_map_for
from omnisoccer.localization import line_matching as lm
from omnisoccer.localization import line_matching_reference as ref

TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def _scene(rng, k=40):
    dmap = distance_map_for(load_field("msl2024"))
    m = (dmap.grid, dmap.x0, dmap.y0, 1.0 / dmap.resolution)
    q = rng.uniform(-4, 4, (k, 2))
    w = rng.uniform(0.2, 1.0, k)
    pose = np.array([rng.uniform(-6, 6), rng.uniform(-4, 4), rng.uniform(-3, 3)])
    return m, q, w, pose


def test_lookup_and_distances_equal_their_twin_on_and_off_the_grid():
    rng = np.random.default_rng(61)
    m, _, _, _ = _scene(rng)
    pts = rng.uniform(-15, 15, (300, 2))  # some beyond the grid
    want = ref.lookup_reference(*m, pts[:, 0], pts[:, 1])
    for k, (x, y) in enumerate(pts):
        np.testing.assert_allclose(lm._lookup(*m, x, y), [a[k] for a in want], **TIGHT)
    out = np.empty(len(pts))
    lm._distances(*m, pts, out)
    np.testing.assert_allclose(out, want[0], **TIGHT)


def test_error_gradient_hessian_and_batch_errors_equal_their_twins():
    rng = np.random.default_rng(62)
    c2, h = 0.25**2, np.array([0.01, 0.01, 0.005])
    for _ in range(20):
        m, q, w, pose = _scene(rng)
        grad = np.empty(3)
        e, n_in = lm._error_grad(*m, q, w, *pose, c2, grad, True, 0.25)
        want_e, want_grad, want_in = ref.error_grad_reference(*m, q, w, pose, c2, 0.25)
        assert np.isclose(e, want_e, rtol=1e-12) and n_in == want_in
        np.testing.assert_allclose(grad, want_grad, **TIGHT)
        np.testing.assert_allclose(
            lm._hessian(*m, q, w, pose, c2, h),
            ref.hessian_reference(*m, q, w, pose, c2, h),
            rtol=1e-9,
            atol=1e-9,
        )
        poses = pose + rng.normal(0, 0.3, (5, 3))
        np.testing.assert_allclose(
            lm.batch_errors(*m, q, w, poses, c2),
            ref.batch_errors_reference(*m, q, w, poses, c2),
            **TIGHT,
        )


@numba.njit(cache=False)
def _one_loop(grid, x0, y0, inv_res, q, w, x, y, phi, c2, grad, with_error, c_in):
    """The gradient in one point loop, summed as it goes: the form ``_grad_cols`` splits."""
    cs, sn = np.cos(phi), np.sin(phi)
    e = 0.0
    n_in = 0
    grad[0] = 0.0
    grad[1] = 0.0
    grad[2] = 0.0
    for k in range(q.shape[0]):
        qx, qy = q[k, 0], q[k, 1]
        wx = x + cs * qx - sn * qy
        wy = y + sn * qx + cs * qy
        d, ddx, ddy = lm._lookup(grid, x0, y0, inv_res, wx, wy)
        den = c2 + d * d
        if with_error:
            e += w[k] * d * d / den
            n_in += d < c_in
        de = w[k] * 2.0 * c2 * d / (den * den)
        grad[0] += de * ddx
        grad[1] += de * ddy
        grad[2] += de * (ddx * (-sn * qx - cs * qy) + ddy * (cs * qx - sn * qy))
    return e, n_in


def test_split_gradient_loops_give_the_one_loop_floats():
    """``_grad_cols`` (through ``_error_grad``, ``_rprop`` and ``_hessian``) gives the bits of
    the gradient summed in one loop, on and off the grid, with and without the error."""
    rng = np.random.default_rng(65)
    c2, h = 0.25**2, np.array([0.01, 0.01, 0.005])
    for trial in range(30):
        m, q, w, pose = _scene(rng, k=int(rng.integers(3, 120)))
        if trial % 5 == 0:
            q = q * 3.0  # some points beyond the grid
        odd = [np.array([np.nan, 0, 0]), np.array([1e19, -1e300, 0.3]), np.array([np.inf, 1, 0.0])]
        for p0 in [pose, *odd] if trial < 3 else [pose]:  # off the grid beyond int64 too
            for with_error in (False, True):
                got, want = np.empty(3), np.empty(3)
                e, n_in = lm._error_grad(*m, q, w, *p0, c2, got, with_error, 0.25)
                e0, n0 = _one_loop(*m, q, w, *p0, c2, want, with_error, 0.25)
                assert got.tobytes() == want.tobytes() and n_in == n0
                assert np.float64(e).tobytes() == np.float64(e0).tobytes()
        # RPROP and the Hessian, written with the one-loop gradient.
        p, g, g_prev = pose.copy(), np.zeros(3), np.zeros(3)
        step, max_steps = np.array([0.04, 0.04, 0.1]), np.array([0.5, 0.5, 0.4])
        for _ in range(20):
            _one_loop(*m, q, w, *p, c2, g, False, 0.25)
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
        e0, n0 = _one_loop(*m, q, w, *p, c2, g, True, 0.25)
        steps0 = np.array([0.04, 0.04, 0.1])
        p1, e1, n1 = lm._rprop(*m, q, w, pose, c2, steps0, max_steps, 20, 0.25)
        assert p1.tobytes() == p.tobytes() and (e1, n1) == (e0, n0)
        hess = np.zeros((3, 3))
        gp, gm = np.empty(3), np.empty(3)
        for a in range(3):
            pp, pm = pose.copy(), pose.copy()
            pp[a] += h[a]
            pm[a] -= h[a]
            _one_loop(*m, q, w, *pp, c2, gp, False, 0.0)
            _one_loop(*m, q, w, *pm, c2, gm, False, 0.0)
            hess[a] = (gp - gm) / (2.0 * h[a])
        assert lm._hessian(*m, q, w, pose, c2, h).tobytes() == (0.5 * (hess + hess.T)).tobytes()


def test_covariance_from_hessian_equals_its_twin():
    rng = np.random.default_rng(63)
    params = LineMatchParams()
    _, _, scale, k = lm._kernel_constants(params)
    for _ in range(20):
        a = rng.normal(0, 30, (3, 3))
        hess = a @ a.T * rng.choice([1.0, 1e-6])  # some below the eigenvalue floor
        np.testing.assert_allclose(
            lm._cov_from_hessian(hess, k, scale),
            ref.cov_from_hessian_reference(hess, k, scale),
            rtol=1e-9,
            atol=1e-15,
        )


def test_subsample_index_equals_its_twin():
    for n in (2, 5, 37, 100, 401):
        for m in (1, 2, 3, 10, n):
            if m <= n:
                np.testing.assert_array_equal(
                    lm._subsample_index(n, m), ref.subsample_index_reference(n, m)
                )


def test_whole_fit_equals_its_twin():
    """RPROP from a perturbed pose (subsampled when there are many points): pose, covariance,
    error, inlier share and point count agree."""
    rng = np.random.default_rng(64)
    params = LineMatchParams()
    steps, max_steps, scale, k = lm._kernel_constants(params)
    h = lm._HESSIAN_STEPS
    for trial in range(10):
        m, q, w, pose = _scene(rng, k=30 if trial % 2 else 300)
        sys_var = 0.0 if trial < 4 else 0.02**2  # with the far points' systematic term too
        args = (
            *m, q, w, params.max_points, pose, params.c, steps, max_steps, 10, h, k, scale, sys_var
        )  # fmt: skip
        got = lm._fit(*args)
        want = ref.fit_reference(*args)
        np.testing.assert_allclose(got[0], want[0], **TIGHT)
        np.testing.assert_allclose(got[1], want[1], rtol=1e-8, atol=1e-14)
        np.testing.assert_allclose(got[2:], want[2:], **TIGHT)
