"""The live web monitor, as the match loop sees it: :class:`MonitorServer`.

Usage, next to a match loop::

    mon = MonitorServer("127.0.0.1", 8765, field=FieldView.from_geometry(geometry))
    mon.start()                       # prints http://127.0.0.1:8765/?token=...
    while running:
        ...step the match...
        if mon.wants_frame():         # cheap: a client is connected and a frame is due
            mon.publish(frame)        # cheap when not due: stores a reference only
        for c in mon.controls.drain():
            ...apply c.kind / c.value...
    mon.stop()

The web server (Starlette + uvicorn + the page, :mod:`omnisoccer.monitor.app`) runs in its own
process, so the match process pays no event loop, HTTP or WebSocket cost under its GIL. The
match process keeps the newest frame; when one is due (at the fastest client's rate, default
30 Hz) it encodes it once to JSON and writes it down a pipe; frames published in between are
skipped (latest wins). Controls come back up another pipe, read by a thread that sleeps in
``recv``, into :attr:`MonitorServer.controls`.

Endpoints (all refuse a request without the token or with a foreign ``Host``, HTTP 403):

| path | what |
|---|---|
| ``GET /?token=T`` | the page (plain HTML + canvas JS) |
| ``GET /monitor.js?token=T`` | its script |
| ``GET /api/state`` | the latest frame, JSON |
| ``GET /api/field`` | the static field, JSON |
| ``GET /api/image`` | the latest camera image (JPEG/PNG), 404 when none |
| ``GET /api/cameras`` | the robots whose camera can be watched, JSON (404 when none) |
| ``GET /api/camera?robot=I`` | robot I's camera frame, detections drawn, JPEG (400/404/503 |
|  | with a JSON ``error`` for a bad id, an unknown robot, no frame) |
| ``POST /api/control`` | ``{"kind": ..., "value": ...}`` -> :attr:`MonitorServer.controls` |
| ``WS /ws?token=T`` | server -> client: ``{"type": "field"}`` once, then frames |
|  | (``{"type": "frame", ...}`` text; a binary message with image bytes precedes a frame |
|  | whose camera image changed); client -> server: ``{"type": "control", "kind", "value"}``, |
|  | ``{"type": "rate", "hz": N}`` |
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING

from omnisoccer.monitor.app import RATE_RANGE_HZ
from omnisoccer.monitor.controls import Control, ControlError, ControlQueue
from omnisoccer.monitor.frames import CameraView, FieldView, MonitorFrame
from omnisoccer.monitor.security import new_token

if TYPE_CHECKING:
    from omnisoccer.monitor.robot_camera import CameraShot

START_TIMEOUT_S = 30.0
#: Default rate of each watched robot's camera view (Hz, wall clock).
CAMERA_HZ = 5.0


class MonitorError(ValueError):
    """The monitor was misused (bad address, bad frame, started twice...)."""


@dataclass
class MonitorStats:
    """Counters since start: frames published and encoded (match process); messages sent to
    clients and requests refused (web process, reported twice a second)."""

    published: int = 0
    encoded: int = 0
    sent: int = 0
    images_sent: int = 0
    refused: int = 0
    camera_shots: int = 0


class MonitorServer:
    """A live monitor served from a child process.

    Args:
        host: address to bind; loopback by default. Binding anything else is allowed but
            still requires the token and an allowed Host header.
        port: TCP port; 0 picks a free one (see :attr:`port` after :meth:`start`).
        field: the static field sent on connect (may also be set later by :meth:`set_field`).
        token: access token; a fresh ``secrets.token_urlsafe`` one by default.
        rate_hz: default update rate to each client (Hz); a client may ask for 1..60.
        title: shown in the page's header.
        camera_hz: how often a watched robot's camera view is sent (Hz, wall clock).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        *,
        field: FieldView | None = None,
        token: str | None = None,
        rate_hz: float = 30.0,
        title: str = "omnisoccer monitor",
        camera_hz: float = CAMERA_HZ,
    ) -> None:
        if not RATE_RANGE_HZ[0] <= rate_hz <= RATE_RANGE_HZ[1]:
            raise MonitorError(f"MonitorServer.rate_hz: expected {RATE_RANGE_HZ} Hz, got {rate_hz}")
        if not 0 <= int(port) <= 65535:
            raise MonitorError(f"MonitorServer.port: expected 0..65535, got {port}")
        self.host = host
        self.port = int(port)
        self.token = token or new_token()
        if not re.fullmatch(r"[A-Za-z0-9_-]{16,128}", self.token):
            raise MonitorError("MonitorServer.token: expected 16-128 URL-safe characters")
        self.rate_hz = float(rate_hz)
        self.title = title
        self.controls = ControlQueue()
        self.stats = MonitorStats()
        self._field_json = json.dumps({"type": "field", **field.to_dict()}) if field else None
        self._timeline_json: str | None = None
        self._latest: tuple[int, MonitorFrame] | None = None
        self._sent_seq = 0
        self._next_due = 0.0
        self._last_camera: CameraView | None = None
        self._clients = 0
        self._interval = 1.0 / self.rate_hz
        if not RATE_RANGE_HZ[0] <= camera_hz <= RATE_RANGE_HZ[1]:
            raise MonitorError(
                f"MonitorServer.camera_hz: expected {RATE_RANGE_HZ} Hz, got {camera_hz}"
            )
        self._camera_interval = 1.0 / float(camera_hz)
        self._cameras_json: str | None = None
        self._watched: tuple[int, ...] = ()
        self._camera_next = 0.0
        self._lock = threading.Lock()
        self._proc: subprocess.Popen | None = None
        self._to_web = None
        self._from_web = None
        self._reader: threading.Thread | None = None
        self._stopping = False

    # ------------------------------------------------------------------ info
    @property
    def url(self) -> str:
        """The page's URL, token included (valid after :meth:`start`)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        if host in ("0.0.0.0", "[::]"):
            host = "127.0.0.1"
        return f"http://{host}:{self.port}/?token={self.token}"

    @property
    def client_count(self) -> int:
        """WebSocket clients connected now (as last reported by the web process)."""
        return self._clients

    def latest(self) -> MonitorFrame | None:
        """The last published frame."""
        return None if self._latest is None else self._latest[1]

    # ------------------------------------------------------------------ feeding
    def set_field(self, field: FieldView) -> None:
        """Set the static field sent to clients on connect."""
        self._field_json = json.dumps({"type": "field", **field.to_dict()})
        self._send_raw(b"D" + self._field_json.encode())

    def set_timeline(self, start: float, end: float) -> None:
        """Announce a seekable time range (s, simulation time) to clients: the page then shows
        a seek bar that sends ``seek`` controls (used by replay)."""
        if not end >= start:
            raise MonitorError(f"set_timeline: end {end} s is before start {start} s")
        self._timeline_json = json.dumps({"type": "timeline", "start": start, "end": end})
        self._send_raw(b"T" + self._timeline_json.encode())

    # ------------------------------------------------------------------ robot cameras
    def set_cameras(self, robots: list[dict]) -> None:
        """Announce the robots whose camera clients may watch: one dict per robot,
        ``{"robot": i, "team": "home", "id": 1, "source": "images" | "model"}``
        (:meth:`RobotCameras.robots <omnisoccer.monitor.robot_camera.RobotCameras.robots>`)."""
        self._cameras_json = json.dumps({"robots": robots})
        self._send_raw(b"K" + self._cameras_json.encode())

    @property
    def watched(self) -> tuple[int, ...]:
        """The robots whose camera a client asked for in the last seconds (sorted indices)."""
        return self._watched

    def camera_due(self) -> bool:
        """Whether the watched robots' camera views are due (cheap: call it every tick)."""
        return bool(self._watched) and time.monotonic() >= self._camera_next

    def publish_cameras(self, shots: list[CameraShot]) -> None:
        """Send the watched robots' camera views to the web process; the next ones are due
        one camera interval after these were (a fixed schedule; a stall resynchronises)."""
        for shot in shots:
            header = json.dumps(shot.header()).encode()
            body = shot.image or b""
            self._send_raw(b"V" + len(header).to_bytes(4, "big") + header + body)
            self.stats.camera_shots += 1
        now = time.monotonic()
        self._camera_next += self._camera_interval
        if self._camera_next < now:
            self._camera_next = now + self._camera_interval

    def _due(self, now: float) -> bool:
        return self._clients > 0 and now >= self._next_due

    def wants_frame(self) -> bool:
        """Whether a frame published now would be sent: a client is connected and one client
        interval has passed since the last frame went out. Lets the loop skip building frames
        nobody will see (about one frame built per frame sent)."""
        return self._due(time.monotonic())

    def publish(self, frame: MonitorFrame) -> None:
        """Offer the newest frame. Stores a reference; when a frame is due (see
        :meth:`wants_frame`) also encodes it and writes it to the web process (~0.2 ms for
        10 robots). Never waits for clients. The frame must not be mutated afterwards (frames
        are frozen; their arrays are read-only copies)."""
        if not isinstance(frame, MonitorFrame):
            raise MonitorError(f"publish: expected MonitorFrame, got {type(frame).__name__}")
        self.stats.published += 1
        self._latest = (self.stats.published, frame)
        if self._due(time.monotonic()):
            self._flush()

    def _flush(self) -> None:
        """Encode and send the latest frame if not sent yet (match thread or reader thread)."""
        with self._lock:
            latest = self._latest
            if latest is None or latest[0] == self._sent_seq or self._to_web is None:
                return
            seq, frame = latest
            if frame.camera is not None and frame.camera is not self._last_camera:
                self._send_raw(b"I" + frame.camera.image)
                self._last_camera = frame.camera
            text = '{"type":"frame",' + frame.to_json()[1:]
            self._send_raw(b"F" + seq.to_bytes(8, "big") + text.encode())
            self.stats.encoded += 1
            self._sent_seq = seq
            # A fixed schedule: a frame sent late (the loop's tick ends after the due time)
            # makes the next one due sooner, so the mean rate is the clients' rate; a stall
            # longer than an interval resynchronises instead of bursting.
            now = time.monotonic()
            self._next_due += self._interval
            if self._next_due < now - self._interval:
                self._next_due = now

    def _send_raw(self, msg: bytes) -> None:
        conn = self._to_web
        if conn is None:
            return
        try:
            conn.send_bytes(msg)
        except (OSError, ValueError):  # the web process is gone
            self._to_web = None

    # ------------------------------------------------------------------ lifecycle
    def start(self, announce: bool = True) -> str:
        """Start the web process, bind, and return (and print) the URL.

        Raises:
            MonitorError: when already started or the address cannot be bound.
        """
        if self._proc is not None:
            raise MonitorError("MonitorServer.start: already started")
        # A plain child process (not multiprocessing's spawn, which re-runs the caller's
        # __main__): two OS pipes wrapped as Connections, fds inherited by the child only.
        web_in_fd, to_web_fd = os.pipe()
        from_web_fd, web_out_fd = os.pipe()
        self._proc = subprocess.Popen(
            [
                sys.executable,
                "-c",
                "import sys; from omnisoccer.monitor.app import main; main(sys.argv[1:])",
                str(web_in_fd),
                str(web_out_fd),
            ],
            pass_fds=(web_in_fd, web_out_fd),
            stdin=subprocess.DEVNULL,
            close_fds=True,
        )
        os.close(web_in_fd)
        os.close(web_out_fd)
        to_web = Connection(to_web_fd, readable=False)
        from_web = Connection(from_web_fd, writable=False)
        to_web.send_bytes(
            json.dumps(
                {
                    "host": self.host,
                    "port": self.port,
                    "token": self.token,
                    "rate_hz": self.rate_hz,
                    "title": self.title,
                }
            ).encode()
        )
        if not from_web.poll(START_TIMEOUT_S):
            self._kill()
            raise MonitorError(f"MonitorServer.start: no answer within {START_TIMEOUT_S} s")
        try:
            first = from_web.recv_bytes()
        except EOFError:
            self._kill()
            raise MonitorError("MonitorServer.start: the web process died") from None
        if first[:1] == b"E":
            self._kill()
            raise MonitorError(f"MonitorServer: {first[1:].decode()}")
        self.port = json.loads(first[1:])["port"]
        self._to_web, self._from_web = to_web, from_web
        if self._field_json is not None:
            self._send_raw(b"D" + self._field_json.encode())
        if self._timeline_json is not None:
            self._send_raw(b"T" + self._timeline_json.encode())
        if self._cameras_json is not None:
            self._send_raw(b"K" + self._cameras_json.encode())
        self._reader = threading.Thread(target=self._read, daemon=True, name="monitor-pipe")
        self._reader.start()
        if announce:
            print(f"monitor: {self.url}", flush=True)
        return self.url

    def _read(self) -> None:
        """Reader thread: controls and status from the web process; flushes a frame that was
        published while not due once it is (so the last frame of a paused loop is shown)."""
        conn = self._from_web
        while conn is not None and not self._stopping:
            try:
                ready = conn.poll(self._interval if self._clients else 0.5)
                msg = conn.recv_bytes() if ready else b""
            except (EOFError, OSError):
                break
            kind, body = msg[:1], msg[1:]
            if kind == b"C":
                with contextlib.suppress(ControlError, json.JSONDecodeError):  # checked there
                    self.controls.put(Control.from_dict(json.loads(body)))
            elif kind == b"S":
                st = json.loads(body)
                self._clients = int(st["clients"])
                self._interval = float(st["interval"])
                self.stats.sent = int(st["sent"])
                self.stats.images_sent = int(st["images_sent"])
                self.stats.refused = int(st["refused"])
            elif kind == b"W":
                with contextlib.suppress(json.JSONDecodeError, TypeError, ValueError):
                    self._watched = tuple(sorted(int(i) for i in json.loads(body)["robots"]))
            if self._due(time.monotonic()):
                self._flush()

    def _kill(self) -> None:
        if self._proc is not None:
            self._proc.terminate()
            try:
                self._proc.wait(5.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(5.0)
        self._proc = None

    def stop(self) -> None:
        """Stop the web process and the reader thread (idempotent)."""
        if self._proc is None:
            return
        self._stopping = True
        self._send_raw(b"Q")
        try:
            self._proc.wait(10.0)
        except subprocess.TimeoutExpired:
            self._kill()
        self._proc = None
        for conn in (self._to_web, self._from_web):
            if conn is not None:
                conn.close()
        self._to_web = None
        if self._reader is not None:
            self._reader.join(2.0)
        self._from_web = None
        self._clients = 0

    def __enter__(self) -> MonitorServer:
        self.start(announce=False)
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
