"""The simulator's all-robots HAL calls: ``sensor_batch`` frame for frame what
``sensor_frame`` gives, and ``apply_all`` what ``apply`` for each robot does (mixed wheel
counts, actuation delays, kicks), with the same errors."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.core.config import SimConfig
from omnisoccer.hal.frames import ActuatorCommand
from omnisoccer.sim import Simulator
from omnisoccer.sim.batch_io import (
    _encoder_counts,
    _put_commands,
    _release_commands,
    encoder_counts_reference,
    physics_steps_reference,
    put_commands_reference,
    release_commands_reference,
)


def _sim(jitter: float = 0.0) -> Simulator:
    sim = Simulator.from_presets(
        "persia2003",
        teams=(("omni3", 2), ("diff2", 1)),
        sim=SimConfig(encoder_jitter_s=jitter),
        seed=3,
    )
    sim.set_actuation_delay([0, 3, 1])
    return sim


def _commands(rng, sim):
    volts = rng.uniform(-12.0, 12.0, size=sim.wheels.voltage.shape)
    volts[2, 2] = np.nan  # robot 2 has two wheels: its third column is never read
    kick = np.where(rng.random(sim.n_robots) < 0.3, 0, -1)
    return volts, kick, rng.uniform(0.0, 5.0, sim.n_robots)


@pytest.mark.parametrize("jitter", [0.0, 0.002])
def test_batch_calls_equal_the_per_robot_calls(jitter):
    a, b = _sim(jitter), _sim(jitter)
    rng = np.random.default_rng(1)
    for _ in range(60):
        volts, kick, speed = _commands(rng, a)
        for i in range(a.n_robots):
            n = a.wheels.n_wheels[i]
            a.apply(i, ActuatorCommand(volts[i, :n], int(kick[i]), float(speed[i])))
        b.apply_all(volts, kick, speed)
        a.step_control()
        b.step_control()
        frames, batch = [a.sensor_frame(i) for i in range(a.n_robots)], b.sensor_batch()
        for i, f in enumerate(frames):
            g = batch.frame(i)
            assert (g.t, g.robot, g.ball_in_mouth) == (f.t, f.robot, f.ball_in_mouth)
            np.testing.assert_array_equal(g.drive_ticks, f.drive_ticks)
            np.testing.assert_array_equal(g.free_ticks, f.free_ticks)
            np.testing.assert_array_equal(g.kicker_ready, f.kicker_ready)
        np.testing.assert_array_equal(b.wheels.voltage, a.wheels.voltage)
    np.testing.assert_array_equal(b.truth().robot_poses, a.truth().robot_poses)
    np.testing.assert_array_equal(b.kicks_fired, a.kicks_fired)
    assert a.kicks_fired.min() >= 1 and np.abs(a.truth().robot_twists_fcs).max() > 0.1


def test_apply_all_refuses_bad_commands_whole():
    sim = _sim()
    before = sim.wheels.voltage.copy()
    volts, kick, speed = np.zeros((3, 3)), np.full(3, -1), np.zeros(3)
    volts[1, 0] = np.inf
    with pytest.raises(ValueError, match="robot 1: voltages must be 3 finite numbers"):
        sim.apply_all(volts, kick, speed)
    with pytest.raises(ValueError, match="robot 2 has no kicker 1"):
        sim.apply_all(np.zeros((3, 3)), np.array([-1, -1, 1]), speed)
    with pytest.raises(ValueError, match=r"need voltages \(3, 3\)"):
        sim.apply_all(np.zeros((3, 2)), kick, speed)
    sim.step_control()
    np.testing.assert_array_equal(sim.wheels.voltage, before)


def test_two_commands_of_one_tick_are_held_in_turn():
    """Two commands of a delayed robot applied in one tick: the later voltages, and the kick
    of the first (the second asks none), as holding them one after the other leaves."""
    sim = _sim()  # robot 1: three ticks late
    kick = np.array([-1, 0, -1])
    first, second = np.full((3, 3), 1.0), np.full((3, 3), 2.0)
    sim.apply_all(first, kick, np.full(3, 3.0))
    sim.apply(1, ActuatorCommand(second[1], -1, 0.0))
    for _ in range(3):
        assert sim.wheels.voltage[1, 0] == 0.0 and sim.kicks_fired[1] == 0
        sim.step_control()
    sim.step_control()  # three ticks later: held, and the kick fires
    assert sim.wheels.voltage[1, 0] == 2.0 and sim.kicks_fired[1] == 1


def test_kernels_equal_their_numpy_twins():
    """Encoder counts, the command hold / delay ring and the release agree with their NumPy
    twins in ``sim.batch_io``, mixed wheel counts and a non-finite command included."""
    rng = np.random.default_rng(4)
    n, w, size = 5, 4, 4
    n_wheels = np.array([3, 4, 2, 3, 4], np.int64)
    delays = np.array([0, 2, 0, 3, 1], np.int64)
    for k in range(40):
        angle, free = rng.normal(0.0, 50.0, (n, w)), rng.normal(0.0, 50.0, (n, 3))
        cpr_d, cpr_f = rng.uniform(100, 5000, (n, 1)), rng.uniform(100, 5000, (n, 1))
        got = np.full((n, w), -7, np.int64), np.full((n, 3), -7, np.int64)
        _encoder_counts(angle, cpr_d, free, cpr_f, *got)
        for g, want in zip(got, encoder_counts_reference(angle, cpr_d, free, cpr_f), strict=True):
            assert g.dtype == want.dtype and np.array_equal(g, want)
        volts = rng.uniform(-12.0, 12.0, (n, w))
        volts[2, 3] = np.nan  # not robot 2's wheel: never read
        if k % 7 == 3:
            volts[3, 1] = np.inf
        states = [
            (rng.normal(size=(n, w)), rng.normal(size=(size, n, w)), rng.random((size, n)) < 0.3)
            for _ in range(2)
        ]
        states[1] = tuple(a.copy() for a in states[0])
        got = _put_commands(k, volts, n_wheels, delays, *states[0])
        want = put_commands_reference(k, volts, n_wheels, delays, *states[1])
        assert got == want == (3 if k % 7 == 3 else -1)
        got = _release_commands(k + 1, n_wheels, *states[0])
        want = release_commands_reference(k + 1, n_wheels, *states[1])
        assert got == want
        for a, b in zip(*states, strict=True):
            assert np.array_equal(a, b, equal_nan=True)


def test_compiled_physics_steps_equal_the_python_loop():
    """``Simulator.step_physics`` (traction and ``mj_step`` in one compiled call) moves the
    robots, the ball and the wheels exactly as the Python loop of the two calls does, through
    contacts (the ball thrown at the robots) and mixed presets."""
    compiled, loop = _sim(), _sim()
    assert compiled._direct_step  # this platform's MuJoCo: the compiled path, not the loop
    rng = np.random.default_rng(7)
    for k in range(400):
        volts = rng.uniform(-12.0, 12.0, size=compiled.wheels.voltage.shape)
        compiled.wheels.voltage[:] = volts
        loop.wheels.voltage[:] = volts
        if k % 40 == 0:
            xy, vel = rng.uniform(-1.5, 1.5, 2), rng.uniform(-4.0, 4.0, 2)
            compiled.place_ball(xy, vel)
            loop.place_ball(xy, vel)
        compiled.step_physics(3)
        physics_steps_reference(
            3, loop.model, loop.data, loop._qadr, loop._dadr, loop.dt, loop.wheels
        )
    assert compiled.t == loop.t == pytest.approx(400 * 3 * compiled.dt)
    np.testing.assert_array_equal(compiled.data.qpos, loop.data.qpos)
    np.testing.assert_array_equal(compiled.data.qvel, loop.data.qvel)
    for a, b in zip(compiled.wheels, loop.wheels, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.abs(compiled.data.qpos[compiled._qadr]).max() > 0.1  # the robots did move


def test_physics_steps_without_the_c_address_take_the_binding(monkeypatch):
    """Where MuJoCo's library file is not found (``mj_step_address`` None: another package
    layout), the simulator steps through the binding's loop, to the same state."""
    import omnisoccer.sim.simulator as simulator

    direct = _sim()
    monkeypatch.setattr(simulator, "mj_step_address", lambda: None)
    fallback = _sim()
    assert direct._direct_step and not fallback._direct_step
    for sim in (direct, fallback):
        sim.wheels.voltage[:] = 6.0
        sim.place_ball(np.array([0.3, 0.0]), np.array([-2.0, 0.0]))
        for _ in range(50):
            sim.step_physics(3)
    np.testing.assert_array_equal(direct.data.qpos, fallback.data.qpos)
    np.testing.assert_array_equal(direct.data.qvel, fallback.data.qvel)
