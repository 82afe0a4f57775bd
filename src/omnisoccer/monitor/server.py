"""The live web monitor: a Starlette app served by uvicorn in a background thread.

Usage, next to a match loop::

    mon = MonitorServer("127.0.0.1", 8765, field=FieldView.from_geometry(geometry))
    mon.start()                       # prints http://127.0.0.1:8765/?token=...
    while running:
        ...step the match...
        if mon.wants_frame():         # cheap: a client is connected and one is due
            mon.publish(frame)        # cheap: stores a reference, never blocks
        for c in mon.controls.drain():
            ...apply c.kind / c.value...
    mon.stop()

Publishing stores the latest frame only. The server's own thread wakes at the clients' rate
(default 30 Hz), encodes the newest frame once to JSON and hands the same text to every client;
frames published in between are skipped (latest wins), so a loop running at 10-30x real time
pays for a reference store per publish and one encode per delivered update.

Endpoints (all refuse a request without the token or with a foreign ``Host``, HTTP 403):

| path | what |
|---|---|
| ``GET /?token=T`` | the page (plain HTML + canvas JS) |
| ``GET /monitor.js?token=T`` | its script |
| ``GET /api/state`` | the latest frame, JSON |
| ``GET /api/field`` | the static field, JSON |
| ``GET /api/image`` | the latest camera image (JPEG/PNG), 404 when none |
| ``POST /api/control`` | ``{"kind": ..., "value": ...}`` -> :attr:`MonitorServer.controls` |
| ``WS /ws?token=T`` | server -> client: ``{"type": "field"}`` once, then frames |
|  | (``{"type": "frame", ...}`` text; a binary message with image bytes precedes a frame |
|  | whose camera image changed); client -> server: ``{"type": "control", "kind", "value"}``, |
|  | ``{"type": "rate", "hz": N}`` |
"""

from __future__ import annotations

import asyncio
import contextlib
import html
import json
import re
import socket
import threading
import time
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import uvicorn
from starlette.applications import Starlette
from starlette.requests import HTTPConnection, Request
from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from omnisoccer.monitor.controls import Control, ControlError, ControlQueue
from omnisoccer.monitor.frames import FieldView, MonitorFrame
from omnisoccer.monitor.security import AccessPolicy, new_token

RATE_RANGE_HZ = (1.0, 60.0)


class MonitorError(ValueError):
    """The monitor was misused (bad address, bad frame, started twice...)."""


@dataclass(eq=False)
class _Client:
    interval: float
    event: asyncio.Event = field(default_factory=asyncio.Event)
    image_seq: int = -1


@dataclass
class MonitorStats:
    """Counters since start: frames published, encoded, and messages sent to clients."""

    published: int = 0
    encoded: int = 0
    sent: int = 0
    images_sent: int = 0
    refused: int = 0


def _asset(name: str) -> str:
    return resources.files("omnisoccer.monitor").joinpath("static", name).read_text("utf-8")


class MonitorServer:
    """A live monitor in a background thread.

    Args:
        host: address to bind; loopback by default. Binding anything else is allowed but
            still requires the token and an allowed Host header.
        port: TCP port; 0 picks a free one (see :attr:`port` after :meth:`start`).
        field: the static field sent on connect (may also be set later by :meth:`set_field`).
        token: access token; a fresh ``secrets.token_urlsafe`` one by default.
        rate_hz: default update rate to each client (Hz); a client may ask for 1..60.
        title: shown in the page's header.
    """

    def __init__(
        self, host: str = "127.0.0.1", port: int = 0, *, field: FieldView | None = None,
        token: str | None = None, rate_hz: float = 30.0, title: str = "omnisoccer monitor",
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
        self._encoded: tuple[int, str, bytes | None, int] | None = None
        self._clients: set[_Client] = set()
        self._last_publish = 0.0
        self._thread: threading.Thread | None = None
        self._server: uvicorn.Server | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopping = False
        self._policy: AccessPolicy | None = None
        self._page = (_asset("index.html").replace("{{TITLE}}", html.escape(title))
                      .replace("{{TOKEN}}", self.token))
        self._script = _asset("monitor.js")

    # ------------------------------------------------------------------ public, any thread
    @property
    def url(self) -> str:
        """The page's URL, token included (valid after :meth:`start`)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        if host in ("0.0.0.0", "[::]"):
            host = "127.0.0.1"
        return f"http://{host}:{self.port}/?token={self.token}"

    @property
    def client_count(self) -> int:
        """WebSocket clients connected now."""
        return len(self._clients)

    def set_field(self, field: FieldView) -> None:
        """Set the static field sent to clients on connect."""
        self._field_json = json.dumps({"type": "field", **field.to_dict()})

    def set_timeline(self, start: float, end: float) -> None:
        """Announce a seekable time range (s, simulation time) to clients: the page then shows
        a seek bar that sends ``seek`` controls (used by replay)."""
        if not end >= start:
            raise MonitorError(f"set_timeline: end {end} s is before start {start} s")
        self._timeline_json = json.dumps({"type": "timeline", "start": start, "end": end})

    def publish(self, frame: MonitorFrame) -> None:
        """Offer the newest frame. Cheap and non-blocking: stores a reference only.

        The frame must not be mutated afterwards (frames are frozen; arrays read-only).
        """
        if not isinstance(frame, MonitorFrame):
            raise MonitorError(f"publish: expected MonitorFrame, got {type(frame).__name__}")
        self.stats.published += 1
        self._latest = (self.stats.published, frame)
        self._last_publish = time.monotonic()

    def wants_frame(self) -> bool:
        """Whether publishing now would reach anyone: a client is connected, the server has
        taken the last published frame, and half a client interval has passed since it was
        published. Lets the loop skip building frames nobody will see (about one frame built
        per frame sent; a frame waits at most one interval before it is sent)."""
        if not self._clients:
            return False
        latest, enc = self._latest, self._encoded
        taken = latest is None or (enc is not None and enc[0] == latest[0])
        return taken and time.monotonic() - self._last_publish >= 0.5 / self.rate_hz

    def latest(self) -> MonitorFrame | None:
        """The last published frame."""
        return None if self._latest is None else self._latest[1]

    def start(self, announce: bool = True) -> str:
        """Bind, start serving in a daemon thread, and return (and print) the URL.

        Raises:
            MonitorError: when already started or the address cannot be bound.
        """
        if self._thread is not None:
            raise MonitorError("MonitorServer.start: already started")
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((self.host, self.port))
        except OSError as exc:
            sock.close()
            raise MonitorError(
                f"MonitorServer: cannot bind {self.host}:{self.port}: {exc}") from None
        self.port = sock.getsockname()[1]
        self._policy = AccessPolicy(self.token, self.host, self.port)
        config = uvicorn.Config(self._app(), log_level="warning", lifespan="off", loop="asyncio",
                                ws="websockets-sansio", ws_max_size=65536, access_log=False)
        self._server = uvicorn.Server(config)
        ready = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(sock, ready), daemon=True,
                                        name="monitor-server")
        self._thread.start()
        if not ready.wait(10.0):
            raise MonitorError("MonitorServer.start: the server did not come up within 10 s")
        if announce:
            print(f"monitor: {self.url}", flush=True)
        return self.url

    def stop(self) -> None:
        """Stop serving and join the thread (idempotent)."""
        if self._thread is None or self._server is None:
            return
        self._stopping = True
        if self._loop is not None:
            with contextlib.suppress(RuntimeError):
                self._loop.call_soon_threadsafe(self._wake_all)
        self._server.should_exit = True
        self._thread.join(10.0)
        self._thread = None

    def __enter__(self) -> MonitorServer:
        self.start(announce=False)
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ server thread
    def _run(self, sock: socket.socket, ready: threading.Event) -> None:
        async def main() -> None:
            self._loop = asyncio.get_running_loop()
            task = asyncio.create_task(self._broadcast())
            serve = asyncio.create_task(self._server.serve(sockets=[sock]))
            while not self._server.started and not serve.done():
                await asyncio.sleep(0.01)
            ready.set()
            await serve
            task.cancel()

        try:
            asyncio.run(main())
        finally:
            sock.close()
            ready.set()

    def _wake_all(self) -> None:
        for c in self._clients:
            c.event.set()

    async def _broadcast(self) -> None:
        """Encode the newest frame once per tick and wake the clients."""
        image_seq, last_camera = 0, None
        next_tick = time.monotonic()
        while not self._stopping:
            interval = min((c.interval for c in self._clients), default=1.0 / self.rate_hz)
            # a fixed schedule (not sleep(interval) after the work) keeps the mean rate exact
            next_tick = max(next_tick + interval, time.monotonic() - interval)
            await asyncio.sleep(max(0.0, next_tick - time.monotonic()))
            latest = self._latest
            if not self._clients or latest is None:
                continue
            seq, frame = latest
            if self._encoded is not None and self._encoded[0] == seq:
                continue
            image = None
            if frame.camera is not None and frame.camera is not last_camera:
                last_camera, image_seq = frame.camera, image_seq + 1
                image = frame.camera.image
            text = '{"type":"frame",' + frame.to_json()[1:]
            self.stats.encoded += 1
            self._encoded = (seq, text, image if image is not None else self._last_image(),
                             image_seq)
            self._wake_all()

    def _last_image(self) -> bytes | None:
        return None if self._encoded is None else self._encoded[2]

    def _denied(self, conn: HTTPConnection) -> Response | None:
        policy = self._policy
        assert policy is not None
        if not policy.host_ok(conn.headers.get("host")):
            self.stats.refused += 1
            return PlainTextResponse("403 forbidden: unknown Host", status_code=403)
        if not policy.token_ok(conn.query_params, conn.headers):
            self.stats.refused += 1
            return PlainTextResponse("403 forbidden: missing or wrong token", status_code=403)
        return None

    def _app(self) -> Starlette:
        async def page(request: Request) -> Response:
            if (denied := self._denied(request)) is not None:
                return denied
            return HTMLResponse(self._page, headers={"Cache-Control": "no-store",
                                                     "Referrer-Policy": "no-referrer"})

        async def script(request: Request) -> Response:
            if (denied := self._denied(request)) is not None:
                return denied
            return Response(self._script, media_type="text/javascript",
                            headers={"Cache-Control": "no-store"})

        async def state(request: Request) -> Response:
            if (denied := self._denied(request)) is not None:
                return denied
            frame = self.latest()
            if frame is None:
                return JSONResponse({"error": "no frame yet"}, status_code=404)
            return Response(frame.to_json(), media_type="application/json")

        async def field_(request: Request) -> Response:
            if (denied := self._denied(request)) is not None:
                return denied
            if self._field_json is None:
                return JSONResponse({"error": "no field set"}, status_code=404)
            return Response(self._field_json, media_type="application/json")

        async def image(request: Request) -> Response:
            if (denied := self._denied(request)) is not None:
                return denied
            frame = self.latest()
            if frame is None or frame.camera is None:
                return JSONResponse({"error": "no camera image"}, status_code=404)
            return Response(frame.camera.image, media_type=frame.camera.mime)

        async def control(request: Request) -> Response:
            if (denied := self._denied(request)) is not None:
                return denied
            try:
                ctl = Control.from_dict(await request.json())
            except json.JSONDecodeError:
                return JSONResponse({"error": "body is not JSON"}, status_code=400)
            except ControlError as exc:
                return JSONResponse({"error": str(exc)}, status_code=400)
            if not self.controls.put(ctl):
                return JSONResponse({"error": "control queue full"}, status_code=503)
            return JSONResponse({"ok": True, "control": ctl.to_dict()})

        routes = [
            Route("/", page), Route("/monitor.js", script), Route("/api/state", state),
            Route("/api/field", field_), Route("/api/image", image),
            Route("/api/control", control, methods=["POST"]),
            WebSocketRoute("/ws", self._websocket),
        ]
        return Starlette(routes=routes)

    async def _websocket(self, ws: WebSocket) -> None:
        policy = self._policy
        assert policy is not None
        if self._denied(ws) is not None or not policy.origin_ok(ws.headers.get("origin")):
            if policy.host_ok(ws.headers.get("host")) and not policy.origin_ok(
                    ws.headers.get("origin")):
                self.stats.refused += 1
            await ws.close(code=1008)  # before accept: the handshake is answered with 403
            return
        await ws.accept()
        client = _Client(interval=1.0 / self.rate_hz)
        self._clients.add(client)
        sender = asyncio.create_task(self._send_loop(ws, client))
        try:
            while True:
                msg = await ws.receive_text()
                await self._on_message(ws, client, msg)
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            self._clients.discard(client)
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender

    async def _on_message(self, ws: WebSocket, client: _Client, msg: str) -> None:
        try:
            data: Any = json.loads(msg)
        except json.JSONDecodeError:
            await ws.send_text(json.dumps({"type": "error", "error": "message is not JSON"}))
            return
        kind = data.get("type") if isinstance(data, dict) else None
        if kind == "control":
            try:
                ctl = Control.from_dict(data)
            except ControlError as exc:
                await ws.send_text(json.dumps({"type": "error", "error": str(exc)}))
                return
            ok = self.controls.put(ctl)
            await ws.send_text(json.dumps({"type": "ack", "ok": ok, "control": ctl.to_dict()}))
        elif kind == "rate":
            try:
                hz = float(data.get("hz"))
            except (TypeError, ValueError):
                hz = self.rate_hz
            hz = min(max(hz, RATE_RANGE_HZ[0]), RATE_RANGE_HZ[1])
            client.interval = 1.0 / hz
        else:
            await ws.send_text(json.dumps({"type": "error", "error": f"unknown type {kind!r}"}))

    async def _send_loop(self, ws: WebSocket, client: _Client) -> None:
        if self._field_json is not None:
            await ws.send_text(self._field_json)
        if self._timeline_json is not None:
            await ws.send_text(self._timeline_json)
        sent_seq = -1
        next_at = 0.0
        while not self._stopping:
            await client.event.wait()
            client.event.clear()
            enc = self._encoded
            if enc is None or enc[0] == sent_seq:
                continue
            delay = next_at - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
                enc = self._encoded or enc
            seq, text, image, image_seq = enc
            if image is not None and image_seq != client.image_seq:
                await ws.send_bytes(image)
                client.image_seq = image_seq
                self.stats.images_sent += 1
            await ws.send_text(text)
            self.stats.sent += 1
            sent_seq = seq
            # per-client schedule: at most 1/interval on average, jitter absorbed
            next_at = max(next_at + client.interval, time.monotonic() - 0.5 * client.interval)
