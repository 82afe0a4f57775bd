"""The compiled control kernels agree with their NumPy twins in robot/control_reference.py."""

import numpy as np
import pytest

from omnisoccer.core import load_robot
from omnisoccer.robot.control import (
    ControllerState,
    KernelGains,
    PoseController,
    _control_kernel,
    _scale_row,
    pack_gains,
    unpack_gains,
)
from omnisoccer.robot.control_reference import control_step_reference, scale_row_reference

TIGHT = {"rtol": 1e-12, "atol": 1e-12}


def test_the_packed_gains_are_the_named_record_slot_by_slot():
    ctrl = PoseController(load_robot("omni3"), n_robots=1, dt=0.005)
    assert len(ctrl._gains) == len(KernelGains._fields) == 20
    assert unpack_gains(ctrl._gains) == ctrl.gains
    np.testing.assert_array_equal(pack_gains(ctrl.gains), ctrl._gains)
    assert ctrl._gains[KernelGains._fields.index("dt")] == 0.005


def test_scale_row_equals_its_twin():
    rng = np.random.default_rng(11)
    for _ in range(300):
        n = int(rng.integers(2, 5))
        up, uh = rng.normal(0, 20, n), rng.normal(0, 10, n)
        if rng.random() < 0.1:
            up[:] = 0.0
        out = np.empty(n)
        k = _scale_row(up, uh, 24.0, 0.3, out)
        want, k_want = scale_row_reference(up, uh, 24.0, 0.3)
        np.testing.assert_allclose(out, want, **TIGHT)
        assert k == pytest.approx(k_want, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("preset", ["omni3", "diff2"])
def test_control_kernel_equals_its_twin_on_random_states(preset):
    """One tick from random inputs and controller memory (some near the target, where the
    integrators run; some saturated): voltages, commands, scale and new memory agree."""
    ctrl = PoseController(load_robot(preset), n_robots=6, dt=0.005)
    rng = np.random.default_rng(12)
    r, n = ctrl.n_robots, ctrl.wheels.n
    for trial in range(60):
        inp = np.empty((r, 12))
        inp[:, 0:3] = rng.uniform(-2, 2, (r, 3))
        inp[:, 3:6] = rng.normal(0, 1, (r, 3))
        near = rng.normal(0, 0.02 if trial % 2 else 1.0, (r, 3))
        inp[:, 6:9] = inp[:, 0:3] + near
        inp[:, 9:12] = rng.normal(0, 0.3, (r, 3)) * (trial % 3 == 0)
        st = ControllerState(
            rng.normal(0, 0.05, (r, 2)),
            rng.normal(0, 0.05, r),
            rng.normal(0, 1, (r, 2)),
            rng.normal(0, 2, r),
        )
        want, want_state = control_step_reference(inp, ctrl.gains, ctrl._volt_per_twist, st)
        out = np.empty((r, n + 4))
        _control_kernel(
            inp,
            ctrl._gains,
            ctrl._volt_per_twist,
            st.integral_xy,
            st.integral_heading,
            st.command_xy,
            st.command_omega,
            out,
        )
        np.testing.assert_allclose(out, want, **TIGHT)
        for name in ("integral_xy", "integral_heading", "command_xy", "command_omega"):
            np.testing.assert_allclose(getattr(st, name), getattr(want_state, name), **TIGHT)
