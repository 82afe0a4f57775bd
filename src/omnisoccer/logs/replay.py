"""Play a match log back into a :class:`~omnisoccer.monitor.MonitorServer`, with seek.

The player runs in its own thread and obeys the monitor's controls: ``pause``, ``resume``,
``speed``, ``restart`` (seek to the start) and ``seek`` (log time, s). ``referee`` controls
are ignored (a log cannot be changed). Frames carry the player's own paused/speed state so
the page shows it. At the end the player pauses on the last frame (or loops with ``loop``).
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Iterator
from typing import Any

from omnisoccer.logs.reader import LoggedFrame, LogReader
from omnisoccer.monitor.controls import SPEED_RANGE, Control


class ReplayPlayer:
    """Replays ``reader`` into ``server`` in (scaled) real time.

    Args:
        reader: an open log.
        server: a started monitor server (anything with ``publish`` and ``controls``).
        speed: log seconds per wall second.
        start: log time to start at (s); the log's start by default.
        loop: start over at the end instead of pausing.
    """

    def __init__(
        self,
        reader: LogReader,
        server: Any,
        *,
        speed: float = 1.0,
        start: float | None = None,
        loop: bool = False,
    ) -> None:
        if not SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]:
            raise ValueError(f"ReplayPlayer.speed: expected {SPEED_RANGE}, got {speed}")
        self.reader = reader
        self.server = server
        self.speed = float(speed)
        self.loop = loop
        self.paused = False
        self.position = reader.start if start is None else float(start)
        self.seeks = 0
        self.published = 0
        self.last_seek_s = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._it: Iterator[LoggedFrame] | None = None
        self._next: LoggedFrame | None = None
        self._shown: LoggedFrame | None = None
        self._clock: tuple[float, float] = (0.0, 0.0)  # (wall, log) anchor

    # ---------------------------------------------------------------- control
    def seek(self, t: float) -> LoggedFrame:
        """Jump to log time ``t`` (s) and publish the frame there. Returns it."""
        t0 = time.perf_counter()
        t = min(max(float(t), self.reader.start), self.reader.end)
        self._it = self.reader.frames(t)
        lf = next(self._it, None)
        if lf is None:  # past the last frame
            lf = self.reader.seek(self.reader.end)
        self._publish(lf)
        self._next = next(self._it, None)
        self.position = lf.log_t
        self._clock = (time.monotonic(), lf.log_t)
        self.seeks += 1
        self.last_seek_s = time.perf_counter() - t0
        return lf

    def apply(self, control: Control) -> None:
        """Obey one monitor control (the shown frame is re-sent, so the page sees the new
        paused/speed state at once)."""
        if control.kind in ("pause", "resume", "speed"):
            self._apply_state(control)
            if self._shown is not None:
                self._publish(self._shown)
        elif control.kind == "restart":
            self.seek(self.reader.start)
        elif control.kind == "seek":
            self.seek(float(control.value))  # type: ignore[arg-type]

    def _apply_state(self, control: Control) -> None:
        if control.kind == "pause":
            self.paused = True
        elif control.kind == "resume":
            self.paused = False
            self._clock = (time.monotonic(), self.position)
        elif control.kind == "speed":
            self.speed = float(control.value)  # type: ignore[arg-type]
            self._clock = (time.monotonic(), self.position)

    def _publish(self, lf: LoggedFrame) -> None:
        frame = dataclasses.replace(lf.frame, paused=self.paused, speed=self.speed)
        self.server.publish(frame)
        self._shown = lf
        self.published += 1

    # ---------------------------------------------------------------- loop
    def step(self) -> bool:
        """Publish the next frame if it is due. Returns False at the end of the log."""
        if self._it is None:
            self.seek(self.position)
        if self.paused:
            return True
        if self._next is None:
            if self.loop:
                self.seek(self.reader.start)
                return True
            self.paused = True
            return False
        wall0, log0 = self._clock
        due = wall0 + (self._next.log_t - log0) / self.speed
        now = time.monotonic()
        if due > now:
            time.sleep(min(due - now, 0.02))
            return True
        lf = self._next
        self._next = next(self._it, None)  # type: ignore[arg-type]
        # Behind schedule (high speed): skip frames except the newest due one.
        if self._next is not None and wall0 + (self._next.log_t - log0) / self.speed <= now:
            self.position = lf.log_t
            return True
        self._publish(lf)
        self.position = lf.log_t
        return True

    def _run(self) -> None:
        while not self._stop.is_set():
            for c in self.server.controls.drain():
                self.apply(c)
            self.step()
            if self.paused:
                time.sleep(0.02)

    def start(self) -> threading.Thread:
        """Run in a daemon thread."""
        self.seek(self.position)
        self._thread = threading.Thread(target=self._run, daemon=True, name="replay")
        self._thread.start()
        return self._thread

    def stop(self) -> None:
        """Stop the thread (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None
