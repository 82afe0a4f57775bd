"""MonitorFrame, FieldView and controls: validation, wire form, round trips."""

from __future__ import annotations

import json

import numpy as np
import pytest

from omnisoccer.core import FieldGeometry, load_field
from omnisoccer.hal.detections import BallDetection, Detections
from omnisoccer.monitor import (
    CameraView,
    Control,
    ControlError,
    ControlQueue,
    FieldView,
    FrameError,
    MonitorFrame,
    RobotView,
    SyntheticMatch,
    robots_from_arrays,
)

PNG = b"\x89PNG\r\n\x1a\n" + b"\x00" * 16
JPEG = b"\xff\xd8\xff\xe0" + b"\x00" * 16


def _robot(**kw):
    args = dict(
        robot_id=1,
        team="home",
        preset="omni3",
        kicker_angles_rcs=(0.0, 2.0, 4.0),
        pose_truth=[1.0, 2.0, 0.5],
    )
    args.update(kw)
    return RobotView(**args)


def _frame(**kw):
    args = dict(
        t=1.5,
        score=(1, 0),
        clock=90.0,
        half=1,
        referee="START",
        play_state={"home": "attack"},
        field="persia2003",
        robots=(_robot(),),
        ball_truth=[0.0, 0.0, 0.11],
    )
    args.update(kw)
    return MonitorFrame(**args)


def test_frame_round_trips_through_json_with_image():
    m = SyntheticMatch(np.random.default_rng(3), camera=True)
    for _ in range(5):
        f = m.step()
    text = f.to_json(include_image=True)
    back = MonitorFrame.from_json(text)
    assert back.to_json(include_image=True) == text
    assert back.camera is not None and back.camera.image == f.camera.image
    assert len(back.robots) == 8
    np.testing.assert_allclose(back.robots[3].pose_truth, f.robots[3].pose_truth, atol=1e-4)


def test_wire_form_has_the_documented_keys_and_no_image_bytes():
    f = _frame(camera=CameraView(1, "home", PNG))
    d = json.loads(f.to_json())
    assert set(d) == {
        "t",
        "score",
        "clock",
        "half",
        "referee",
        "play_state",
        "field",
        "robots",
        "ball",
        "ball_fused",
        "ball_conf",
        "opponents",
        "camera",
        "paused",
        "speed",
    }
    assert d["camera"] == {
        "robot": 1,
        "team": "home",
        "mime": "image/png",
        "bytes": len(PNG),
        "detections": None,
    }
    assert d["robots"][0]["truth"] == [1.0, 2.0, 0.5]
    assert d["opponents"] == []


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"pose_truth": [1.0, 2.0]}, r"pose_truth: expected shape \(3,\), got \(2,\)"),
        ({"pose_belief": [1.0, np.nan, 0.0]}, "pose_belief: contains NaN"),
        ({"team": "red"}, "team: expected one of"),
        ({"radius": 0.0}, "radius: expected > 0"),
        ({"target": "abc"}, "target: not numeric"),
    ],
    ids=["short_pose", "nan_belief", "bad_team", "zero_radius", "text_target"],
)
def test_bad_robot_is_rejected_with_a_clear_message(kwargs, message):
    with pytest.raises(FrameError, match=message):
        _robot(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"t": float("inf")}, "frame.t: expected a finite number"),
        ({"score": (1,)}, "frame.score"),
        ({"ball_truth": [0.0, 0.0]}, "frame.ball_truth"),
        ({"ball_confidence": 1.5}, "ball_confidence: expected 0..1"),
        ({"opponents_fused": [[1.0, 2.0, 3.0]]}, "opponents_fused"),
        ({"robots": ("x",)}, r"robots\[0\]: expected RobotView"),
    ],
    ids=["inf_time", "short_score", "2d_ball", "confidence", "3d_opponent", "not_robot"],
)
def test_bad_frame_is_rejected_with_a_clear_message(kwargs, message):
    with pytest.raises(FrameError, match=message):
        _frame(**kwargs)


def test_frame_arrays_are_read_only():
    f = _frame()
    with pytest.raises(ValueError, match="read-only"):
        f.ball_truth[0] = 3.0


def test_camera_mime_and_detections():
    det = Detections(
        t=1.0,
        balls=(BallDetection(0.5, 2.0, 0.8),),
        line_points_rcs=np.array([[1.0, 0.0], [2.0, 0.5]]),
    )
    cam = CameraView(2, "away", JPEG, det)
    assert cam.mime == "image/jpeg"
    assert cam.detections["balls"] == [[0.5, 2.0, 0.8]]
    assert cam.detections["lines"] == [[1.0, 0.0], [2.0, 0.5]]
    with pytest.raises(FrameError, match="not JPEG or PNG"):
        CameraView(2, "away", b"GIF89a....")


def test_field_view_matches_the_geometry():
    geo = FieldGeometry(load_field("persia2003"))
    fv = FieldView.from_geometry(geo)
    assert (fv.length, fv.width) == (12.0, 8.0)
    assert len(fv.segments) == len(geo.segments) == 17
    assert len(fv.arcs) == 5  # centre circle + 4 corners
    assert fv.goals[0][0] == -6.0 and fv.goals[1][0] == 6.0
    assert fv.goals[0][3] == "yellow" and fv.goals[1][3] == "blue"
    assert FieldView.from_dict(json.loads(json.dumps(fv.to_dict()))) == fv


def test_robots_from_arrays_builds_a_team():
    truth = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    robots = robots_from_arrays(
        "away", "omni3", (0.0,), truth, belief=truth + 0.1, roles=("keeper", "attacker")
    )
    assert [r.robot_id for r in robots] == [1, 2]
    assert robots[1].role == "attacker" and robots[1].behaviour == ""
    np.testing.assert_allclose(robots[1].pose_belief, [1.1, 1.1, 1.1])
    with pytest.raises(FrameError, match=r"away.belief: expected shape \(2, 3\)"):
        robots_from_arrays("away", "omni3", (0.0,), truth, belief=np.zeros((3, 3)))


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"kind": "explode"}, "control.kind: expected one of"),
        ({"kind": "speed", "value": "fast"}, "is not a number"),
        ({"kind": "speed", "value": 1000}, "control speed: expected"),
        ({"kind": "seek", "value": -1}, "control seek: expected a time >= 0"),
        ({"kind": "referee", "value": "rm -rf"}, "control referee: expected one of"),
        ({"value": 1}, "missing 'kind'"),
        ([1, 2], "expected an object"),
    ],
    ids=["kind", "speed_text", "speed_range", "seek_negative", "referee", "no_kind", "list"],
)
def test_bad_controls_are_rejected(data, message):
    with pytest.raises(ControlError, match=message):
        Control.from_dict(data)


def test_control_queue_is_fifo_and_bounded():
    q = ControlQueue(maxsize=3)
    assert q.get_nowait() is None
    for v in (1.0, 2.0, 3.0):
        assert q.put(Control("speed", v))
    assert not q.put(Control("pause"))
    assert len(q) == 3
    assert [c.value for c in q.drain()] == [1.0, 2.0, 3.0]
    assert Control.from_dict({"kind": "pause", "value": "ignored"}).value is None
