"""A running match shown live in the Foxglove app, through foxglove-sdk's WebSocket server.

Usage (what ``omnisoccer match --foxglove`` does)::

    live = LiveView(FieldView.from_geometry(match.sim.field))   # ws://127.0.0.1:8765
    match.listeners.append(live.listener(speed=1.0))           # paced to real time
    match.run()
    live.stop()

The server speaks the Foxglove WebSocket protocol (subprotocol ``foxglove.sdk.v1``);
in the Foxglove app: Open connection, Foxglove WebSocket, ``ws://127.0.0.1:8765``. It
carries the log's Foxglove channels (``/field``, ``/robots``, ``/scene``, ``/tf``,
``/errors``; ``/field`` re-sent every second for viewers that connect later) and, for each
robot that runs on images, its newest camera frame as ``foxglove.RawImage`` on
``/camera/<team>_<id>`` (``rgb8``; built only while a viewer subscribes to it). Log time is
simulation time (ns). Nothing here changes the match: it reads truth, beliefs and frames.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import foxglove
from foxglove.channels import RawImageChannel

from omnisoccer.logs.foxglove import LogClock, SceneChannels, raw_image
from omnisoccer.monitor.frames import FieldView, MonitorFrame


def _next_due(due: float, t: float, dt: float) -> float:
    """The next publishing time after one at ``t`` that was due at ``due`` (s): on the grid,
    or ``dt`` after ``t`` for the first or a late frame."""
    nxt = due + dt
    return nxt if nxt > t else t + dt


class LiveError(RuntimeError):
    """The live server cannot start (the address is taken, not an address ...)."""


class LiveView:
    """foxglove-sdk's live server with a match's channels.

    Args:
        field: the static field.
        host: address to bind (loopback by default).
        port: TCP port (0 picks a free one; :attr:`port` tells which).
        hz: frames per simulated second a listener publishes.
        name: the server's name, shown by the Foxglove app.

    Raises:
        LiveError: if the server cannot start.
    """

    def __init__(
        self,
        field: FieldView,
        *,
        host: str = "127.0.0.1",
        port: int = 8765,
        hz: float = 15.0,
        name: str = "omnisoccer",
    ) -> None:
        if not hz > 0:
            raise ValueError(f"LiveView.hz: expected > 0 Hz, got {hz}")
        self._context = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name=name, host=host, port=port, context=self._context
            )
        except (RuntimeError, OSError, ValueError) as exc:
            raise LiveError(f"Foxglove live server on {host}:{port}: {exc}") from None
        self.host, self.port, self.dt = host, self.server.port, 1.0 / hz
        self.channels = SceneChannels(self._context, field, field_every_ns=1_000_000_000)
        self._cameras: dict[str, RawImageChannel] = {}
        self._seqs: dict[str, int] = {}
        self._log_time = LogClock()  # log time keeps rising across restarts
        self._next_sim = 0.0
        self.frames_published = 0

    @property
    def url(self) -> str:
        """The address to open in the Foxglove app."""
        return f"ws://{self.host}:{self.port}"

    def publish(self, frame: MonitorFrame, images: dict[str, Any] | None = None) -> None:
        """Send one frame, and ``images`` (Foxglove frame id ``home_1`` ... -> a
        ``hal.CameraFrame``: ``image`` (H, W, 3) uint8 RGB, ``seq``), each once per ``seq``."""
        t_ns = self._log_time(frame.t)
        self.channels.log(frame, t_ns)
        for fid, cam in (images or {}).items():
            ch = self._cameras.get(fid)
            if ch is None:
                ch = self._cameras[fid] = RawImageChannel(f"/camera/{fid}", context=self._context)
            if ch.has_sinks() and self._seqs.get(fid) != cam.seq:
                ch.log(raw_image(cam.image, t_ns, fid), log_time=t_ns)
                self._seqs[fid] = cam.seq
        self.frames_published += 1

    def listener(self, speed: float | None = None) -> Callable[[Any], None]:
        """A match listener (called each control tick) publishing every ``1 / hz`` s of
        simulated time; with ``speed``, it also paces the match to ``speed`` simulated s per
        wall s (sleeping when ahead)."""
        from omnisoccer.monitor.match_adapter import frame_from_match

        state = {"next": 0.0, "anchor": None, "match": None}

        def on_tick(match: Any) -> None:
            t = float(match.sim.t)
            if state["match"] is not match:  # a new (restarted) match
                state.update(next=0.0, anchor=(time.monotonic(), t), match=match)
            if speed is not None:
                wall0, t0 = state["anchor"]
                ahead = (t - t0) / speed - (time.monotonic() - wall0)
                if ahead > 0:
                    time.sleep(ahead)
            if t < state["next"] - 1e-9:
                return
            state["next"] = _next_due(state["next"], t, self.dt)
            frame = frame_from_match(match, speed=1.0 if speed is None else speed)
            images = {}
            for agent, r in zip(match.agents, frame.robots, strict=True):
                last = getattr(agent, "last_image", None)
                if last is not None:
                    images[f"{r.team}_{r.robot_id}"] = last[0]
            self.publish(frame, images)

        return on_tick

    def publish_sim(self, sim: Any, referee: Any, images: dict[int, Any] | None = None) -> None:
        """Publish the truth-only frame (``monitor.match_adapter.frame_from_sim``) when one is
        due (every ``1 / hz`` s simulated), with ``images``: robot index in the simulator ->
        its newest ``hal.CameraFrame`` (the frames the simulator rendered for its image
        robots), each on its robot's ``/camera/<team>_<id>`` as :meth:`publish` sends it."""
        from omnisoccer.monitor.match_adapter import frame_from_sim

        t = float(sim.t)
        if t >= self._next_sim - 1e-9:
            self._next_sim = _next_due(self._next_sim, t, self.dt)
            frame = frame_from_sim(sim, referee)
            cams = dict(images or {})  # a copy: a render thread may add to ``images``
            ids = {i: f"{r.team}_{r.robot_id}" for i, r in enumerate(frame.robots)}
            self.publish(frame, {ids[i]: cam for i, cam in cams.items() if i in ids})

    def stop(self) -> None:
        """Close the channels and stop the server (idempotent)."""
        for ch in self._cameras.values():
            ch.close()
        self._cameras.clear()
        self.channels.close()
        self.server.stop()
