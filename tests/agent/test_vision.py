"""RobotVision: the pipeline on the robot, from its files; bad files and bad frames."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from omnisoccer.agent import AgentParams, RobotAgent, RobotVision, VisionConfig, VisionConfigError
from omnisoccer.agent.vision import load_vision_colours
from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal import CameraFrame, HalInput, SensorFrame
from omnisoccer.sim.camera.evaluation import PipelineErrors, score_frame
from omnisoccer.sim.camera.render import OmniRenderer, RenderOptions
from omnisoccer.sim.camera.scene import make_clutter, random_scene
from omnisoccer.sim.camera.training import default_colour_table
from omnisoccer.vision.mirror import load_camera

N_FRAMES = 60


@pytest.fixture(scope="module")
def geometry() -> FieldGeometry:
    return FieldGeometry(load_field("persia2003"))


@pytest.fixture(scope="module")
def renderer(geometry) -> OmniRenderer:
    clutter = make_clutter(geometry, np.random.default_rng(11), n_people=30, orange_fraction=0.4)
    return OmniRenderer(load_camera("omni3"), geometry, clutter)


@pytest.fixture(scope="module")
def vision(geometry) -> RobotVision:
    return RobotVision(2, geometry.config)


def test_the_shipped_colour_table_is_the_one_trained_on_rendered_frames() -> None:
    """``vision/colours-omni3.npz`` is what ``omnisoccer vision train-colours`` writes by
    default: the simulator's default table, to the cell."""
    shipped, trained = load_vision_colours(VisionConfig()), default_colour_table()
    assert np.array_equal(shipped.table, trained.table) and shipped.names == trained.names


@pytest.fixture(scope="module")
def errors(geometry, renderer, vision) -> PipelineErrors:
    """60 random scenes (ball 0.5-6 m, 2-7 robots, noise and blur, spectators) as camera
    frames of robot 2, through its RobotVision, scored against the truth."""
    rng = np.random.default_rng(21)
    opts = RenderOptions(noise_sigma=3.0, blur_sigma_px=0.5)
    err = PipelineErrors()
    for k in range(N_FRAMES):
        scene = random_scene(geometry, rng, n_robots=int(rng.integers(2, 8)), ball_range=(0.5, 6.0))
        image = renderer.render(scene, opts, rng).image
        t = 0.5 + k / 30
        det = vision.process(CameraFrame(image, t=t, robot=2, seq=k))
        assert det is not None and det.t == t  # stamped with the capture time
        score_frame(err, det, scene, geometry)
    return err


def test_the_ball_within_3_percent_and_1_degree_up_to_4m(errors) -> None:
    a = errors.arrays()
    near = a["ball_dist"] <= 4.0
    assert near.sum() >= 25
    assert a["ball_found"][near].mean() >= 0.95
    ok = near & a["ball_found"].astype(bool)
    rel = np.abs(a["ball_dist_err"][ok] / a["ball_dist"][ok])
    assert rel.max() < 0.03
    assert np.degrees(np.abs(a["ball_bearing_err"][ok])).max() < 1.0


def test_the_posts_within_half_a_degree(errors) -> None:
    a = errors.arrays()
    assert a["post_found"].size >= 40 and a["post_found"].mean() >= 0.95
    found = a["post_found"].astype(bool)
    assert np.degrees(np.abs(a["post_err"][found])).max() < 0.5


def test_every_frame_was_processed_and_timed(errors, vision) -> None:
    assert vision.stats.frames >= N_FRAMES and vision.stats.refused_total == 0
    assert vision.stats.dropped == 0 and vision.stats.seconds > 0


# ------------------------------------------------------------------ bad files
def _write(path, data: bytes):
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    ("make", "says"),
    [
        (lambda d: VisionConfig(colours=d / "none.npz"), r"colour table: .*none\.npz: no such"),
        (
            lambda d: VisionConfig(colours=_write(d / "junk.npz", b"not a zip")),
            r"colour table: .*junk\.npz: not a colour table",
        ),
        (lambda d: VisionConfig(camera="omni9"), r"camera calibration omni9: no camera preset"),
        (
            lambda d: VisionConfig(camera=d / "gone.toml"),
            r"camera calibration .*gone\.toml: .*cannot read",
        ),
        (
            lambda d: VisionConfig(camera=_write(d / "bad.toml", b"[mirror]\na = ")),
            r"bad\.toml: not valid TOML",
        ),
        (
            lambda d: VisionConfig(camera=_write(d / "half.toml", b"[mirror]\na = 0.028\n")),
            r"half\.toml: missing or unknown key",
        ),
        (
            lambda d: VisionConfig(camera=d / "cam.yaml"),
            r"camera calibration .*cam\.yaml: .*no such calibration file",
        ),
    ],
    ids=["no-table", "junk-table", "no-preset", "no-toml", "bad-toml", "half-toml", "no-yaml"],
)
def test_a_missing_or_malformed_file_names_itself(tmp_path, geometry, make, says) -> None:
    with pytest.raises(VisionConfigError, match=says):
        RobotVision(0, geometry.config, make(tmp_path))


def test_a_saved_table_and_a_camera_file_are_loaded(tmp_path, geometry) -> None:
    default_colour_table().save(tmp_path / "mine.npz")
    cam = tmp_path / "cam.toml"
    cam.write_text(
        "[mirror]\na = 0.028\nb = 0.023\nrim_radius = 0.022\n[camera]\nwidth = 320\nheight = 240\n"
    )
    v = RobotVision(0, geometry.config, VisionConfig(camera=cam, colours=tmp_path / "mine.npz"))
    assert v.size == (320, 240)


def test_a_bad_agent_vision_config_fails_when_the_robot_is_built(tmp_path, geometry) -> None:
    params = AgentParams(vision=VisionConfig(colours=tmp_path / "none.npz"))
    with pytest.raises(VisionConfigError, match=r"none\.npz"):
        _agent(geometry, params)


# ------------------------------------------------------------------ bad frames
def test_bad_frames_are_refused_and_counted_never_raised(geometry, renderer) -> None:
    v = RobotVision(1, geometry.config)
    rng = np.random.default_rng(5)
    good = renderer.render(random_scene(geometry, rng)).image
    assert v.process(CameraFrame(good, t=1.0, robot=1, seq=1)) is not None
    assert v.process(CameraFrame(good[:240], t=1.1, robot=1, seq=2)) is None  # wrong size
    assert "frame of size 640x240, the camera's is 640x480" in v.stats.last_error
    assert v.process(CameraFrame(good, t=1.2, robot=3, seq=3)) is None  # another robot's
    assert v.process(CameraFrame(good, t=0.9, robot=1, seq=4)) is None  # older than the last
    assert v.stats.refused == {"size": 1, "robot": 1, "stale": 1}
    assert v.process(CameraFrame(good, t=1.3, robot=1, seq=6)) is not None
    assert v.stats.frames == 2 and v.stats.dropped == 4  # frames 2-5 never reached it


# ------------------------------------------------------------------ in the agent
def _agent(geometry: FieldGeometry, params: AgentParams, robot: int = 0) -> RobotAgent:
    return RobotAgent(
        robot,
        0,
        load_robot("omni3"),
        geometry,
        np.array([-2.0, 1.0, 0.5]),
        +1,
        np.random.default_rng(0),
        params,
    )


def _stand_still(agent: RobotAgent, until: float) -> None:
    """Sensor frames of a robot that does not move, one per control period up to ``until``."""
    cfg = agent.config
    n_free = 0 if cfg.free_wheels is None else len(cfg.free_wheels.angles_deg)
    frames = [
        SensorFrame(
            t=k * 0.005,
            robot=agent.robot,
            drive_ticks=np.zeros(len(cfg.wheels.angles_deg), np.int64),
            free_ticks=np.zeros(n_free, np.int64),
            kicker_ready=np.ones(3, bool),
            ball_in_mouth=-1,
        )
        for k in range(round(until / 0.005) + 1)
    ]
    agent.on_hal_input(HalInput(frames=frames))


def test_the_agent_runs_its_pipeline_on_every_image(geometry, renderer) -> None:
    """Images through the pipeline become observations as model detections do; without a
    pipeline they are counted as unused; a bad frame yields no observation and no error."""
    from omnisoccer.sim.camera.scene import Scene

    rng = np.random.default_rng(9)
    scene = Scene(camera_pose=[-2.0, 1.0, 0.5], ball_pos=[-0.5, 1.5, 0.11])
    image = renderer.render(scene, RenderOptions(noise_sigma=3.0), rng).image
    frames = [CameraFrame(image, t=0.1 * (k + 1), robot=0, seq=k) for k in range(2)]
    seeing = _agent(geometry, AgentParams(vision=VisionConfig()))
    _stand_still(seeing, 0.25)  # odometry up to now: localization takes frames up to it
    seen = seeing.on_hal_input(HalInput(images=frames), now=0.25)
    assert len(seen) == 2 and all(o is not None for o in seen)
    assert seeing.vision.stats.frames == 2
    ball = seeing.local.own_ball(0.25)
    assert ball is not None and np.hypot(*(np.asarray(ball)[:2] - [-0.5, 1.5])) < 0.1
    bad = dataclasses.replace(frames[1], image=image[:100], t=0.3)
    assert seeing.on_hal_input(HalInput(images=(bad,)), now=0.35) == ()
    assert seeing.vision.stats.refused == {"size": 1}

    blind = _agent(geometry, AgentParams())
    _stand_still(blind, 0.25)
    assert blind.vision is None
    assert blind.on_hal_input(HalInput(images=frames), now=0.25) == ()
    assert blind.images_unused == 2


def test_the_robot_sets_its_exposure_from_what_it_sees() -> None:
    from omnisoccer.core.config import load_field
    from omnisoccer.core.field import FieldGeometry
    from omnisoccer.hal.camera import CameraSettings
    from omnisoccer.sim.camera.render import OmniRenderer, RenderOptions
    from omnisoccer.sim.camera.scene import random_scene

    cfg = load_field("persia2003")
    vision = RobotVision(0, cfg)
    renderer = OmniRenderer(vision.camera, FieldGeometry(cfg))
    scene = random_scene(renderer.geometry, np.random.default_rng(3))
    dark = RenderOptions(brightness=0.5)
    t = 0.0
    for _ in range(10):  # each frame taken with what the robot asked for after the last
        s = vision.camera_settings
        img = renderer.render(scene, dark, settings=s).image
        t += 1 / 30
        frame = CameraFrame(img, t, 0, exposure_s=s.exposure_s, gain=s.gain)
        assert vision.process(frame) is not None
    assert vision.camera_settings.exposure_product == pytest.approx(2.0, rel=0.02)
    assert vision.exposure.level == pytest.approx(135.0, rel=0.02)
    fixed = RobotVision(0, cfg, VisionConfig(exposure=None))  # no auto-exposure
    assert fixed.camera_settings is None
    assert CameraSettings() == CameraSettings(0.01, 1.0)
