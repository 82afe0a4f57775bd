"""The vision side on the lead's simulator: Scene.from_truth -> render -> pipeline / model."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.sim.camera.evaluation import truth_view
from omnisoccer.sim.camera.model import DetectionModel
from omnisoccer.sim.camera.scene import Scene
from omnisoccer.vision.filters import reject_outside_field

sim_mod = pytest.importorskip("omnisoccer.sim")


def test_simulated_robots_see_the_ball(world) -> None:
    sim = sim_mod.Simulator.from_presets(
        field="persia2003", teams=(("omni3", 2), ("omni3-onehead", 2)), seed=1
    )
    sim.reset()
    sim.place_ball((-1.5, 0.8))
    for _ in range(20):  # robots stand still, the ball settles
        sim.step_control()
    truth = sim.truth()
    radius = [c.radius for c in sim.robot_configs]
    height = [c.height for c in sim.robot_configs]
    model = DetectionModel(world.geometry)
    rng = np.random.default_rng(0)
    checked = 0
    for i in range(sim.n_robots):
        scene = Scene.from_truth(truth, i, sim.team_of, radius, height)
        assert scene.robots.shape == (sim.n_robots - 1, 3)
        if not truth_view(scene, world.geometry).ball.visible:
            continue
        true_d = float(np.hypot(*(truth.ball_pos[:2] - truth.robot_poses[i, :2])))
        image = world.renderer.render(scene).image
        det = world.pipeline.process(image, truth.t)
        det = reject_outside_field(det, scene.camera_pose, world.geometry)
        fast = reject_outside_field(model.detect(scene, rng), scene.camera_pose, world.geometry)
        assert det.balls, f"robot {i} misses the ball at {true_d:.2f} m"
        assert det.balls[0].distance == pytest.approx(true_d, rel=0.03)
        assert fast.balls[0].distance == pytest.approx(true_d, rel=0.05)
        checked += 1
    assert checked >= 3
    everyone = model.detect_all(truth, sim.team_of, radius, height, rng)
    assert len(everyone) == sim.n_robots
    assert all(d.t == truth.t for d in everyone)
    assert sum(len(d.obstacles) for d in everyone) >= sim.n_robots  # they see each other
