"""The compiled pose-filter kernels agree with their matrix twins in
localization/pose_filter_reference.py."""

import numpy as np

from omnisoccer.localization import pose_filter as kf
from omnisoccer.localization import pose_filter_reference as ref

TIGHT = {"rtol": 1e-10, "atol": 1e-13}
Q_T, P_MAX = np.array([1e-4, 1e-4, 1e-5]), np.array([0.5, 0.5, 0.3])


def _cov(rng, scale):
    a = rng.normal(0, scale, (3, 3))
    return a @ a.T + 1e-6 * np.eye(3)


def test_predict_cap_and_correct_equal_their_twins():
    rng = np.random.default_rng(81)
    gated = 0
    for trial in range(200):
        x = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-np.pi, np.pi)])
        P = _cov(rng, 0.6 if trial % 3 == 0 else 0.1)  # some beyond p_max: capped
        u, Q = rng.normal(0, 0.05, 3), _cov(rng, 0.01)
        got, want = (
            kf._predict(x, P, u, Q, 0.01, Q_T, P_MAX),
            ref.predict_reference(x, P, u, Q, 0.01, Q_T, P_MAX),
        )
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g, w, **TIGHT)
        m = P.copy()
        kf._cap(m, 2.5, P_MAX)
        np.testing.assert_allclose(m, ref.cap_reference(P, 2.5, P_MAX), **TIGHT)
        z, R = x + rng.normal(0, 0.3, 3), _cov(rng, 0.1)
        if trial % 17 == 0:
            z[1] = np.nan
        got = kf._correct(x, P, z, R, 11.34)
        want = ref.correct_reference(x, P, z, R, 11.34)
        assert got[0] == want[0]
        assert np.isclose(got[1], want[1], rtol=1e-9, equal_nan=True)
        np.testing.assert_allclose(got[2], want[2], **TIGHT)
        np.testing.assert_allclose(got[3], want[3], rtol=1e-9, atol=1e-12)
        gated += bool(got[1] > 11.34)
    assert 0 < gated < 150


def _history(rng, n=12):
    """A filled history: stamps every 10 ms, random steps, states and covariances."""
    hs = np.column_stack([0.5 + 0.01 * np.arange(n), np.full(n, 0.01)])
    hv = rng.normal(0, 0.05, (n, 2, 3))
    hm = np.array([[_cov(rng, 0.01), _cov(rng, 0.1)] for _ in range(n)])
    return hs, hv, hm


def test_history_kernels_equal_their_twins():
    rng = np.random.default_rng(82)
    for _ in range(30):
        hs, hv, hm = _history(rng)
        lo, hi = 2, 9
        x, P = rng.normal(0, 1, 3), _cov(rng, 0.1)
        u, Q = rng.normal(0, 0.05, 3), _cov(rng, 0.01)
        consts = kf.pack_consts(kf.EkfParams(history_s=0.05, q_per_s=(*Q_T,), p_max=(*P_MAX,)))
        want = ref.predict_push_reference(
            x, P, u, Q, 0.01, 0.6, Q_T, P_MAX, 0.05, hs, hv, hm, lo, hi
        )
        hs2, hv2, hm2 = hs.copy(), hv.copy(), hm.copy()
        x2, P2 = np.empty(3), np.empty((3, 3))
        ok, lo2 = kf._predict_push(x, P, u, Q, 0.01, 0.6, consts, hs2, hv2, hm2, lo, hi, x2, P2)
        assert (ok, lo2) == (want[0], want[3])
        np.testing.assert_allclose(x2, want[1], **TIGHT)
        np.testing.assert_allclose(P2, want[2], **TIGHT)
        for g, w in zip((hs2, hv2, hm2), want[4], strict=True):
            np.testing.assert_allclose(g, w, **TIGHT)
        k = int(rng.integers(lo, hi))
        want_x, want_P, (want_hv, want_hm) = ref.replay_reference(
            hs, hv, hm, k, hi, x, P, Q_T, P_MAX
        )
        hv3, hm3 = hv.copy(), hm.copy()
        got_x, got_P = kf._replay(hs, hv3, hm3, k, hi, x, P, consts)
        np.testing.assert_allclose(got_x, want_x, **TIGHT)
        np.testing.assert_allclose(got_P, want_P, **TIGHT)
        np.testing.assert_allclose(hv3, want_hv, **TIGHT)
        np.testing.assert_allclose(hm3, want_hm, **TIGHT)
        t_z = rng.uniform(0.49, 0.6)
        assert kf._nearest(hs, lo, hi, t_z) == ref.nearest_reference(hs, lo, hi, t_z)
        t_a, t_b = np.sort(rng.uniform(0.5, 0.6, 2))
        np.testing.assert_allclose(
            kf._motion(hs, hv, lo, hi, t_a, t_b),
            ref.motion_reference(hs, hv, lo, hi, t_a, t_b),
            **TIGHT,
        )
        hm4, P4 = hm.copy(), P.copy()
        kf._inflate(hm4, lo - 1, hi, P4, 3.0, P_MAX)
        want_hm, want_P = ref.inflate_reference(hm, lo - 1, hi, P, 3.0, P_MAX)
        np.testing.assert_allclose(hm4, want_hm, **TIGHT)
        np.testing.assert_allclose(P4, want_P, **TIGHT)


def test_predict_push_refuses_non_finite_steps_as_its_twin():
    rng = np.random.default_rng(83)
    hs, hv, hm = _history(rng)
    consts = kf.pack_consts(kf.EkfParams(history_s=0.05, q_per_s=(*Q_T,), p_max=(*P_MAX,)))
    u = np.array([0.0, np.inf, 0.0])
    x_out, p_out = np.full(3, 7.0), np.full((3, 3), 7.0)
    got = kf._predict_push(
        np.zeros(3), np.eye(3), u, np.eye(3), 0.01, 0.6, consts, hs, hv, hm, 2, 9, x_out, p_out
    )
    want = ref.predict_push_reference(
        np.zeros(3), np.eye(3), u, np.eye(3), 0.01, 0.6, Q_T, P_MAX, 0.05, hs, hv, hm, 2, 9
    )
    assert got[0] is False and want[0] is False and got[1] == want[3] == 2
    assert (x_out == 7.0).all() and (p_out == 7.0).all()  # nothing written
