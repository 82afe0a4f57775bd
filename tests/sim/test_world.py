"""The world: the ball rolls and slows like a ball on carpet, goals and the border stop it,
robots collide rather than pass through each other, and the figure-eight demo tracks."""

import numpy as np

from omnisoccer.hal import ActuatorCommand
from omnisoccer.sim import Simulator
from omnisoccer.sim.scenarios import run_figure_eight


def _roll(sim, xy, v, seconds):
    sim.place_ball(xy, v)
    r = sim.ball_radius
    sim.data.qvel[sim._ball_d + 3 : sim._ball_d + 5] = [-v[1] / r, v[0] / r]  # rolling, no slide
    out = []
    for _ in range(round(seconds / sim.control_dt)):
        sim.step_control()
        tr = sim.truth()
        out.append(np.r_[sim.t, tr.ball_pos, tr.ball_vel])
    return np.array(out)


def test_ball_decelerates_like_a_ball_on_carpet():
    sim = Simulator.from_presets(teams=(("omni3", 1),))
    sim.reset(poses=np.array([[0.0, 3.5, 0.0]]))
    tr = _roll(sim, (-5.0, 0.0), (3.0, 0.0), 2.0)
    decel = (3.0 - tr[-1, 4]) / 2.0
    assert 0.2 < decel < 0.8  # m/s^2, carpet rolling friction
    assert np.all(np.abs(tr[:, 3] - sim.ball_radius) < 0.005)  # stays on the ground


def test_goal_net_and_border_keep_the_ball():
    sim = Simulator.from_presets(teams=(("omni3", 1),))
    sim.reset(poses=np.array([[0.0, 3.5, 0.0]]))
    tr = _roll(sim, (4.5, 0.3), (6.0, 0.0), 3.0)
    x = tr[:, 1]
    assert x.max() < 6.0 + 0.5 + 0.01  # never through the back of the net (depth 0.5 m)
    assert x[-1] > 6.0  # and it is in the goal
    tr = _roll(sim, (0.0, 2.0), (0.0, 7.0), 3.0)
    assert tr[:, 2].max() < 4.0 + 1.0  # the safety border 1 m outside the touch line


def test_robots_collide_instead_of_passing_through():
    sim = Simulator.from_presets(teams=(("omni3", 1), ("omni3", 1)))
    sim.reset(poses=np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, np.pi]]), ball=(0.0, 3.0))
    for i in range(2):  # both drive forward (along +x of their own frame) at each other
        sim.apply(i, ActuatorCommand(np.array([-12.0, 0.0, 12.0])))
    gaps = []
    for _ in range(600):
        sim.step_control()
        p = sim.truth().robot_poses
        gaps.append(np.hypot(*(p[0, :2] - p[1, :2])))
    # Bodies of radius 0.25 m touch (soft contact: a few cm at impact) but never pass.
    assert min(gaps) > 2 * 0.25 - 0.03
    assert abs(gaps[-1] - 0.5) < 0.01


def test_figure_eight_demo_tracks_within_a_centimetre():
    res = run_figure_eight("omni3", seconds=12.0)
    assert res.rmse_m < 0.01 and res.max_error_m < 0.05 and res.heading_rmse_deg < 0.5
