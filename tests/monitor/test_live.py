"""A real match played live under the monitor's controls (pause, speed, restart, referee)."""

from __future__ import annotations

import threading
import time

import pytest

from omnisoccer.match import load_match
from omnisoccer.monitor import Control, ControlQueue, play_with_monitor


class _FakeServer:
    """The part of MonitorServer the loop uses; every frame is wanted."""

    def __init__(self):
        self.controls = ControlQueue()
        self.frames = []

    def wants_frame(self):
        return True

    def publish(self, frame):
        self.frames.append(frame)


def _make():
    return load_match("persia2003", "omni3", "omni3-onehead", seed=5)


def test_paced_to_half_real_time():
    srv = _FakeServer()
    t0 = time.monotonic()
    m = play_with_monitor(_make, srv, speed=0.5, seconds=0.4)
    wall = time.monotonic() - t0
    assert m.sim.t == pytest.approx(0.4, abs=0.01)
    assert wall >= 0.75, f"0.4 s at speed 0.5 took only {wall:.2f} s"
    assert srv.frames and srv.frames[-1].speed == 0.5


def test_pause_speed_restart_and_kickoff_change_the_match():
    srv = _FakeServer()
    stop = threading.Event()
    out = {}

    def run():
        out["match"] = play_with_monitor(_make, srv, speed=1.0, stop=stop)

    th = threading.Thread(target=run, daemon=True)
    th.start()
    try:
        deadline = time.monotonic() + 30
        while not srv.frames or srv.frames[-1].t < 0.3:
            assert time.monotonic() < deadline, "the match did not start"
            time.sleep(0.02)
        srv.controls.put(Control("pause"))
        time.sleep(0.3)
        t_paused = srv.frames[-1].t
        time.sleep(0.4)
        assert srv.frames[-1].paused and srv.frames[-1].t == t_paused
        srv.controls.put(Control("referee", "KICKOFF_AWAY"))
        srv.controls.put(Control("speed", 0.25))
        srv.controls.put(Control("resume"))
        time.sleep(0.8)
        last = srv.frames[-1]
        assert not last.paused and last.speed == 0.25
        assert 0.05 < last.t - t_paused < 0.4  # ~0.2 s of play in 0.8 s wall
        assert last.referee == "KICKOFF_AWAY"
        srv.controls.put(Control("restart"))
        time.sleep(0.5)
        assert srv.frames[-1].t < last.t
    finally:
        stop.set()
        th.join(10)
    assert not th.is_alive()
