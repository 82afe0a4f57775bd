"""The compiled traction kernel agrees with its NumPy twin in sim/traction_reference.py."""

import numpy as np

from omnisoccer.core import load_robot
from omnisoccer.sim.traction import TractionState, traction_step
from omnisoccer.sim.traction_reference import traction_step_reference


def test_traction_step_equals_its_twin_on_random_states():
    """Omni, one-head and differential robots in one batch, with random motion, voltages and
    rim speeds (some far off the ground speed, so wheels slip): forces, rim speeds, angles,
    slip flags and free-wheel angles agree."""
    robots = [load_robot(n) for n in ("omni3", "omni3-onehead", "diff2", "omni3")]
    n = len(robots)
    st = TractionState.from_robots(robots)
    qadr = np.arange(n, dtype=np.int64) * 4 + 1  # joints spread out, as in a MuJoCo model
    dadr = np.arange(n, dtype=np.int64) * 3
    rng = np.random.default_rng(21)
    slips = 0
    for _ in range(50):
        qpos, qvel = rng.normal(0, 2, 4 * n + 1), rng.normal(0, 1.5, 3 * n)
        st.voltage[:] = rng.uniform(-30, 30, st.voltage.shape)
        st.rim_speed[:] = rng.normal(0, 2, st.rim_speed.shape)
        st.wheel_angle[:] = rng.normal(0, 5, st.wheel_angle.shape)
        st.free_angle[:] = rng.normal(0, 5, st.free_angle.shape)
        st.free_noise[:] = rng.normal(0, 0.01, st.free_noise.shape)
        want = traction_step_reference(qpos, qvel, qadr, dadr, 1 / 600, st)
        qfrc = np.zeros(3 * n)
        traction_step(qpos, qvel, qfrc, qadr, dadr, 1 / 600, *st)
        tight = {"rtol": 1e-12, "atol": 1e-9}
        np.testing.assert_allclose(qfrc.reshape(n, 3), want.forces, **tight)
        np.testing.assert_allclose(st.rim_speed, want.rim_speed, **tight)
        np.testing.assert_allclose(st.wheel_angle, want.wheel_angle, **tight)
        np.testing.assert_allclose(st.free_angle, want.free_angle, **tight)
        np.testing.assert_array_equal(st.slipping, want.slipping)
        slips += int(want.slipping.sum())
    assert slips > 10  # the friction cap was reached
