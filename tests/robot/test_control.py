"""Motor constants, the state-space model, the scaling step and the kicker selection."""

import numpy as np
import pytest

from omnisoccer.core import load_robot
from omnisoccer.robot import (
    BodyModel,
    DcMotor,
    KickerLayout,
    PoseController,
    scale_voltages,
    simulate,
    state_space,
    steady_twist,
)


def test_motor_constants_from_datasheet_values():
    m = load_robot("omni3").motor
    motor = DcMotor.from_config(m, 0.04, 0.0002)
    assert motor.a == pytest.approx(10 * 0.0255 / (1.0 * 0.04))
    assert motor.b == pytest.approx(100 * 0.0255**2 / (1.0 * 0.04**2))
    assert motor.force(24.0, motor.free_speed) == pytest.approx(0.0, abs=1e-9)
    assert motor.force(100.0, 0.0) == pytest.approx(motor.a * 24.0)  # voltage clipped


def test_state_space_matches_the_papers_translation_and_rotation_equations():
    cfg = load_robot("omni3")
    body = BodyModel.from_config(cfg)
    lin = state_space(body)
    a, b, m_rim = body.motor.a, body.motor.b, body.motor.rim_mass
    # m P'' + (3b/2) P' = ...  and  J th'' + 3 b L^2 th' = ...  (+ the reflected rotor inertia)
    assert -lin.A[0, 0] == pytest.approx(1.5 * b / (cfg.mass + 1.5 * m_rim))
    L = cfg.wheels.distance
    assert -lin.A[2, 2] == pytest.approx(3 * b * L**2 / (cfg.inertia + 3 * L**2 * m_rim))
    assert lin.B[2] == pytest.approx(np.full(3, a * L / (cfg.inertia + 3 * L**2 * m_rim)))


def test_steady_state_of_the_ode_is_the_steady_twist():
    body = BodyModel.from_config(load_robot("omni3"))
    u = np.array([5.0, -2.0, -3.0])  # sum zero: no turning, so the linear model is exact
    tr = simulate(body, np.zeros(6), u, np.linspace(0, 6, 50))
    np.testing.assert_allclose(tr.x[-1, 3:], steady_twist(body, u), atol=1e-3)


def test_scaling_keeps_direction_within_2_degrees():
    """When saturated, the driven direction stays within 2 deg of the unsaturated command."""
    cfg = load_robot("omni3")
    ctrl = PoseController(cfg, n_robots=1, dt=0.005)
    wheels = ctrl.wheels
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(500):
        direction = rng.uniform(-np.pi, np.pi)
        v = 8.0 * np.array([np.cos(direction), np.sin(direction)])  # far beyond the motors
        omega = rng.uniform(-10, 10)
        k = ctrl.motor.b / ctrl.motor.a
        u_pos = k * wheels.jacobian[:, :2] @ v
        u_head = k * wheels.jacobian[:, 2] * omega
        out = scale_voltages(u_pos[None], u_head[None], 24.0, 0.3)
        assert np.max(np.abs(out.voltages)) <= 24.0 + 1e-9
        assert out.saturated[0]
        twist = steady_twist(BodyModel.from_config(cfg), out.voltages[0])
        err = np.degrees(abs(np.angle(np.exp(1j * (np.arctan2(twist[1], twist[0]) - direction)))))
        worst = max(worst, err)
    assert worst < 2.0


def test_naive_clipping_would_bend_the_direction():
    """The reason for the scaling step: clipping each motor alone turns the robot off course."""
    cfg = load_robot("omni3")
    body = BodyModel.from_config(cfg)
    k = body.motor.b / body.motor.a
    v = 8.0 * np.array([np.cos(np.radians(20)), np.sin(np.radians(20))])
    u = k * body.wheels.jacobian[:, :2] @ v
    clipped = np.clip(u, -24, 24)
    tw = steady_twist(body, clipped)
    bend = np.degrees(abs(np.arctan2(tw[1], tw[0]) - np.arctan2(v[1], v[0])))
    assert bend > 2.5  # off course ...
    assert abs(tw[2]) > 4.0  # ... and spinning at > 4 rad/s though no turn was asked for
    scaled = scale_voltages(u[None], np.zeros((1, 3)), 24.0, 0.3).voltages[0]
    tw = steady_twist(body, scaled)
    assert np.degrees(abs(np.arctan2(tw[1], tw[0]) - np.arctan2(v[1], v[0]))) < 1e-6
    assert abs(tw[2]) < 1e-9


def test_heading_part_is_capped_to_its_share():
    out = scale_voltages(np.zeros((1, 3)), np.full((1, 3), 50.0), 24.0, 0.3)
    np.testing.assert_allclose(out.voltages, np.full((1, 3), 7.2))


@pytest.mark.parametrize("name,worst_deg", [("omni3", 60.0), ("omni3-onehead", 180.0)])
def test_kick_rotation_bound(name, worst_deg):
    layout = KickerLayout.from_config(load_robot(name))
    assert np.degrees(layout.max_rotation()) == pytest.approx(worst_deg)
    rng = np.random.default_rng(0)
    rots = [
        abs(layout.select(h, d).rotation) for h, d in rng.uniform(-np.pi, np.pi, size=(5000, 2))
    ]
    assert np.degrees(max(rots)) <= worst_deg + 1e-9
    assert np.degrees(max(rots)) > worst_deg - 1.0  # the bound is reached, not just respected


def test_kicker_choice_faces_the_direction():
    layout = KickerLayout.from_config(load_robot("omni3"))
    c = layout.select(heading=0.0, direction=np.radians(100))
    assert c.kicker == 1 and np.degrees(c.rotation) == pytest.approx(-20.0)
    assert np.degrees(c.heading) == pytest.approx(-20.0)


def test_ball_in_mouth_in_plain_floats_matches_the_array_formula():
    """The per-tick mouth test gives the array formula's answer for balls around the robot,
    on the three-kicker and the one-head robot."""
    rng = np.random.default_rng(4)
    for name in ("omni3", "omni3-onehead"):
        kl = KickerLayout.from_config(load_robot(name))
        hits = 0
        for b in rng.uniform(-0.5, 0.5, (3000, 2)):
            along = b[0] * np.cos(kl.angles) + b[1] * np.sin(kl.angles)
            across = -b[0] * np.sin(kl.angles) + b[1] * np.cos(kl.angles)
            contact = kl.body_radius + 0.11
            ok = (along >= contact - 0.02) & (along <= contact + kl.mouth_depth)
            idx = np.flatnonzero(ok & (np.abs(across) <= kl.mouth_width / 2))
            want = int(idx[0]) if idx.size else -1
            assert kl.ball_in_mouth(b, 0.11) == want
            hits += want >= 0
        assert hits > 20  # the mouths are actually hit


def test_a_single_robot_controller_equals_its_row_of_a_batch():
    """The one-robot input path and the batch path feed the kernel the same numbers: over a
    run of ticks the voltages and commands agree exactly; a wrongly sized input is refused."""
    cfg = load_robot("omni3")
    batch = PoseController(cfg, n_robots=2, dt=0.005)
    one = [PoseController(cfg, n_robots=1, dt=0.005) for _ in range(2)]
    rng = np.random.default_rng(5)
    pose, twist = rng.uniform(-1, 1, (2, 3)), np.zeros((2, 3))
    target, ff = rng.uniform(-2, 2, (2, 3)), rng.uniform(-0.3, 0.3, (2, 3))
    for k in range(50):
        use_ff = k % 2 == 0
        out = batch.step(pose, twist, target, ff if use_ff else None)
        for r in range(2):
            single = one[r].step(pose[r], twist[r], target[r], ff[r] if use_ff else None)
            np.testing.assert_array_equal(single.voltages[0], out.voltages[r])
            np.testing.assert_array_equal(single.command_xy[0], out.command_xy[r])
            assert single.scale[0] == out.scale[r]
        twist = np.column_stack([out.command_xy, out.command_omega])
        pose = pose + 0.005 * twist
    assert np.abs(out.voltages).max() > 0.1
    with pytest.raises(ValueError, match="3 numbers each"):
        one[0].step(pose[0, :2], twist[0], target[0])


def test_controllers_sharing_a_batch_step_as_each_alone():
    """A batch made of single-robot controllers (PoseController.sharing) gives each robot the
    voltages its own controller gives, to the bit, and keeps their memory: stepped alone
    afterwards, each goes on as if it had been stepped alone all along."""
    cfg = load_robot("omni3")
    alone = [PoseController(cfg, n_robots=1, dt=0.005) for _ in range(3)]
    members = [PoseController(cfg, n_robots=1, dt=0.005) for _ in range(3)]
    batch = PoseController.sharing(members)
    rng = np.random.default_rng(7)
    pose, twist = rng.uniform(-1, 1, (3, 3)), np.zeros((3, 3))
    target, ff = rng.uniform(-2, 2, (3, 3)), rng.uniform(-0.3, 0.3, (3, 3))
    for k in range(40):
        out = batch.step(pose, twist, target, ff) if k < 30 else None
        for r in range(3):
            single = alone[r].step(pose[r], twist[r], target[r], ff[r])
            mine = (
                out.voltages[r]
                if out is not None
                else members[r].step(pose[r], twist[r], target[r], ff[r]).voltages[0]
            )
            np.testing.assert_array_equal(mine, single.voltages[0])
        twist = twist + 0.1 * rng.normal(size=(3, 3))
        pose = pose + 0.005 * twist
    with pytest.raises(ValueError, match="differ"):
        PoseController.sharing([alone[0], PoseController(cfg, n_robots=1, dt=0.01)])


def test_voltages_rows_is_step_rows_voltages():
    """The per-tick call that reads only the voltages steps as step_rows does: the same
    voltages and the same memory afterwards, tick after tick."""
    import copy

    cfg = load_robot("omni3")
    rng = np.random.default_rng(4)
    a = PoseController(cfg, n_robots=3, dt=0.005)
    b = copy.deepcopy(a)
    for _ in range(20):
        rows = rng.normal(0, 1, (3, 12))
        full = a.step_rows(rows)
        volts = b.voltages_rows(rows)
        assert volts.shape == full.voltages.shape == (3, 3)
        assert volts.tolist() == full.voltages.tolist()
        assert b.state.integral_xy.tolist() == a.state.integral_xy.tolist()
        assert b.state.command_omega.tolist() == a.state.command_omega.tolist()
