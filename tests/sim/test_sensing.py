"""The compiled sensing call (``sim.camera.sensing.sense_frames``, through
``DetectionModel.detect_many`` and ``CameraRig``) equals the per-robot reference
(``model_reference.detect_reference`` then ``CameraDistortion.apply``) to the bit: on scenes
across the field and in clusters, under the ideal, realistic and harsh profiles, with image
robots between model robots, and over a seeded match."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from omnisoccer.core import FieldGeometry, load_field
from omnisoccer.core.config import CameraTiming, load_robot
from omnisoccer.core.realism import load_realism
from omnisoccer.hal.camera import CameraFrame
from omnisoccer.hal.detections import Detections
from omnisoccer.sim.camera.model import DetectionModel
from omnisoccer.sim.camera.model_reference import detect_reference, kept_floor_points_reference
from omnisoccer.sim.camera.render import RenderOptions
from omnisoccer.sim.camera.scene import Scene
from omnisoccer.sim.camera.sensing import (
    KEEP_BIN_M,
    LINE_BLOCK,
    keep_bounds,
    kept_floor_points,
    line_boxes,
    python_hypot,
)
from omnisoccer.sim.cameras import CameraRig
from omnisoccer.sim.realism import CameraDistortion, as_built, detection_calibration
from omnisoccer.vision.kernels import interp_scalar
from omnisoccer.vision.noise import NoiseCalibration

LATENCY = 0.04


def _same(a: Detections, b: Detections) -> None:
    assert a.t == b.t
    assert a.balls == b.balls
    assert a.goals == b.goals
    assert a.obstacles == b.obstacles
    assert a.line_points_rcs.shape == b.line_points_rcs.shape
    assert np.array_equal(a.line_points_rcs, b.line_points_rcs)


def _world(field: str, profile_name: str, seed: int = 7):
    fc = load_field(field)
    n = 2 * fc.robots_per_team
    profile = load_realism(profile_name)
    world = as_built(profile, fc, [load_robot("omni3")] * n, 0.005, seed)
    cal = detection_calibration(profile, NoiseCalibration.load(), 30.0)
    return profile, world, DetectionModel(FieldGeometry(world.field), cal), n


def _truth(rng: np.random.Generator, g: FieldGeometry, n: int, t: float, cluster: bool):
    """Robots anywhere on the field and its border (false balls outside), or four of them
    within a metre or so (occlusion, hidden posts, merged obstacles)."""
    hx, hy = g.half_length + 0.5, g.half_width + 0.5
    poses = np.column_stack(
        [rng.uniform(-hx, hx, n), rng.uniform(-hy, hy, n), rng.uniform(-4.0, 4.0, n)]
    )
    if cluster:
        poses[1:4, :2] = poses[0, :2] + rng.normal(0.0, 0.6, (3, 2))
    ball = np.array([rng.uniform(-hx, hx), rng.uniform(-hy, hy), 0.11])
    return SimpleNamespace(t=t, robot_poses=poses, ball_pos=ball)


@pytest.mark.parametrize(
    ("field", "profile_name"),
    [
        pytest.param("persia2003", "realistic", id="persia2003_realistic"),
        pytest.param("msl2024", "harsh", id="msl2024_harsh_white_goals"),
        pytest.param("persia2003", "ideal", id="persia2003_ideal"),
    ],
)
def test_batched_frames_equal_the_per_robot_reference(field: str, profile_name: str) -> None:
    profile, world, model, n = _world(field, profile_name)
    rng = np.random.default_rng(11)
    team = np.array([0] * (n // 2) + [1] * (n // 2))
    radius, height = np.full(n, 0.25), np.full(n, 0.7)
    seen = {"false": 0, "true": 0, "in_range": 0, "half_goal": 0, "no_team": 0, "wild": 0}
    for trial in range(40):
        truth = _truth(rng, model.geometry, n, trial / 30.0, cluster=trial % 3 == 0)
        accel = rng.normal(0.0, 2.0, (n, 2))
        d_ref = None if profile.is_ideal else CameraDistortion(profile, world, trial)
        d_got = None if profile.is_ideal else CameraDistortion(profile, world, trial)
        r_ref, r_got = np.random.default_rng(trial), np.random.default_rng(trial)
        want, want_latency = [], []
        for i, scene in enumerate(Scene.all_from_truth(truth, team, radius, height, 0.11)):
            frame = detect_reference(model, scene, r_ref)
            if d_ref is not None:
                frame = d_ref.apply(i, frame, accel[i])
            want.append(frame)
            want_latency.append(LATENCY if d_ref is None else d_ref.latency_s(LATENCY))
        got, latency = model.detect_many(
            truth.t,
            truth.robot_poses,
            truth.ball_pos,
            np.arange(n, dtype=np.int64),
            team,
            radius,
            0.11,
            r_got,
            d_got,
            accel,
            LATENCY,
        )
        for a, b in zip(want, got, strict=True):
            _same(a, b)
            # The arrays handed over with the frame are its objects' numbers.
            assert b.ball_array.tolist() == [[x.bearing, x.distance, x.confidence] for x in b.balls]
            assert b.obstacle_array.tolist() == [
                [x.bearing, x.distance, x.width, x.confidence] for x in b.obstacles
            ]
        assert latency.tolist() == want_latency
        assert r_ref.random() == r_got.random()  # both streams left in the same state
        if d_ref is not None and d_got is not None:
            assert d_ref.rng.random() == d_got.rng.random()
            assert d_ref.wild_frames == d_got.wild_frames
            seen["wild"] += d_got.wild_frames
        for i, frame in enumerate(got):
            seen["false"] += sum(b.confidence in (0.3, 0.5) for b in frame.balls)
            seen["true"] += sum(b.confidence in (0.9, 0.45) for b in frame.balls)
            d = math.dist(truth.robot_poses[i, :2], truth.ball_pos[:2])
            seen["in_range"] += 0.3 < d <= model.cal.ball_range_max_m
            seen["half_goal"] += sum(g.confidence == 0.5 for g in frame.goals)
            seen["no_team"] += sum(o.team is None for o in frame.obstacles)
    # The cases the equality covers: false balls, missed true ones, goals with a post hidden,
    # and under the profiles obstacles of both teams merged into one, and wild frames.
    assert seen["false"] > 0 and seen["true"] < seen["in_range"]
    assert seen["half_goal"] > 0
    if not profile.is_ideal:
        assert seen["no_team"] > 0
    if profile_name == "harsh":
        assert seen["wild"] > 0


def test_one_observer_and_no_ball_equal_the_reference() -> None:
    _, _, model, n = _world("persia2003", "ideal")
    rng = np.random.default_rng(5)
    for trial in range(20):
        truth = _truth(rng, model.geometry, n, 0.5, cluster=trial % 2 == 0)
        scene = Scene.from_truth(truth, trial % n, np.arange(n) % 2, 0.25, 0.7)
        if trial % 4 == 0:
            scene = Scene(scene.camera_pose, None, scene.robots, scene.robot_teams, 0.25, 0.7)
        r1, r2 = np.random.default_rng(trial), np.random.default_rng(trial)
        _same(detect_reference(model, scene, r1), model.detect(scene, r2))
        assert r1.random() == r2.random()


def test_python_hypot_is_cpythons() -> None:
    rng = np.random.default_rng(2)
    for scale in (1e-3, 1.0, 30.0):
        xy = rng.normal(0.0, scale, (20000, 2))
        assert all(python_hypot(x, y) == math.hypot(x, y) for x, y in xy.tolist())
    assert python_hypot(0.0, -0.0) == 0.0 and python_hypot(3.0, 4.0) == 5.0


def test_kept_floor_points_equal_visibility_then_the_share_draw() -> None:
    """The fused kernel (boxes, distances by ``sqrt``, occlusion by cross products, shares by
    their bin's bounds) keeps the twin's points and draws: on the field's lines and scattered
    points, robots near and far and the camera inside one, with the range bounds and robots'
    near edges set to a candidate's exact distance (where ``sqrt`` and ``np.hypot`` may part),
    with and without the bounds (every share then computed)."""
    rng = np.random.default_rng(5)
    g = FieldGeometry(load_field("persia2003"))
    keep_d = np.arange(0.25, 6.0, 0.5)
    keep_v = 0.8 * np.exp(-keep_d / 1.5)
    ties = 0
    for pts in (g.line_points(0.02), g.line_points(0.05), rng.uniform(-7.0, 7.0, (3000, 2))):
        boxes, out = line_boxes(pts), np.empty((len(pts), 2))
        for trial in range(100):
            pose = np.array([*rng.uniform(-7.0, 7.0, 2), rng.uniform(-4.0, 4.0)])
            k = int(rng.integers(0, 9))
            robots = pose[:2] + rng.normal(0.0, 2.0 if trial % 2 else 0.5, (k, 2))
            radius = rng.uniform(0.05, 0.4, k)
            if trial % 5 == 0 and k:
                robots[0] = pose[:2] + rng.normal(0.0, 0.05, 2)  # the camera inside a robot
            lo, hi = rng.uniform(0.0, 1.0), rng.uniform(0.5, 7.0)
            if trial % 3 == 0:  # bounds on candidates' own distances
                d = np.hypot(*(pts - pose[:2]).T)
                near = np.flatnonzero(d < 7.0)
                if len(near) > 1:
                    a, b = sorted(rng.choice(near, 2, replace=False), key=lambda i: d[i])
                    lo, hi = float(d[a]), float(d[b])
                    if k:
                        c = int(rng.choice(near))
                        radius[0] = float(np.hypot(*(robots[0] - pose[:2]))) - float(d[c])
                    dx, dy = (pts[b] - pose[:2]).tolist()
                    ties += math.sqrt(dx * dx + dy * dy) != d[b]
            scale = None if trial % 2 else 2.5
            for bounds in (keep_bounds(keep_d, keep_v, scale, hi), np.empty((0, 2))):
                r_ref, r_got = np.random.default_rng(trial), np.random.default_rng(trial)
                want = kept_floor_points_reference(
                    pts, pose, lo, hi, robots, radius, keep_d, keep_v, scale, r_ref
                )
                n = kept_floor_points(
                    pts, boxes, pose, lo, hi, robots, radius, keep_d, keep_v,
                    scale is not None, scale or 1.0, bounds, r_got, out, 0,
                )  # fmt: skip
                assert n == len(want) and np.array_equal(out[:n], want)
                assert r_ref.random() == r_got.random()
    assert ties > 0  # some bound really lay where sqrt and np.hypot part


def test_keep_bounds_hold_every_share_in_their_bin() -> None:
    """Each range bin's bounds hold the share at any range in it (its edges, the knots and
    random ranges), scaled or not; a table they cannot bound gets none."""
    rng = np.random.default_rng(8)
    for trial in range(20):
        keep_d = np.sort(rng.uniform(0.0, 6.0, int(rng.integers(1, 12))))
        if trial % 4 == 0 and len(keep_d) > 2:
            keep_d[1] = keep_d[2]  # a step
        keep_v = rng.uniform(0.0, 1.0, len(keep_d))
        scale = None if trial % 2 else 2.5
        bounds = keep_bounds(keep_d, keep_v, scale, 6.0)
        d = np.r_[rng.uniform(0.0, 6.0, 3000), keep_d, np.arange(601) * KEEP_BIN_M]
        d = np.r_[d, np.nextafter(d, 0.0), np.nextafter(d, 9.0)]
        per_bin = 1.0 / KEEP_BIN_M  # as the kernel finds the bin
        for x in d[(d >= 0.0) & (d <= 6.0)].tolist():
            share = interp_scalar(x, keep_d, keep_v)
            if scale is not None:
                share = min(share * scale, 1.0)
            # its own bin, and the neighbour a distance rounded by far less than 1e-10 m finds
            for b in {int(x * per_bin), int((x - 1e-10) * per_bin), int((x + 1e-10) * per_bin)}:
                if 0 <= b < len(bounds):
                    assert bounds[b, 0] <= share <= bounds[b, 1], (x, b)
    bad = np.array([0.0, np.nan])
    assert keep_bounds(np.array([0.0, 1.0]), bad, None, 6.0).shape == (0, 2)
    assert keep_bounds(np.array([0.0, 1.0]), np.ones(2), -1.0, 6.0).shape == (0, 2)


class _DrawingCamera:
    """An image camera stand-in whose frames draw from the rig's stream (as rendering does)."""

    options = RenderOptions()

    def render(self, robot, scene, rng, settings=None, accel_rcs=None) -> CameraFrame:
        image = np.full((8, 8, 3), int(rng.integers(0, 256)), np.uint8)
        return CameraFrame(image, scene.t, robot, 0, 0.01, 1.0)


def test_a_rig_with_image_robots_between_draws_as_the_per_robot_rig() -> None:
    profile, world, model, n = _world("persia2003", "realistic")
    team, timing = (
        np.array([0] * (n // 2) + [1] * (n // 2)),
        CameraTiming(rate_hz=30.0, latency_s=LATENCY),
    )

    def rig() -> CameraRig:
        return CameraRig(
            team,
            np.full(n, 0.25),
            np.full(n, 0.7),
            0.11,
            timing,
            model,
            np.random.default_rng(4),
            _DrawingCamera(),  # type: ignore[arg-type]
            image_robots=(2, 5),
            distortion=CameraDistortion(profile, world, 4),
        )

    batched, reference = rig(), rig()
    reference.use_reference()
    assert batched.model is model and reference.model is None
    rng = np.random.default_rng(9)
    truth = _truth(rng, model.geometry, n, 0.0, cluster=True)
    truth.robot_twists_fcs = np.zeros((n, 3))
    frames: list[list] = [[], []]
    for tick in range(60):
        t = tick * 0.005
        truth.t = t
        truth.robot_poses = truth.robot_poses + rng.normal(0.0, 0.01, (n, 3))
        truth.robot_twists_fcs = rng.normal(0.0, 0.5, (n, 3))
        for out, cams in zip(frames, (batched, reference), strict=True):
            cams.capture(t, truth)
            out.extend(cams.arrived(t))
    assert len(frames[0]) == len(frames[1]) > 2 * n
    for (i, a), (j, b) in zip(*frames, strict=True):
        assert i == j
        if isinstance(a, CameraFrame):
            assert np.array_equal(a.image, b.image)
        else:
            _same(a, b)


def test_a_seeded_match_is_the_same_on_the_reference_path() -> None:
    from omnisoccer.match import load_match

    out = []
    for reference in (False, True):
        match = load_match(seed=2, half_minutes=1.0, robots_per_team=2, realism="realistic")
        if reference:
            match.cameras.use_reference()
        res = match.run(seconds=2.0)
        out.append({k: v for k, v in res.items() if k not in ("rtf", "share")})
    assert out[0] == out[1]


def test_bad_arrays_get_a_clear_error() -> None:
    from omnisoccer.sim.camera.scene import SceneError

    _, _, model, n = _world("persia2003", "ideal")
    poses, team, radius = np.zeros((n, 3)), np.zeros(n, np.int64), np.full(n, 0.25)
    rng = np.random.default_rng(0)
    for observers, p in (([n], poses), ([0], poses[:, :2]), ([-1], poses)):
        with pytest.raises(SceneError, match="detect_many"):
            model.detect_many(0.0, p, np.zeros(3), np.array(observers), team, radius, 0.11, rng)


def test_line_boxes_bound_each_run_of_points() -> None:
    """Each box is its run's least and greatest x and y, the last (shorter) run's too."""
    rng = np.random.default_rng(3)
    for n in (1, LINE_BLOCK, LINE_BLOCK + 1, 5 * LINE_BLOCK - 3):
        pts = rng.uniform(-9.0, 9.0, (n, 2))
        boxes = line_boxes(pts)
        assert boxes.shape == (-(-n // LINE_BLOCK), 4)
        for b, run in enumerate(np.array_split(pts, range(LINE_BLOCK, n, LINE_BLOCK))):
            want = [run[:, 0].min(), run[:, 0].max(), run[:, 1].min(), run[:, 1].max()]
            assert boxes[b].tolist() == want
    assert line_boxes(np.empty((0, 2))).shape == (0, 4)


def test_unpacked_detections_are_what_their_constructors_make() -> None:
    """The model's frames hold detections made without their constructors: each one's
    fields (names, values, types) and the frame's arrays are the constructors'."""
    import dataclasses

    from omnisoccer.hal.detections import BallDetection, GoalDetection, ObstacleDetection
    from omnisoccer.vision.colour import TEAM_MARKERS

    _, _, model, n = _world("persia2003", "realistic")
    rng = np.random.default_rng(3)
    kinds = {"balls": BallDetection, "goals": GoalDetection, "obstacles": ObstacleDetection}
    counts = dict.fromkeys(kinds, 0)
    for trial in range(10):
        truth = _truth(rng, model.geometry, n, 0.5, cluster=trial % 2 == 0)
        frames, _ = model.detect_many(
            0.5, truth.robot_poses, truth.ball_pos, np.arange(n), np.arange(n) % 2,
            np.full(n, 0.25), 0.11, rng,
        )  # fmt: skip
        for det in frames:
            for name, cls in kinds.items():
                for obj in getattr(det, name):
                    counts[name] += 1
                    built = cls(**{f.name: getattr(obj, f.name) for f in dataclasses.fields(cls)})
                    assert vars(obj) == vars(built)
                    assert [type(v) for v in vars(obj).values()] == [
                        type(v) for v in vars(built).values()
                    ]
            rebuilt = Detections(det.t, det.balls, det.goals, det.obstacles, det.line_points_rcs)
            for a in ("ball_array", "obstacle_array"):
                assert np.array_equal(getattr(det, a), getattr(rebuilt, a))
                assert not getattr(det, a).flags.writeable
            # The team codes handed over are those the objects' markers give.
            for colours in (TEAM_MARKERS, ("cyan",), ("cyan", "magenta")):
                codes = det.team_codes(colours)
                assert codes.tolist() == rebuilt.team_codes(colours).tolist()
                assert codes.dtype == np.float64 and not codes.flags.writeable
    assert min(counts.values()) > 0
