"""The fusion EKF: convergence, gating, latency replay, malformed fixes, confidence."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.core.geometry import wrap_pi
from omnisoccer.localization import PoseEkf
from omnisoccer.localization.fusion import compose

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
