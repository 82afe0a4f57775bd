"""Frames from the real in-process match: truth beside belief, teams, kickers, recording rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from omnisoccer.logs import LogReader, MatchRecorder
from omnisoccer.match import load_match
from omnisoccer.monitor import FieldView
from omnisoccer.monitor.match_adapter import MatchMonitor, frame_from_match


@pytest.fixture(scope="module")
def match():
    m = load_match("persia2003", "omni3", "omni3-onehead", seed=3)
    m.start()
    m.run(0.5)
    return m


def test_frame_holds_truth_and_belief_of_every_robot(match):
    f = frame_from_match(match)
    truth = match.sim.truth()
    assert len(f.robots) == match.sim.n_robots == 8
    assert [r.team for r in f.robots] == ["home"] * 4 + ["away"] * 4
    assert [r.robot_id for r in f.robots] == [1, 2, 3, 4] * 2
    for i, r in enumerate(f.robots):
        np.testing.assert_allclose(r.pose_truth, truth.robot_poses[i])
        np.testing.assert_allclose(r.pose_belief, match.agents[i].localizer.estimate().pose)
    # truth is not belief: after 0.5 s each estimate is off, but by less than 0.5 m
    err = [np.hypot(*(r.pose_belief[:2] - r.pose_truth[:2])) for r in f.robots]
    assert 0.0 < max(err) < 0.5
    home, away = f.robots[0], f.robots[4]
    assert home.kicker_angles_rcs == pytest.approx((0.0, 2 * math.pi / 3, 4 * math.pi / 3))
    assert away.kicker_angles_rcs == pytest.approx((0.0,))
    np.testing.assert_allclose(f.ball_truth, truth.ball_pos)
    assert f.t == pytest.approx(match.sim.t)
    assert f.field == "persia2003" and f.half == 1
    assert set(f.play_state) == {"home", "away"}


def test_match_monitor_records_at_30_hz_of_sim_time(match, tmp_path):
    path = tmp_path / "match.mcap"
    field = FieldView.from_geometry(match.sim.field)
    with MatchRecorder(path, field) as rec:
        listener = MatchMonitor(recorder=rec, record_hz=30.0)
        match.listeners.append(listener)
        try:
            match.run(1.0)
        finally:
            match.listeners.remove(listener)
    assert listener.frames_built in (30, 31)
    with LogReader(path) as log:
        assert log.frame_count == listener.frames_built
        ts = [lf.frame.t for lf in log.frames()]
    gaps = np.diff(ts)
    assert np.all(np.abs(gaps - 1 / 30) <= match.sim.control_dt + 1e-9)
