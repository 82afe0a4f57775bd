"""The compiled ball-and-offsets filter steps agree with their matrix twins in
worldmodel/offsets_reference.py."""

import math

import numpy as np

from omnisoccer.worldmodel.offsets import _correct, _predict, _predict_correct
from omnisoccer.worldmodel.offsets_reference import correct_reference, predict_reference

TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def _random_filter(rng, robots):
    n = 5 + 2 * robots
    a = rng.normal(0, 0.3, (n, n))
    return rng.normal(0, 1, n), a @ a.T + 0.01 * np.eye(n), rng.uniform(0.001, 0.01, n)


def test_predict_equals_its_twin():
    rng = np.random.default_rng(43)
    for robots in range(4):
        x, P, var = _random_filter(rng, robots)
        dt, phi = 0.03, np.exp(-0.03 / 4.0)
        want_x, want_P = predict_reference(x, P, var, dt, 2.0, phi, 1e-4)
        _predict(x, P, var, dt, 2.0, phi, 1e-4)
        np.testing.assert_allclose(x, want_x, **TIGHT)
        np.testing.assert_allclose(P, want_P, **TIGHT)


def test_correct_equals_its_twin_accepted_and_gated():
    rng = np.random.default_rng(44)
    gated = 0
    for trial in range(40):
        robots = 1 + trial % 4
        x, P, _ = _random_filter(rng, robots)
        j = 5 + 2 * int(rng.integers(0, robots))
        z, u = x[:2] + rng.normal(0, 1.5, 2), rng.normal(0, 1, 2)
        # an anisotropic white covariance (a sighting's radial and tangential sigmas)
        c, s, r2, t2 = math.cos(trial), math.sin(trial), 0.02, 0.005
        r00, r01, r11 = c * c * r2 + s * s * t2, c * s * (r2 - t2), s * s * r2 + c * c * t2
        R = np.array([[r00, r01], [r01, r11]])
        want_x, want_P, want_m2 = correct_reference(x, P, j, z, u, R, 9.0)
        m2 = _correct(x, P, j, z[0], z[1], u[0], u[1], r00, r01, r11, 9.0)
        assert np.isclose(m2, want_m2, rtol=1e-10)
        gated += m2 > 9.0
        np.testing.assert_allclose(x, want_x, **TIGHT)
        np.testing.assert_allclose(P, want_P, **TIGHT)
    assert 0 < gated < 40


def test_predict_correct_is_predict_then_correct_bit_for_bit():
    """The update's one call does what the two kernels do, to the bit (with and without
    the prediction)."""
    rng = np.random.default_rng(45)
    for trial in range(20):
        robots = 1 + trial % 3
        x, P, var = _random_filter(rng, robots)
        j = 5 + 2 * int(rng.integers(0, robots))
        z, u = x[:2] + rng.normal(0, 0.5, 2), rng.normal(0, 1, 2)
        ahead, dt = trial % 2 == 0, 0.03 * (trial % 2 == 0)
        phi = math.exp(-dt / 0.5)
        want_x, want_P = x.copy(), P.copy()
        if ahead:
            _predict(want_x, want_P, var, dt, 0.04, phi, 1e-7)
        want = _correct(want_x, want_P, j, z[0], z[1], u[0], u[1], 0.01, 0.002, 0.02, 9.0)
        got = _predict_correct(
            ahead,
            x,
            P,
            var,
            dt,
            0.04,
            phi,
            1e-7,
            j,
            z[0],
            z[1],
            u[0],
            u[1],
            0.01,
            0.002,
            0.02,
            9.0,
        )
        assert got == want
        assert np.array_equal(x, want_x) and np.array_equal(P, want_P)
