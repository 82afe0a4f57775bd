"""The simulator against the analytic model, under slip, under control, kicking, deterministic."""

import numpy as np
import pytest

from omnisoccer.core import load_robot
from omnisoccer.hal import ActuatorCommand
from omnisoccer.robot import BodyModel, PoseController, WheelGeometry, simulate
from omnisoccer.sim import Simulator


def _single(preset="omni3", pose=(0.0, 0.0, 0.0), seed=0):
    sim = Simulator.from_presets(teams=((preset, 1),), seed=seed)
    sim.reset(poses=np.array([pose]), ball=(5.0, 3.5))
    return sim


def _run_constant(sim, volts, seconds):
    sim.apply(0, ActuatorCommand(np.asarray(volts, float)))
    out, slips = [], 0
    for _ in range(round(seconds / sim.control_dt)):
        sim.step_control()
        tr = sim.truth()
        out.append(np.r_[sim.t, tr.robot_poses[0], tr.robot_twists_fcs[0]])
        slips += int(tr.slipping[0])
    return np.array(out), slips


def test_constant_voltage_follows_the_analytic_dynamics():
    """While no wheel slips the simulated speed follows the rigid-body model within 3 %."""
    sim = _single()
    volts = np.array([6.0, 2.0, -4.0])
    traj, slips = _run_constant(sim, volts, 1.5)
    assert slips == 0
    body = BodyModel.from_config(load_robot("omni3"))
    model = simulate(body, np.zeros(6), volts, np.r_[0.0, traj[:, 0]]).x[1:]
    th = model[:, 2]
    v_model = np.column_stack(
        [
            np.cos(th) * model[:, 3] - np.sin(th) * model[:, 4],
            np.sin(th) * model[:, 3] + np.cos(th) * model[:, 4],
        ]
    )
    late = traj[:, 0] > 0.3
    speed_sim = np.linalg.norm(traj[late, 4:6], axis=1)
    speed_model = np.linalg.norm(v_model[late], axis=1)
    assert np.max(np.abs(speed_sim / speed_model - 1)) < 0.03
    assert np.max(np.abs(traj[late, 6] / model[late, 5] - 1)) < 0.03
    assert abs(traj[-1, 3] - model[-1, 2]) < np.radians(1.0)


def test_hard_launch_slips_drive_wheels_but_not_free_wheels():
    """Full voltage from rest: drive encoders over-report, free wheels stay within 1 %."""
    sim = _single()
    cfg = load_robot("omni3")
    f0 = sim.sensor_frame(0)
    traj, slips = _run_constant(sim, [24.0, 0.0, -24.0], 0.6)
    assert slips > 20  # control ticks with a slipping wheel
    f1 = sim.sensor_frame(0)
    # Distance the robot's wheels really rolled over the ground: integrate the contact speeds.
    drive_geom = WheelGeometry.from_config(cfg.wheels)
    free_geom = WheelGeometry.from_config(cfg.free_wheels)
    dt = sim.control_dt
    rolled_drive = np.zeros(3)
    rolled_free = np.zeros(3)
    prev = np.zeros(3)
    for row in traj:  # trapezoidal integration of the contact-point speeds
        th = row[3]
        c, s = np.cos(th), np.sin(th)
        tw_rcs = np.array([c * row[4] + s * row[5], -s * row[4] + c * row[5], row[6]])
        rolled_drive += drive_geom.jacobian @ (tw_rcs + prev) / 2 * dt
        rolled_free += free_geom.jacobian @ (tw_rcs + prev) / 2 * dt
        prev = tw_rcs
    enc_drive = (f1.drive_ticks - f0.drive_ticks) / cfg.wheels.encoder_cpr * 2 * np.pi * 0.04
    enc_free = (f1.free_ticks - f0.free_ticks) / cfg.free_wheels.encoder_cpr * 2 * np.pi * 0.025
    driven = [0, 2]  # the two powered wheels
    assert np.all(np.abs(enc_drive[driven]) > 1.3 * np.abs(rolled_drive[driven]))
    moving = np.abs(rolled_free) > 0.05
    rel = np.abs(enc_free[moving] - rolled_free[moving]) / np.abs(rolled_free[moving])
    assert np.max(rel) < 0.01


def _drive_to(sim, target, seconds, tol_m=0.02, tol_deg=1.0):
    """Run the pose controller on ground truth; return the time the robot first settles."""
    cfg = sim.robot_configs[0]
    ctrl = PoseController(cfg, 1, sim.control_dt)
    settled_at = None
    history = []
    for _ in range(int(seconds / sim.control_dt)):
        tr = sim.truth()
        out = ctrl.step(tr.robot_poses, tr.robot_twists_fcs, np.asarray([target]))
        sim.apply(0, ActuatorCommand(out.voltages[0]))
        sim.step_control()
        tr = sim.truth()
        history.append(
            np.r_[tr.robot_poses[0], tr.robot_twists_fcs[0], out.scale[0], out.command_xy[0]]
        )
        err = np.hypot(*(tr.robot_poses[0, :2] - target[:2]))
        herr = abs(np.degrees(np.angle(np.exp(1j * (tr.robot_poses[0, 2] - target[2])))))
        if err < tol_m and herr < tol_deg and np.linalg.norm(tr.robot_twists_fcs[0, :2]) < 0.05:
            settled_at = settled_at or sim.t
        else:
            settled_at = None
    return settled_at, np.array(history)


def test_controller_reaches_a_pose_3m_away():
    """omni3: 3 m and a 90 deg turn, settled within 2 cm and 1 deg in under 3.5 s."""
    sim = _single()
    target = np.array([2.1, 2.1, np.pi / 2])
    settled, _hist = _drive_to(sim, target, 5.0)
    assert settled is not None and settled < 3.5


def test_saturated_travel_keeps_the_commanded_direction():
    """While the scaling is active, the robot moves within 2 deg of the commanded direction."""
    sim = _single()
    target = np.array([2.6, 1.5, np.pi])  # 3 m away and a half turn: saturates hard
    _, hist = _drive_to(sim, target, 2.0)
    v, cmd, scale = hist[:, 3:5], hist[:, 7:9], hist[:, 6]
    fast = (np.linalg.norm(v, axis=1) > 1.0) & (scale < 1.0)
    assert fast.sum() > 50
    ang = np.degrees(
        np.abs(
            np.angle(
                np.exp(
                    1j
                    * (np.arctan2(v[fast, 1], v[fast, 0]) - np.arctan2(cmd[fast, 1], cmd[fast, 0]))
                )
            )
        )
    )
    assert np.median(ang) < 2.0 and np.percentile(ang, 95) < 2.0


def test_diff_drive_reaches_a_pose():
    sim = _single("diff2")
    settled, _ = _drive_to(sim, np.array([2.0, 1.0, 0.0]), 8.0, tol_m=0.05, tol_deg=3.0)
    assert settled is not None and settled < 8.0


@pytest.mark.parametrize("speed", [2.0, 5.0, 8.0])
def test_kicked_ball_leaves_within_10_percent(speed):
    sim = _single(pose=(0.0, 0.0, np.radians(30)))
    kicker = 1  # at 120 deg: ball placed in its mouth
    a = np.radians(30 + 120)
    gap = 0.25 + 0.11 + 0.01
    sim.place_ball([gap * np.cos(a), gap * np.sin(a)])
    sim.step_control()
    assert sim.sensor_frame(0).ball_in_mouth == kicker
    sim.apply(0, ActuatorCommand(np.zeros(3), kick=kicker, kick_speed=speed))
    sim.step_control()
    for _ in range(10):  # 50 ms of flight
        sim.step_control()
    v = sim.truth().ball_vel[:2]
    assert abs(np.linalg.norm(v) / speed - 1) < 0.10
    direction = np.degrees(np.arctan2(v[1], v[0]))
    assert abs(direction - 150.0) < 3.0
    assert not sim.sensor_frame(0).kicker_ready[kicker]


@pytest.mark.parametrize("turned_deg", [0.0, 70.0, 160.0])
def test_a_kicked_ball_rolls_straight_whichever_way_it_was_turned(turned_deg):
    """A ball that has rolled before is turned any way: the kick's spin must still be about
    the axis across its path (MuJoCo keeps a free body's spin in its own axes), or it
    skids and curves off the kick line."""
    sim = _single(pose=(-4.0, 0.0, 0.0))
    sim.place_ball([-4.0 + 0.25 + 0.11 + 0.01, 0.0])
    axis = np.array([1.0, 2.0, 0.5]) / np.linalg.norm([1.0, 2.0, 0.5])
    half = np.radians(turned_deg) / 2
    q = sim._ball_q
    sim.data.qpos[q + 3 : q + 7] = [np.cos(half), *(np.sin(half) * axis)]
    sim.step_control()
    assert sim.sensor_frame(0).ball_in_mouth == 0
    sim.apply(0, ActuatorCommand(np.zeros(3), kick=0, kick_speed=6.0))
    sim.step_control()
    start = sim.truth().ball_pos[:2].copy()
    sim.apply(0, ActuatorCommand(np.zeros(3)))
    for _ in range(round(0.8 / sim.control_dt)):
        sim.step_control()
    ball, vel = sim.truth().ball_pos[:2], sim.truth().ball_vel[:2]
    assert ball[0] - start[0] > 4.0  # about 6 m/s for 0.8 s: it kept its speed
    assert abs(ball[1] - start[1]) < 0.03, ball  # m off the kick line after ~4.7 m
    assert abs(np.degrees(np.arctan2(vel[1], vel[0]))) < 0.5


def test_kick_without_ball_does_nothing_to_the_ball():
    sim = _single()
    sim.apply(0, ActuatorCommand(np.zeros(3), kick=0, kick_speed=8.0))
    sim.step_control()
    assert np.linalg.norm(sim.truth().ball_vel[:2]) < 1e-6
    assert sim.kicks_fired[0] == 1 and sim.kicks_hit[0] == 0


def test_same_seed_same_trajectory_and_other_seed_differs():
    def run(seed):
        sim = Simulator.from_presets(teams=(("omni3", 2), ("diff2", 2)), seed=seed)
        rng = np.random.default_rng(99)
        for _ in range(100):
            for i in range(sim.n_robots):
                n = int(sim.wheels.n_wheels[i])
                sim.apply(i, ActuatorCommand(rng.uniform(-24, 24, n)))
            sim.step_control()
        return sim.truth().robot_poses, sim.sensor_frame(0).free_ticks

    a, b, c = run(5), run(5), run(6)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[1], c[1])  # free-wheel noise is seeded


def test_bad_commands_are_rejected_with_a_clear_message():
    sim = _single()
    with pytest.raises(ValueError, match="3 finite numbers"):
        sim.apply(0, ActuatorCommand(np.array([1.0, np.nan, 0.0])))
    with pytest.raises(ValueError, match="3 finite numbers"):
        sim.apply(0, ActuatorCommand(np.zeros(2)))
    with pytest.raises(ValueError, match="no kicker 5"):
        sim.apply(0, ActuatorCommand(np.zeros(3), kick=5))


def test_sensor_frames_equal_the_per_robot_frames():
    """The vectorised all-robot frames are the per-robot ones (mixed wheel counts: diff2)."""
    sim = Simulator.from_presets(teams=(("omni3", 2), ("diff2", 2)), seed=3)
    for i in range(sim.n_robots):
        sim.apply(i, ActuatorCommand(np.full(int(sim.wheels.n_wheels[i]), 6.0 + i)))
    for _ in range(40):
        sim.step_control()
    frames = sim.sensor_frames()
    assert [f.robot for f in frames] == list(range(sim.n_robots))
    for i, f in enumerate(frames):
        one = sim.sensor_frame(i)
        assert f.t == one.t and f.ball_in_mouth == one.ball_in_mouth
        assert np.array_equal(f.drive_ticks, one.drive_ticks) and f.drive_ticks.dtype == np.int64
        assert np.array_equal(f.free_ticks, one.free_ticks)
        assert np.array_equal(f.kicker_ready, one.kicker_ready)
    assert np.abs(frames[0].drive_ticks).max() > 100  # the wheels really turned
    assert len(frames[0].drive_ticks) == 3 and len(frames[2].drive_ticks) == 2


def test_planar_floats_are_the_truths_poses_and_ball():
    sim = Simulator.from_presets(seed=2)
    rng = np.random.default_rng(2)
    for _ in range(5):
        poses = np.c_[rng.uniform(-4, 4, (sim.n_robots, 2)), rng.uniform(-9, 9, sim.n_robots)]
        sim.reset(poses=poses, ball=rng.uniform(-3, 3, 2))
        for _ in range(3):
            sim.step_control()
        sim._qpos[sim._qadr + 2] += rng.uniform(-20, 20, sim.n_robots)  # unwrapped headings
        tr = sim.truth()
        xs, ys, headings, bx, by = sim.planar_floats()
        assert [xs, ys, headings] == tr.robot_poses.T.tolist()
        assert [bx, by] == tr.ball_pos[:2].tolist()
