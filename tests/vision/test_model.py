"""Fast detection model: its noise matches the calibration, which matches the pipeline."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from omnisoccer.sim.camera.calibration import measure_calibration, outside_turn_fraction
from omnisoccer.sim.camera.evaluation import PipelineErrors, score_frame, truth_view
from omnisoccer.sim.camera.model import DetectionModel
from omnisoccer.sim.camera.render import RenderOptions
from omnisoccer.sim.camera.scene import Scene, random_scene
from omnisoccer.vision.filters import reject_outside_field
from omnisoccer.vision.noise import FALSE_BALL_MARGIN_M, CalibrationError, NoiseCalibration


def _scene(ball=(3.0, 0.0), robots=(), teams=()) -> Scene:
    k = len(robots)
    return Scene(
        camera_pose=[0.0, 0.0, 0.3],
        ball_pos=[*ball, 0.11],
        robots=np.array(robots, float).reshape(k, 3),
        robot_teams=np.array(teams, int),
        robot_radius=np.full(k, 0.25),
        robot_height=np.full(k, 0.75),
    )


@pytest.fixture(scope="module")
def model(world) -> DetectionModel:
    return DetectionModel(world.geometry)


def test_ball_noise_matches_the_calibration(model) -> None:
    rng = np.random.default_rng(1)
    scene = _scene(ball=(3.0 * np.cos(0.3), 3.0 * np.sin(0.3)))  # 3 m, straight ahead
    d, b = [], []
    for _ in range(3000):
        det = model.detect(scene, rng)
        true = [x for x in det.balls if x.confidence > 0.8]
        if true:
            d.append(true[0].distance)
            b.append(true[0].bearing)
    assert len(d) / 3000 == pytest.approx(1 - float(model.cal.ball_miss_rate(3.0)), abs=0.03)
    assert np.std(d) == pytest.approx(float(model.cal.ball_sigma(3.0)), rel=0.1)
    assert np.mean(d) == pytest.approx(
        3.0, abs=3 * float(model.cal.ball_sigma(3.0)) / np.sqrt(len(d)) + 1e-4
    )
    assert np.std(b) == pytest.approx(model.cal.ball_bearing_sigma, rel=0.1)
    assert abs(np.mean(b)) < 1e-3


def test_occluded_ball_and_robot(model) -> None:
    scene = _scene(ball=(4.0, 0.0), robots=[[2.0, 0.0, 0.0], [2.0, 0.9, 0.0]], teams=[1, 0])
    rng = np.random.default_rng(2)
    never = DetectionModel(
        model.geometry,
        replace(
            model.cal,
            ball_false_in_field=0.0,
            ball_false_out_density=(0.0,) * len(model.cal.ball_false_out_density),
            ball_occluded_detect=0.0,
            robot_occluded_detect=0.0,
        ),
    )
    assert all(not never.detect(scene, rng).balls for _ in range(200))
    det = never.detect(scene, rng)
    assert sorted(o.team for o in det.obstacles) == ["cyan", "magenta"]
    tv = truth_view(scene, model.geometry)
    assert not tv.ball.visible and all(r.visible for r in tv.robots)


@pytest.mark.parametrize(
    ("camera_xy", "name"), [((0.0, 0.0), "centre"), ((4.5, 2.8), "near_a_corner")]
)
def test_false_balls_outside_go_with_the_pose_filter(model, camera_xy, name) -> None:
    """Outside false balls come where the hall is: as many as the measured density over the
    outside share of each distance from this camera, all beyond the field (the pose filter
    drops them); a camera near a corner sees more of them than one in the middle."""
    rng = np.random.default_rng(3)
    scene = replace(_scene(ball=(camera_xy[0] - 3.0, camera_xy[1])), camera_pose=[*camera_xy, 0.3])
    n, raw, kept, nearest = 2000, 0, 0, np.inf
    for _ in range(n):
        det = model.detect(scene, rng)
        raw += len(det.balls)
        kept += len(reject_outside_field(det, scene.camera_pose, model.geometry).balls)
        nearest = min([nearest] + [b.distance for b in det.balls if b.confidence == 0.5])
    cal = model.cal
    out = _expected_outside(model, camera_xy)
    seen = 1 - float(cal.ball_miss_rate(3.0))
    assert raw - kept == pytest.approx(n * out, rel=0.1, abs=10), name
    assert kept == pytest.approx(n * (seen + cal.ball_false_in_field), rel=0.05), name
    if name == "centre":  # nothing of the hall nearer than the side line plus the margin
        assert nearest >= model.geometry.half_width + FALSE_BALL_MARGIN_M
        assert _expected_outside(model, (4.5, 2.8)) > 1.1 * out  # more of the hall near


def _expected_outside(model: DetectionModel, camera_xy) -> float:
    """False balls outside per frame the calibration expects for a camera at ``camera_xy``."""
    e = np.array(model.cal.ball_false_out_edges)
    rho = np.array(model.cal.ball_false_out_density)
    sub = (e[:-1, None] + np.diff(e)[:, None] * (np.arange(8) + 0.5) / 8).ravel()
    share = outside_turn_fraction(np.array([camera_xy]), sub, model.geometry)[0]
    return float((rho * np.diff(e) * share.reshape(-1, 8).mean(1)).sum())


def test_line_points_lie_near_the_lines(model) -> None:
    rng = np.random.default_rng(4)
    scene = random_scene(model.geometry, rng)
    det = model.detect(scene, rng)
    p = det.line_points_rcs
    assert len(p) > 20
    x, y, th = scene.camera_pose
    c, s = np.cos(th), np.sin(th)
    fcs = np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], 1)
    d = model.geometry.distance_to_lines(fcs)
    assert np.mean(d < 0.05) > 0.95
    assert np.hypot(p[:, 0], p[:, 1]).max() <= model.cal.line_range_max_m + 0.2


def test_model_is_deterministic_for_a_seed(model) -> None:
    scene = random_scene(model.geometry, np.random.default_rng(5))
    a = model.detect(scene, np.random.default_rng(6))
    b = model.detect(scene, np.random.default_rng(6))
    assert a.balls == b.balls and a.goals == b.goals and a.obstacles == b.obstacles
    assert np.array_equal(a.line_points_rcs, b.line_points_rcs)


def test_model_agrees_with_the_pipeline(world, model) -> None:
    """The same 40 scenes through the renderer + pipeline and through the model."""
    rng = np.random.default_rng(21)
    opts = RenderOptions(noise_sigma=3.0, blur_sigma_px=0.5)
    e_pipe, e_model = PipelineErrors(), PipelineErrors()
    for i in range(40):
        scene = random_scene(world.geometry, rng, n_robots=5, ball_range=(0.5, 8.0))
        score_frame(
            e_pipe,
            world.pipeline.process(world.renderer.render(scene, opts, rng).image, i),
            scene,
            world.geometry,
        )
        score_frame(e_model, model.detect(scene, rng), scene, world.geometry)
    p, m = e_pipe.arrays(), e_model.arrays()
    for key in ("ball_found", "post_found", "robot_found"):
        assert m[key].mean() == pytest.approx(p[key].mean(), abs=0.1), key
    assert m["line_counts"].mean() == pytest.approx(p["line_counts"].mean(), rel=0.35)
    assert m["false_balls"].mean() == pytest.approx(p["false_balls"].mean(), abs=1.0)


def test_shipped_calibration_matches_a_fresh_measurement() -> None:
    shipped = NoiseCalibration.load()
    fresh, _ = measure_calibration(np.random.default_rng(99), n_frames=40)
    for d in (0.75, 1.25, 2.25):
        assert float(fresh.line_keep_rate(d)) == pytest.approx(
            float(shipped.line_keep_rate(d)), rel=0.3
        )
    assert fresh.line_range_max_m == pytest.approx(shipped.line_range_max_m, rel=0.1)
    for d in (1.0, 3.0):  # sigmas agree to within a few mm or a factor of two
        assert abs(float(fresh.ball_sigma(d)) - float(shipped.ball_sigma(d))) < max(
            0.005, float(shipped.ball_sigma(d))
        )
        assert float(fresh.line_sigma(d)) == pytest.approx(float(shipped.line_sigma(d)), rel=0.5)
    assert fresh.ball_false_outside == pytest.approx(shipped.ball_false_outside, abs=1.0)


def test_bad_calibration_files(tmp_path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(CalibrationError, match="not valid JSON"):
        NoiseCalibration.load(bad)
    bad.write_text('{"ball_sigma_d": [1.0]}')
    with pytest.raises(CalibrationError, match="missing or unknown key"):
        NoiseCalibration.load(bad)
    with pytest.raises(CalibrationError, match="cannot read"):
        NoiseCalibration.load(tmp_path / "none.json")
    cal = NoiseCalibration.load()
    with pytest.raises(CalibrationError, match="ball_bearing_sigma"):
        replace(cal, ball_bearing_sigma=float("nan"))
    with pytest.raises(CalibrationError, match=r"ball_miss_p .*must lie in \[0, 1\]"):
        replace(cal, ball_miss_p=(1.5,) * len(cal.ball_miss_p))
    with pytest.raises(CalibrationError, match=r"robot_sigma_m .*must be >= 0"):
        replace(cal, robot_sigma_m=(-0.01,) * len(cal.robot_sigma_m))
    with pytest.raises(CalibrationError, match="line_keep_d: distances must increase"):
        replace(cal, line_keep_d=tuple(reversed(cal.line_keep_d)))
    with pytest.raises(CalibrationError, match="ball_false_out_edges: need increasing"):
        replace(cal, ball_false_out_edges=cal.ball_false_out_edges[:-1])
    with pytest.raises(CalibrationError, match=r"ball_sigma_d and \.ball_sigma_m"):
        replace(cal, ball_sigma_d=cal.ball_sigma_d[:-1])
