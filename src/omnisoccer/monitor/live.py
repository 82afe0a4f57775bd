"""A match played live in the monitor: paced to a speed, obeying the page's controls.

This is the loop behind ``omnisoccer match --monitor`` / ``make play``::

    server = MonitorServer(field=FieldView.from_geometry(load_match().sim.field))
    server.start()
    play_with_monitor(lambda: load_match("persia2003", "omni3", "omni3-onehead", seed=1),
                      server, speed=1.0)

Controls: ``pause`` / ``resume``; ``speed`` (simulated s per wall s; the loop sleeps when it
is ahead, and runs flat out when the machine cannot keep up); ``restart`` (a fresh match from
``make_match``); ``referee`` (handed to ``on_referee``; by default kick-offs are given to the
referee through its public ``kick_off``, other commands are not supported by the automatic
referee and are ignored). ``seek`` is for replays and ignored here.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from omnisoccer.monitor.controls import SPEED_RANGE, Control
from omnisoccer.monitor.match_adapter import MatchMonitor, frame_from_match


def default_referee(match: Any, command: str) -> bool:
    """Give a monitor referee command to the automatic referee. Returns whether it applied.

    Kick-offs go through ``Referee.kick_off(team)``; the automatic referee has no public way
    to take the other commands, so they are not applied.
    """
    if command in ("KICKOFF_HOME", "KICKOFF_AWAY"):
        match.referee.kick_off(0 if command.endswith("HOME") else 1)
        return True
    return False


def play_with_monitor(
    make_match: Callable[[], Any],
    server: Any,
    *,
    speed: float = 1.0,
    recorder: Any = None,
    seconds: float | None = None,
    on_referee: Callable[[Any, str], bool] = default_referee,
    stop: threading.Event | None = None,
) -> Any:
    """Play a match paced to ``speed`` x real time, shown in ``server``, until it ends.

    Args:
        make_match: builds a fresh match (called again on ``restart``).
        server: a started MonitorServer (``controls``, ``wants_frame``, ``publish``).
        speed: simulated seconds per wall second, 0.05..100.
        recorder: a MatchRecorder to log the match to, or None.
        seconds: stop after this much simulated time (default: the whole match).
        on_referee: applies a referee command to the match.
        stop: set it to end the loop from another thread.

    Returns:
        The match as it was when the loop ended.
    """
    if not SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]:
        raise ValueError(f"play_with_monitor.speed: expected {SPEED_RANGE}, got {speed}")
    listener = MatchMonitor(server=server, recorder=recorder)
    listener.speed = speed

    def fresh() -> Any:
        m = make_match()
        m.listeners.append(listener)
        m.start()
        return m

    match = fresh()
    anchor = (time.monotonic(), float(match.sim.t))
    played = 0.0
    while not (stop is not None and stop.is_set()):
        for c in server.controls.drain():
            match, changed = _apply(c, match, listener, fresh, on_referee)
            if changed:
                anchor = (time.monotonic(), float(match.sim.t))
        if listener.paused:
            if server.wants_frame():
                server.publish(frame_from_match(match, paused=True, speed=listener.speed))
            if listener.robot_cameras:  # the watched cameras stay live while paused
                listener.serve_cameras(match)
            time.sleep(0.02)
            continue
        t_before = float(match.sim.t)
        match.step()
        played += float(match.sim.t) - t_before
        if match.referee.ended or (seconds is not None and played >= seconds - 1e-9):
            break
        ahead = (float(match.sim.t) - anchor[1]) / listener.speed - (time.monotonic() - anchor[0])
        if ahead > 0.002:
            time.sleep(ahead)
        elif ahead < -0.5:  # cannot keep up: do not try to catch up later in a burst
            anchor = (time.monotonic(), float(match.sim.t))
    return match


def _apply(
    c: Control,
    match: Any,
    listener: MatchMonitor,
    fresh: Callable[[], Any],
    on_referee: Callable[[Any, str], bool],
) -> tuple[Any, bool]:
    """Apply one control; returns (the match, whether the pacing clock must restart)."""
    if c.kind == "pause":
        listener.paused = True
    elif c.kind == "resume":
        listener.paused = False
        return match, True
    elif c.kind == "speed":
        listener.speed = float(c.value)  # type: ignore[arg-type]
        return match, True
    elif c.kind == "restart":
        match.listeners.remove(listener)
        listener.reset()
        return fresh(), True
    elif c.kind == "referee":
        on_referee(match, str(c.value))
    return match, False
