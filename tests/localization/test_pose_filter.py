"""The fusion EKF: convergence, gating, latency replay, malformed fixes, confidence."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.core.geometry import wrap_pi
from omnisoccer.localization import EkfParams, PoseEkf
from omnisoccer.localization.pose_filter import compose

Q = np.diag([1e-6, 1e-6, 1e-7])


def _drive(ekf, n, t0=0.0, dt=0.005, u=(0.01, 0.0, 0.002)):
    truth = [ekf.x.copy()]
    for k in range(1, n + 1):
        ekf.predict(t0 + k * dt, np.array(u), Q)
        truth.append(compose(truth[-1], np.array(u)))
    return truth


def test_converges_like_averaging_for_a_static_robot():
    rng = np.random.default_rng(0)
    ekf = PoseEkf([0.5, 0.5, 0.2], np.diag([1.0, 1.0, 0.3]), 0.0)
    r = np.diag([0.1**2, 0.1**2, 0.05**2])
    accepted = 0
    for k in range(1, 101):
        ekf.predict(k * 0.01, np.zeros(3), np.zeros((3, 3)))
        z = np.array([0.0, 0.0, 0.0]) + rng.normal(0, [0.1, 0.1, 0.05])
        accepted += ekf.update(z, r, k * 0.01).accepted
    assert accepted >= 95  # the 99 % gate drops about one good fix in a hundred
    # 100 fixes of 10 cm: about 1 cm left.
    assert np.hypot(*ekf.x[:2]) < 0.03
    assert np.sqrt(ekf.P[0, 0]) < 0.015


def test_outlier_is_gated_and_changes_nothing():
    ekf = PoseEkf([0.0, 0.0, 0.0], np.diag([0.01, 0.01, 0.001]), 0.0)
    _drive(ekf, 10)
    x, p = ekf.x.copy(), ekf.P.copy()
    res = ekf.update(np.add(x, [1.5, 0.0, 0.0]), np.diag([0.01, 0.01, 0.001]), ekf.t)
    assert not res.accepted and res.d2 > 11.34 and "outlier" in res.reason
    assert np.array_equal(ekf.x, x) and np.array_equal(ekf.P, p)


@pytest.mark.parametrize(
    ("name", "z", "r", "dt"),
    [
        ("nan_z", [np.nan, 0.0, 0.0], np.eye(3) * 0.01, -0.05),
        ("inf_r", [0.0, 0.0, 0.0], np.diag([np.inf, 0.01, 0.01]), -0.05),
        ("future", [0.0, 0.0, 0.0], np.eye(3) * 0.01, +0.5),
        ("too_old", [0.0, 0.0, 0.0], np.eye(3) * 0.01, -5.0),
        ("bad_shape", [0.0, 0.0], np.eye(2) * 0.01, -0.05),
    ],
)
def test_malformed_fixes_are_rejected(name, z, r, dt):
    ekf = PoseEkf([0.0, 0.0, 0.0], np.diag([0.01, 0.01, 0.001]), 0.0)
    _drive(ekf, 200)
    x = ekf.x.copy()
    res = ekf.update(np.array(z), np.array(r), ekf.t + dt)
    assert not res.accepted and res.reason
    assert np.array_equal(ekf.x, x)


def test_latency_replay_equals_fusing_in_time_order():
    """A fix delivered 0.1 s late must give the same estimate as one fused when captured."""
    r = np.diag([0.05**2, 0.05**2, 0.02**2])
    z = np.array([0.23, 0.04, 0.06])
    late = PoseEkf([0.0, 0.0, 0.0], np.diag([0.04, 0.04, 0.01]), 0.0)
    ontime = PoseEkf([0.0, 0.0, 0.0], np.diag([0.04, 0.04, 0.01]), 0.0)
    for k in range(1, 61):
        u = np.array([0.01, 0.002, 0.003])
        late.predict(k * 0.005, u, Q)
        ontime.predict(k * 0.005, u, Q)
        if k == 40:
            assert ontime.update(z, r, k * 0.005).accepted
    res = late.update(z, r, 40 * 0.005)
    assert res.accepted and res.lag_s == pytest.approx(0.1)
    assert np.allclose(late.x, ontime.x, atol=1e-12)
    assert np.allclose(late.P, ontime.P, atol=1e-12)


def test_twenty_percent_outliers_move_the_estimate_less_than_10_cm():
    rng = np.random.default_rng(5)
    clean = PoseEkf([0.0, 0.0, 0.0], np.diag([0.01, 0.01, 0.001]), 0.0)
    dirty = PoseEkf([0.0, 0.0, 0.0], np.diag([0.01, 0.01, 0.001]), 0.0)
    truth = np.zeros(3)
    r = np.diag([0.03**2, 0.03**2, 0.01**2])
    shift, n_out, n_rej = [], 0, 0
    for k in range(1, 3001):  # 15 s at 200 Hz, fixes at ~30 Hz
        u = np.array([0.012, 0.004 * np.sin(k / 90), 0.004 * np.cos(k / 130)])
        truth = compose(truth, u)
        noisy_u = u * (1 + rng.normal(0, 0.01, 3))
        for f in (clean, dirty):
            f.predict(k * 0.005, noisy_u, Q)
        if k % 7 == 0:
            z = truth + rng.normal(0, [0.03, 0.03, 0.01])
            clean.update(z, r, k * 0.005)
            if rng.random() < 0.2:
                a, d = rng.uniform(-np.pi, np.pi), rng.uniform(0.5, 3.0)
                z = np.add(z, [d * np.cos(a), d * np.sin(a), 0.0])
                n_out += 1
                n_rej += not dirty.update(z, r, k * 0.005).accepted
            else:
                dirty.update(z, r, k * 0.005)
        shift.append(np.hypot(*(dirty.x[:2] - clean.x[:2])))
    assert n_out > 60
    assert n_rej == n_out  # every 0.5-3 m outlier gated
    assert max(shift) < 0.10
    assert np.hypot(*(clean.x[:2] - truth[:2])) < 0.05


def test_confidence_drops_with_rejections_and_uncertainty():
    ekf = PoseEkf([0.0, 0.0, 0.0], np.diag([1e-4, 1e-4, 1e-4]), 0.0)
    _drive(ekf, 10)
    high = ekf.confidence
    for _ in range(10):
        ekf.update(np.add(ekf.x, [2.0, 0.0, 0.0]), np.eye(3) * 1e-4, ekf.t)
    assert ekf.acceptance == 0.0 and ekf.confidence == 0.0
    assert high > 0.9
    wide = PoseEkf([0.0, 0.0, 0.0], np.diag([1.0, 1.0, 0.1]), 0.0)
    assert wide.confidence < 0.05


def test_heading_residual_wraps():
    ekf = PoseEkf([0.0, 0.0, np.pi - 0.01], np.diag([0.01, 0.01, 0.01]), 0.0)
    res = ekf.update(np.array([0.0, 0.0, -np.pi + 0.01]), np.diag([0.01, 0.01, 0.01]), 0.0)
    assert res.accepted and res.d2 < 0.1
    assert abs(wrap_pi(ekf.x[2] - np.pi)) < 0.011


def test_inflation_lets_a_slipped_filter_accept_the_truth_but_not_outliers():
    """Odometry 15 cm off with a 1 cm covariance: the true fix fails the gate until the
    covariance is inflated; a 2 m outlier still fails after the same inflation."""
    ekf = PoseEkf([0.15, 0.0, 0.0], np.diag([1e-4, 1e-4, 1e-5]), 0.0)
    _drive(ekf, 5, u=(0.0, 0.0, 0.0))
    r = np.diag([0.02**2, 0.02**2, 0.005**2])
    truth = np.zeros(3)
    assert not ekf.update(truth, r, ekf.t).accepted
    p_before = ekf.P.copy()
    ekf.inflate(4.0)
    ekf.inflate(4.0)
    assert np.allclose(ekf.P, 16 * p_before)
    assert not ekf.update(np.array([2.15, 0.0, 0.0]), r, ekf.t).accepted
    assert ekf.update(truth, r, ekf.t).accepted
    assert abs(ekf.x[0]) < 0.05
    with pytest.raises(ValueError, match=">= 1"):
        ekf.inflate(0.5)


def test_update_all_equals_sequential_updates():
    fixes = [
        (np.array([0.21, 0.03, 0.05]), np.diag([0.05**2, 0.05**2, 0.02**2])),
        (np.array([0.19, 0.05, 0.04]), np.diag([0.02**2, 0.2**2, 0.01**2])),
        (np.array([3.0, 0.0, 0.0]), np.diag([0.02**2, 0.02**2, 0.01**2])),  # an outlier
    ]
    one = PoseEkf([0.0, 0.0, 0.0], np.diag([0.04, 0.04, 0.01]), 0.0)
    many = PoseEkf([0.0, 0.0, 0.0], np.diag([0.04, 0.04, 0.01]), 0.0)
    for f in (one, many):
        _drive(f, 60)
    seq = [one.update(z, r, 40 * 0.005) for z, r in fixes]
    batch = many.update_all(fixes, 40 * 0.005)
    assert [r.accepted for r in batch] == [r.accepted for r in seq] == [True, True, False]
    assert np.allclose(one.x, many.x, atol=1e-12) and np.allclose(one.P, many.P, atol=1e-12)


def _numpy_update(x, p, z, r):
    """The update of the module docs in plain NumPy (LAPACK solves), for comparison."""
    y = z - x
    y[2] = wrap_pi(y[2])
    s = p + r
    d2 = float(y @ np.linalg.solve(s, y))
    gain = np.linalg.solve(s.T, p.T).T
    ik = np.eye(3) - gain
    x_new = x + gain @ y
    x_new[2] = wrap_pi(x_new[2])
    return d2, x_new, ik @ p @ ik.T + gain @ r @ gain.T


def test_compiled_update_matches_the_numpy_formulas():
    rng = np.random.default_rng(11)
    for _ in range(200):
        a, b = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        p = a @ a.T * 0.01 + np.eye(3) * 1e-4
        r = b @ b.T * 0.001 + np.eye(3) * 1e-5
        x = rng.uniform([-5, -3, -np.pi], [5, 3, np.pi])
        z = x + rng.normal(0, [0.1, 0.1, 0.05])
        ekf = PoseEkf(x, p, 0.0, EkfParams(gate_chi2=np.inf))
        res = ekf.update(z, r, 0.0)
        d2, x_ref, p_ref = _numpy_update(x, p, z, r)
        assert res.accepted and res.d2 == pytest.approx(d2, rel=1e-9)
        assert np.allclose(ekf.x, x_ref, rtol=0, atol=1e-12)
        assert np.allclose(ekf.P, p_ref, rtol=1e-9, atol=1e-15)


def test_compiled_predict_matches_the_numpy_formulas():
    rng = np.random.default_rng(12)
    params = EkfParams()
    for _ in range(200):
        a = rng.normal(size=(3, 3))
        p = a @ a.T * 0.01
        q = np.diag(rng.uniform(1e-8, 1e-5, 3))
        x = rng.uniform([-5, -3, -np.pi], [5, 3, np.pi])
        u = rng.normal(0, [0.02, 0.02, 0.01])
        ekf = PoseEkf(x, p, 0.0, params)
        ekf.predict(0.005, u, q)
        c, s = np.cos(x[2]), np.sin(x[2])
        f = np.array([[1, 0, -s * u[0] - c * u[1]], [0, 1, c * u[0] - s * u[1]], [0, 0, 1]])
        g = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        p_ref = f @ p @ f.T + g @ q @ g.T + np.diag(params.q_per_s) * 0.005
        assert np.allclose(ekf.x, compose(x, u), rtol=0, atol=1e-12)
        assert np.allclose(ekf.P, p_ref, rtol=1e-9, atol=1e-15)  # p_max far away


@pytest.mark.parametrize("history_s", [0.6, 3.0])  # 3 s at 200 Hz outgrows the first arrays
def test_replay_over_a_long_stream_equals_fusing_in_time_order(history_s):
    """Thousands of predictions (the history arrays are compacted and, for the long history,
    grown) and fixes delivered 0.25 s late: the same as fusing each when it was captured."""
    params = EkfParams(history_s=history_s)
    r = np.diag([0.05**2, 0.05**2, 0.02**2])
    late = PoseEkf([0.0, 0.0, 0.0], np.diag([0.04, 0.04, 0.01]), 0.0, params)
    ontime = PoseEkf([0.0, 0.0, 0.0], np.diag([0.04, 0.04, 0.01]), 0.0, params)
    rng = np.random.default_rng(13)
    pending, truth = [], np.zeros(3)
    for k in range(1, 2001):
        u = np.array([0.01, 0.002, 0.003])
        truth = compose(truth, u)
        late.predict(k * 0.005, u, Q)
        ontime.predict(k * 0.005, u, Q)
        if k % 20 == 0:
            z = truth + rng.normal(0, [0.05, 0.05, 0.02])
            pending.append((k, z, ontime.update(z, r, k * 0.005).accepted))
        if pending and pending[0][0] + 50 == k:
            k_z, z, accepted = pending.pop(0)
            res = late.update(z, r, k_z * 0.005)
            assert res.accepted == accepted and res.lag_s == pytest.approx(0.25)
    assert len(pending) <= 3
    for k_z, z, accepted in pending:
        assert late.update(z, r, k_z * 0.005).accepted == accepted
    assert late.acceptance == ontime.acceptance > 0.8
    assert np.allclose(late.x, ontime.x, atol=1e-9)
    assert np.allclose(late.P, ontime.P, atol=1e-12)
    # Motion over the last 0.5 s: 100 increments composed.
    m = np.zeros(3)
    for _ in range(100):
        m = compose(m, np.array([0.01, 0.002, 0.003]))
    assert np.allclose(late.motion_between(9.5, 10.0), m, atol=1e-12)


def test_revision_counts_every_change():
    ekf = PoseEkf([0.0, 0.0, 0.0], np.diag([0.01, 0.01, 0.001]), 0.0)
    r0 = ekf.revision
    ekf.predict(0.005, np.zeros(3), Q)
    r1 = ekf.revision
    ekf.update(np.array([5.0, 0.0, 0.0]), np.eye(3) * 1e-4, 0.005)  # gated: acceptance changes
    r2 = ekf.revision
    ekf.inflate(2.0)
    r3 = ekf.revision
    ekf.gate(np.zeros(3), np.eye(3), 0.005)  # a query changes nothing
    assert r0 < r1 < r2 < r3 == ekf.revision


@pytest.mark.parametrize("offset", [-0.01, -0.005, 0.005, 0.01])
def test_a_fix_captured_between_odometry_steps_does_not_lag(offset):
    """Odometry every 20 ms, the camera captured between two steps (as in matches: 30 Hz frames
    on 5 ms ticks): a fix of the true pose must not pull the estimate back along the motion.
    Applied to the nearest step as it was, it left 5-10 ms x 2 m/s = 1-2 cm of lag."""
    v = np.array([0.04, 0.0, 0.01])  # per 20 ms step: 2 m/s ahead, 0.5 rad/s
    r = np.diag([0.002**2, 0.002**2, 0.001**2])
    ekf = PoseEkf([0.0, 0.0, 0.0], np.diag([0.01, 0.01, 0.001]), 0.0)
    truth = {0: np.zeros(3)}
    for k in range(1, 61):
        ekf.predict(0.02 * k, v, Q)
        truth[k] = compose(truth[k - 1], v)
        if k % 3 == 0 and k >= 6:  # a fix captured 0.04 s - offset ago at a time between rows
            t_z = 0.02 * (k - 2) + offset
            j = int(np.floor(t_z / 0.02))
            z = compose(truth[j], v * (t_z / 0.02 - j))
            assert ekf.update(z, r, t_z).accepted
    err = np.hypot(*(ekf.x[:2] - truth[60][:2]))
    assert err < 5e-4, f"{err * 100:.2f} cm behind after 60 steps"  # the rest: arc vs chord
    assert abs(wrap_pi(ekf.x[2] - truth[60][2])) < 1e-5


def test_inflation_scales_now_and_the_history_and_caps_each_variance():
    """inflate(f): every covariance the replay can start from, and the current one, times f,
    each variance capped at p_max with the correlations kept."""
    p_max = (0.05, 25.0, 4.0)
    p0 = np.array([[0.01, 0.002, 0.0], [0.002, 0.02, 0.0], [0.0, 0.0, 0.001]])
    ekf = PoseEkf([0.0, 0.0, 0.0], p0, 0.0, EkfParams(p_max=p_max))
    for k in range(1, 9):
        ekf.predict(0.005 * k, np.array([0.01, 0.0, 0.002]), Q)
    before = {t: ekf.state_at(t)[1] for t in (0.0, 0.015, 0.04)}
    now = ekf.P.copy()
    ekf.inflate(8.0)
    for b, after in [(now, ekf.P), *((b, ekf.state_at(t)[1]) for t, b in before.items())]:
        v = np.diag(b) * 8.0
        d = np.sqrt(np.minimum(v, p_max) / v)
        np.testing.assert_allclose(after, b * 8.0 * np.outer(d, d), rtol=1e-12)
        assert after[0, 0] == pytest.approx(0.05)  # 8 x 0.01 capped
        assert after[1, 1] == pytest.approx(8.0 * b[1, 1])  # below its cap
