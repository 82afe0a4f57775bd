"""Kinematics round trips, the 3 L omega identity, frames, and differential drive."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from omnisoccer.core import load_robot
from omnisoccer.robot import (
    WheelGeometry,
    diff_twist,
    diff_wheel_speeds,
    twist_fcs_from_wheel_speeds,
    twist_from_wheel_speeds,
    wheel_speeds_from_twist,
    wheel_speeds_from_twist_fcs,
)


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(3, 6),
    seed=st.integers(0, 2**31),
)
def test_round_trip_random_layouts(n, seed):
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    # A layout must be able to produce every twist: reject nearly degenerate draws.
    geom = WheelGeometry.on_circle(angles, rng.uniform(0.1, 0.3), 0.04)
    if np.linalg.cond(geom.jacobian) > 50:
        return
    twist = rng.normal(size=(10, 3))
    back = twist_from_wheel_speeds(wheel_speeds_from_twist(twist, geom), geom)
    np.testing.assert_allclose(back, twist, atol=1e-9)


def test_least_squares_for_four_wheels_is_exact_on_consistent_speeds():
    geom = WheelGeometry.on_circle(np.radians([45, 135, 225, 315]), 0.2, 0.04)
    twist = np.array([1.0, -0.5, 2.0])
    speeds = wheel_speeds_from_twist(twist, geom)
    np.testing.assert_allclose(twist_from_wheel_speeds(speeds, geom), twist, atol=1e-12)
    # Inconsistent speeds (one wheel off by 0.1 m/s) give the least-squares twist.
    noisy = speeds + np.array([0.1, 0, 0, 0])
    fit = twist_from_wheel_speeds(noisy, geom)
    expect = np.linalg.lstsq(geom.jacobian, noisy, rcond=None)[0]
    np.testing.assert_allclose(fit, expect, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-10, 10))
def test_three_symmetric_wheels_sum_to_3_l_omega(vx, vy, omega):
    geom = WheelGeometry.from_config(load_robot("omni3").wheels)
    speeds = wheel_speeds_from_twist([vx, vy, omega], geom)
    assert speeds.sum() == pytest.approx(3 * 0.2 * omega, abs=1e-9)


def test_paper_rim_speed_formula_in_field_frame():
    """v_i = -sin(theta+t_i) xdot + cos(theta+t_i) ydot + L thetadot (Kalmar-Nagy et al.)."""
    geom = WheelGeometry.from_config(load_robot("omni3").wheels)
    t = np.radians([60, 180, 300])
    theta, xd, yd, thd = 0.7, 1.2, -0.4, 1.5
    expect = -np.sin(theta + t) * xd + np.cos(theta + t) * yd + 0.2 * thd
    got = wheel_speeds_from_twist_fcs([xd, yd, thd], theta, geom)
    np.testing.assert_allclose(got, expect, atol=1e-12)
    np.testing.assert_allclose(
        twist_fcs_from_wheel_speeds(got, theta, geom), [xd, yd, thd], atol=1e-12
    )


def test_differential_drive_general_jacobian_matches_closed_form():
    cfg = load_robot("diff2").wheels
    geom = WheelGeometry.from_config(cfg)
    v, omega = 1.3, -0.8
    general = wheel_speeds_from_twist([v, 0.0, omega], geom)
    np.testing.assert_allclose(general, diff_wheel_speeds(v, omega, cfg.distance), atol=1e-12)
    np.testing.assert_allclose(diff_twist(general, cfg.distance), [v, omega], atol=1e-12)
    # The sideways part of a commanded twist cannot be driven: least squares drops it.
    np.testing.assert_allclose(twist_from_wheel_speeds(general, geom), [v, 0.0, omega], atol=1e-12)
