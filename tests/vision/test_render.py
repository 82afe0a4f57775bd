"""Synthetic omni camera: geometry of what is drawn, occlusion, determinism, bad scenes."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.sim.camera.materials import Material
from omnisoccer.sim.camera.render import RenderOptions
from omnisoccer.sim.camera.scene import Scene, SceneError, random_scene


def _scene(**kw) -> Scene:
    base = dict(
        camera_pose=[0.0, 0.0, 0.0],
        ball_pos=[2.0, 1.0, 0.11],
        robots=np.zeros((0, 3)),
        robot_teams=np.zeros(0, int),
        robot_radius=np.zeros(0),
        robot_height=np.zeros(0),
    )
    base.update(kw)
    return Scene(**base)


def test_ball_drawn_where_the_model_projects_it(world) -> None:
    for pose, ball in (([0, 0, 0], [2.0, 1.0]), ([1, -2, 2.0], [-1.0, 1.5]), ([3, 3, -1], [5, 1])):
        scene = _scene(camera_pose=pose, ball_pos=[*ball, 0.11])
        frame = world.renderer.render(scene)
        v, u = np.nonzero(frame.labels == Material.BALL)
        assert u.size > 10
        x, y, th = pose
        rel = np.array(ball) - [x, y]
        rcs = [
            np.cos(th) * rel[0] + np.sin(th) * rel[1],
            -np.sin(th) * rel[0] + np.cos(th) * rel[1],
        ]
        centre = world.camera.floor_to_pixels(np.array(rcs), 0.11)
        assert np.hypot(u.mean() - centre[0], v.mean() - centre[1]) < 1.0  # px


def test_line_pixels_lie_on_field_lines(world) -> None:
    rng = np.random.default_rng(3)
    r = world.renderer
    for _ in range(3):
        scene = random_scene(world.geometry, rng, n_robots=0)
        frame = r.render(scene)
        idx = np.flatnonzero(frame.labels.ravel() == Material.LINE)
        assert idx.size > 100
        floor = world.camera.pixels_to_floor(np.stack([idx % 640, idx // 640], 1).astype(float))
        x, y, th = scene.camera_pose
        c, s = np.cos(th), np.sin(th)
        fcs = np.stack(
            [x + c * floor[:, 0] - s * floor[:, 1], y + s * floor[:, 0] + c * floor[:, 1]], 1
        )
        d = world.geometry.distance_to_lines(fcs)
        # Half the 5 cm line plus one 1 cm raster cell (marks are discs of 5 cm radius).
        assert np.mean(d <= 0.025 + 0.015) > 0.98


def test_robot_hides_the_ball_behind_it(world) -> None:
    seen = world.renderer.render(_scene(ball_pos=[3.0, 0.0, 0.11]))
    hidden = world.renderer.render(
        _scene(
            ball_pos=[3.0, 0.0, 0.11],
            robots=[[1.5, 0.0, 0.0]],
            robot_teams=[1],
            robot_radius=[0.25],
            robot_height=[0.75],
        )
    )
    assert (seen.labels == Material.BALL).sum() > 20
    assert (hidden.labels == Material.BALL).sum() == 0
    assert (hidden.labels == Material.ROBOT).sum() > 500
    assert (hidden.labels == Material.MARKER_CYAN).sum() > 50


def test_goal_colours_and_own_body(world) -> None:
    frame = world.renderer.render(_scene(camera_pose=[0.0, 0.0, 0.0]))
    lab = frame.labels
    # From the centre spot facing +x: blue goal (+x) at the image top, yellow at the bottom.
    v_blue = np.nonzero(lab == Material.GOAL_BLUE)[0]
    v_yellow = np.nonzero(lab == Material.GOAL_YELLOW)[0]
    assert v_blue.size > 50 and v_yellow.size > 50
    assert v_blue.mean() < world.camera.cy < v_yellow.mean()
    assert lab[240, 320] == Material.OWN_BODY
    assert lab[0, 0] == Material.NONE


def test_render_is_deterministic_for_a_seed(world) -> None:
    opts = RenderOptions(noise_sigma=4.0, blur_sigma_px=0.7, brightness=0.9)
    scene = random_scene(world.geometry, np.random.default_rng(5))
    a = world.renderer.render(scene, opts, np.random.default_rng(9)).image
    b = world.renderer.render(scene, opts, np.random.default_rng(9)).image
    c = world.renderer.render(scene, opts, np.random.default_rng(10)).image
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8


def test_lighting_changes_brightness(world) -> None:
    scene = random_scene(world.geometry, np.random.default_rng(6))
    dark = world.renderer.render(scene, RenderOptions(brightness=0.6)).image
    ref = world.renderer.render(scene).image
    valid = world.renderer.valid_mask
    assert dark[valid].mean() == pytest.approx(0.6 * ref[valid].mean(), rel=0.03)


def test_noise_needs_an_rng(world) -> None:
    with pytest.raises(ValueError, match="needs an rng"):
        world.renderer.render(_scene(), RenderOptions(noise_sigma=2.0))


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"camera_pose": [0.0, 0.0]}, "camera_pose"),
        ({"ball_pos": [np.nan, 0, 0.11]}, "NaN"),
        (
            {
                "robots": [[0, 0, 0]],
                "robot_teams": [2],
                "robot_radius": [0.25],
                "robot_height": [0.7],
            },
            "robot_teams",
        ),
        (
            {
                "robots": [[0, 0, 0]],
                "robot_teams": [0],
                "robot_radius": [-1],
                "robot_height": [0.7],
            },
            "robot_radius",
        ),
    ],
    ids=["short-pose", "nan-ball", "bad-team", "negative-radius"],
)
def test_bad_scenes_are_named(kw, match) -> None:
    with pytest.raises(SceneError, match=match):
        _scene(**kw)


def test_spectators_drawn_where_their_cylinders_are(world) -> None:
    """Every shirt pixel's ray meets that person's cylinder between 50 % and 85 % of height
    (the compiled painter against the numpy ray-cylinder intersection)."""
    from omnisoccer.sim.camera.render import OmniRenderer
    from omnisoccer.sim.camera.scene import Clutter
    from omnisoccer.sim.camera.shapes import ray_vertical_cylinder

    people = (
        Clutter("person", 7.5, 1.0, "red", 0.22, 1.7),
        Clutter("person", 2.0, -5.6, "orange", 0.2, 1.0),
    )
    r = OmniRenderer(world.camera, world.geometry, people)
    scene = _scene(camera_pose=[3.0, 0.5, 0.4])
    labels = r.render(scene).labels
    th = 0.4
    for person, mat in zip(people, (Material.SHIRT_RED, Material.SHIRT_ORANGE), strict=True):
        v, u = np.nonzero(labels == mat)
        assert u.size > 30
        d = r.rays[v, u].astype(float)
        d_fcs = np.stack(
            [
                np.cos(th) * d[:, 0] - np.sin(th) * d[:, 1],
                np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1],
                d[:, 2],
            ],
            1,
        )
        origin = np.array([3.0, 0.5, world.camera.viewpoint_height])
        t, z = ray_vertical_cylinder(
            origin, d_fcs, person.x, person.y, person.radius, 0.0, person.height
        )
        assert np.all(np.isfinite(t))
        assert np.all((z >= 0.5 * person.height - 1e-6) & (z <= 0.85 * person.height + 1e-6))


def test_scenes_from_one_truth_are_each_robots_view() -> None:
    """Scene.all_from_truth gives, for every robot, the scene Scene.from_truth gives it (the
    others' poses, teams and sizes without the observer); a bad truth is named as before."""
    from types import SimpleNamespace

    poses = np.array([[0.0, 0.0, 0.1], [1.0, 2.0, -1.0], [3.0, -1.0, 2.0]])
    truth = SimpleNamespace(t=1.5, robot_poses=poses, ball_pos=np.array([0.5, 0.5, 0.11]))
    teams, radius, height = np.array([0, 0, 1]), np.array([0.25, 0.24, 0.26]), 0.75
    scenes = Scene.all_from_truth(truth, teams, radius, height, 0.11)
    assert len(scenes) == 3
    for i, scene in enumerate(scenes):
        one = Scene.from_truth(truth, i, teams, radius, height, 0.11)
        others = [j for j in range(3) if j != i]
        np.testing.assert_array_equal(scene.camera_pose, poses[i])
        np.testing.assert_array_equal(scene.robots, poses[others])
        np.testing.assert_array_equal(scene.robot_teams, teams[others])
        np.testing.assert_array_equal(scene.robot_radius, radius[others])
        np.testing.assert_array_equal(scene.robot_height, [0.75, 0.75])
        assert (scene.t, scene.ball_radius) == (1.5, 0.11)
        for name in ("camera_pose", "robots", "robot_teams", "robot_radius", "ball_pos"):
            np.testing.assert_array_equal(getattr(one, name), getattr(scene, name))
    bad = SimpleNamespace(t=0.0, robot_poses=poses, ball_pos=np.array([np.nan, 0.0, 0.11]))
    with pytest.raises(SceneError, match="ball_pos"):
        Scene.all_from_truth(bad, teams, radius, height)
    with pytest.raises(SceneError, match="observer"):
        Scene.from_truth(truth, 3, teams, radius, height)


def test_the_camera_settings_scale_the_image(world) -> None:
    from omnisoccer.hal.camera import CameraSettings
    from omnisoccer.sim.camera.materials import PALETTE

    scene = _scene()
    ref = world.renderer.render(scene)
    same = world.renderer.render(scene, settings=CameraSettings())
    np.testing.assert_array_equal(same.image, ref.image)  # the reference settings: no change
    dim = RenderOptions(brightness=0.5)
    # Half the light and twice the exposure (or gain, or both) give the reference image back.
    for s in (CameraSettings(0.02), CameraSettings(0.01, 2.0), CameraSettings(0.005, 4.0)):
        back = world.renderer.render(scene, dim, settings=s)
        assert np.abs(back.image.astype(int) - ref.image).max() <= 1
    carpet = ref.labels == Material.CARPET
    wb = world.renderer.render(scene, settings=CameraSettings(white_balance=(1.0, 1.0, 0.5)))
    assert wb.image[carpet][:, 2].mean() == pytest.approx(PALETTE[Material.CARPET][2] / 2, abs=1)
    bright = world.renderer.render(scene, settings=CameraSettings(0.03))  # clipped at 255
    assert bright.image[ref.labels == Material.LINE].min() == 255


def test_sensor_noise_rises_with_the_gain(world) -> None:
    from omnisoccer.hal.camera import CameraSettings

    scene = _scene()
    opts = RenderOptions(noise_sigma=4.0, brightness=1 / 3)
    carpet = world.renderer.render(scene).labels == Material.CARPET
    # A third of the light, made up by exposure (3 x) or by gain (3 x).
    by_exposure = world.renderer.render(scene, opts, np.random.default_rng(1), CameraSettings(0.03))
    gained = CameraSettings(0.01, 3.0)
    by_gain = world.renderer.render(scene, opts, np.random.default_rng(1), gained)
    for frame, sigma in ((by_exposure, 4.0), (by_gain, 12.0)):  # the noise x gain
        green = frame.image[carpet][:, 1].astype(float)
        assert green.mean() == pytest.approx(135.0, abs=1.0)
        assert green.std() == pytest.approx(sigma, rel=0.1)


def test_light_varies_across_the_field(world) -> None:
    scene = _scene(camera_pose=[0.0, 0.0, 0.0])
    ref = world.renderer.render(scene)
    lit = world.renderer.render(scene, RenderOptions(light_gradient=(0.05, 0.0)))
    carpet = ref.labels == Material.CARPET
    # Floor points ahead (+x) are lit brighter, behind darker: the floor point of each pixel.
    v, u = np.nonzero(carpet)
    rcs = world.camera.pixels_to_floor(np.stack([u, v], 1).astype(float))
    want = np.clip(135 * (1 + 0.05 * rcs[:, 0]), 0, 255)
    got = lit.image[v, u, 1].astype(float)
    ok = np.isfinite(want)
    assert np.abs(got[ok] - want[ok]).max() <= 1.0
    spot = RenderOptions(light_spots=((2.0, 0.0, 0.5, -0.5),))
    dark = world.renderer.render(scene, spot)
    at = world.camera.floor_to_pixels(np.array([2.0, 0.0]))
    assert dark.image[round(at[1]), round(at[0]), 1] == pytest.approx(135 / 2, abs=1)
    np.testing.assert_array_equal(dark.labels, ref.labels)  # light changes colours only
