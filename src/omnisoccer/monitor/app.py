"""The monitor's web side, run in its own process: Starlette app + uvicorn + the page.

It never sees a :class:`MonitorFrame`: the match process sends frames already encoded, over a
pipe, at most at the clients' rate (see :mod:`omnisoccer.monitor.server`), so the match
process pays for no web server, no WebSocket framing and no event loop under its GIL.

Pipe messages (one ``send_bytes`` each; first byte = kind):

| direction | kind | payload |
|---|---|---|
| match -> web | (first) | settings JSON: host, port, token, rate_hz, title |
| match -> web | ``F`` | 8-byte big-endian sequence number, then the frame's JSON text |
| match -> web | ``I`` | image bytes (JPEG/PNG) for the frames that follow |
| match -> web | ``D`` / ``T`` | field / timeline JSON text |
| match -> web | ``K`` | the watchable robots ``{"robots": [{"robot", "team", "id", "source"}]}`` |
| match -> web | ``V`` | one robot's camera view: 4-byte big-endian header length, the header |
|  |  | JSON ``{"robot", "t", "source", "detections_t", "error"}``, the JPEG (may be empty) |
| match -> web | ``Q`` | stop |
| web -> match | ``R`` / ``E`` | ready ``{"port": p}`` / bind error text |
| web -> match | ``C`` | a validated control ``{"kind", "value"}`` |
| web -> match | ``S`` | status ``{"clients", "interval", "sent", "images_sent", "refused"}`` |
| web -> match | ``W`` | the robots being watched ``{"robots": [i, ...]}`` (sent when it changes) |

Robot cameras: ``GET /api/camera?robot=I`` marks robot I as watched for ``WATCH_S``; the match
process then sends that robot's view at its camera rate. The request answers with the newest
view that arrived since the watch began, waiting up to ``CAMERA_WAIT_S`` for the first one.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
import json
import socket
import sys
import time
from dataclasses import dataclass, field
from importlib import resources
from multiprocessing.connection import Connection
from typing import Any

import uvicorn
from starlette.applications import Starlette
from starlette.requests import HTTPConnection, Request
from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from omnisoccer.monitor.controls import Control, ControlError
from omnisoccer.monitor.security import AccessPolicy

RATE_RANGE_HZ = (1.0, 60.0)
#: A robot stays watched this long after the last request for its camera (s).
WATCH_S = 2.0
#: How long a request waits for a robot's first camera view (s).
CAMERA_WAIT_S = 2.0


def _asset(name: str) -> str:
    return resources.files("omnisoccer.monitor").joinpath("static", name).read_text("utf-8")


@dataclass(eq=False)
class _Client:
    interval: float
    event: asyncio.Event = field(default_factory=asyncio.Event)
    image_seq: int = -1


class WebApp:
    """State and handlers of the web process (one instance per process)."""

    def __init__(
        self, policy: AccessPolicy, rate_hz: float, title: str, out: Connection, inbox: Connection
    ) -> None:
        self.policy = policy
        self.rate_hz = rate_hz
        self.out = out
        self.inbox = inbox
        self.page = (
            _asset("index.html")
            .replace("{{TITLE}}", html.escape(title))
            .replace("{{TOKEN}}", policy.token)
        )
        self.script = _asset("monitor.js")
        self.field_json: str | None = None
        self.timeline_json: str | None = None
        self.frame: tuple[int, str] | None = None
        self.image: bytes | None = None
        self.image_seq = 0
        self.frame_image_seq = 0
        self.cameras: list[dict[str, Any]] | None = None
        # robot -> (header, JPEG bytes or None, arrival time monotonic s)
        self.camera_shots: dict[int, tuple[dict[str, Any], bytes | None, float]] = {}
        self.watch: dict[int, tuple[float, float]] = {}  # robot -> (since, last request) s
        self.camera_arrived: asyncio.Event | None = None
        self.clients: set[_Client] = set()
        self.counts = {"sent": 0, "images_sent": 0, "refused": 0}
        self.server: uvicorn.Server | None = None
        self.stopping = False

    # ------------------------------------------------------------------ pipe
    def status(self) -> None:
        """Tell the match process how many clients there are and at what rate they want."""
        interval = min((c.interval for c in self.clients), default=1.0 / self.rate_hz)
        msg = {"clients": len(self.clients), "interval": interval, **self.counts}
        with contextlib.suppress(OSError, ValueError):
            self.out.send_bytes(b"S" + json.dumps(msg).encode())

    def on_inbox(self) -> None:
        """Read every pending pipe message (called by the event loop when readable)."""
        try:
            while self.inbox.poll():
                self._dispatch(self.inbox.recv_bytes())
        except (EOFError, OSError):
            self.stop()

    def _dispatch(self, msg: bytes) -> None:
        kind, body = msg[:1], msg[1:]
        if kind == b"F":
            self.frame = (int.from_bytes(body[:8], "big"), body[8:].decode())
            self.frame_image_seq = self.image_seq
            for c in self.clients:
                c.event.set()
        elif kind == b"I":
            self.image, self.image_seq = body, self.image_seq + 1
        elif kind == b"K":
            self.cameras = json.loads(body)["robots"]
        elif kind == b"V":
            n = int.from_bytes(body[:4], "big")
            header = json.loads(body[4 : 4 + n])
            image = body[4 + n :] or None
            self.camera_shots[int(header["robot"])] = (header, image, time.monotonic())
            if self.camera_arrived is not None:
                self.camera_arrived.set()
        elif kind == b"D":
            self.field_json = body.decode()
        elif kind == b"T":
            self.timeline_json = body.decode()
        elif kind == b"Q":
            self.stop()

    def send_watch(self) -> None:
        """Tell the match process which robots are watched."""
        msg = {"robots": sorted(self.watch)}
        with contextlib.suppress(OSError, ValueError):
            self.out.send_bytes(b"W" + json.dumps(msg).encode())

    def expire_watch(self, now: float) -> None:
        """Forget robots nobody asked for in the last ``WATCH_S``."""
        old = [r for r, (_, last) in self.watch.items() if now - last > WATCH_S]
        for r in old:
            del self.watch[r]
        if old:
            self.send_watch()

    def camera_robot(self, text: str | None) -> tuple[int | None, Response | None]:
        """The robot index of ``?robot=``, or the error response (400 or 404) saying why."""
        known = self.cameras or []
        span = f"0..{len(known) - 1}" if known else "none"
        if text is None:
            return None, JSONResponse(
                {"error": f"robot: missing; give ?robot=I, a robot index ({span})"},
                status_code=400,
            )
        try:
            robot = int(text)
        except ValueError:
            return None, JSONResponse(
                {"error": f"robot: {text[:40]!r} is not a robot index ({span})"}, status_code=400
            )
        if not known:
            return None, JSONResponse(
                {"error": "this monitor shows no robot cameras (only an in-process match does)"},
                status_code=404,
            )
        if not any(c["robot"] == robot for c in known):
            return None, JSONResponse(
                {"error": f"robot {robot}: no such robot ({span})"}, status_code=404
            )
        return robot, None

    async def camera_view(self, robot: int) -> Response:
        """Robot ``robot``'s newest camera view (see the module docs)."""
        now = time.monotonic()
        since, _ = self.watch.get(robot, (now, now))
        fresh = robot not in self.watch
        self.watch[robot] = (since, now)
        if fresh:
            self.send_watch()
        if self.camera_arrived is None:
            self.camera_arrived = asyncio.Event()
        deadline = now + CAMERA_WAIT_S
        while True:
            shot = self.camera_shots.get(robot)
            if shot is not None and shot[2] >= since:
                break
            left = deadline - time.monotonic()
            if left <= 0 or self.stopping:
                return JSONResponse(
                    {
                        "error": f"robot {robot}: no camera view within {CAMERA_WAIT_S} s "
                        "(the match is paused or not running)"
                    },
                    status_code=503,
                )
            self.camera_arrived.clear()
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self.camera_arrived.wait(), left)
        header, image, _ = shot
        if image is None:
            return JSONResponse(
                {"error": f"robot {robot}: no camera image: {header['error']}", **header},
                status_code=404,
            )
        headers = {
            "Cache-Control": "no-store",
            "X-Camera-Source": header["source"],
            "X-Camera-T": "" if header["t"] is None else f"{header['t']:.3f}",
            "X-Camera-Note": header["error"],
        }
        mime = "image/png" if image[:4] == b"\x89PNG" else "image/jpeg"
        return Response(image, media_type=mime, headers=headers)

    def stop(self) -> None:
        self.stopping = True
        for c in self.clients:
            c.event.set()
        if self.server is not None:
            self.server.should_exit = True

    # ------------------------------------------------------------------ HTTP
    def denied(self, conn: HTTPConnection) -> Response | None:
        if not self.policy.host_ok(conn.headers.get("host")):
            self.counts["refused"] += 1
            return PlainTextResponse("403 forbidden: unknown Host", status_code=403)
        if not self.policy.token_ok(conn.query_params, conn.headers):
            self.counts["refused"] += 1
            return PlainTextResponse("403 forbidden: missing or wrong token", status_code=403)
        return None

    def app(self) -> Starlette:
        async def page(request: Request) -> Response:
            if (denied := self.denied(request)) is not None:
                return denied
            return HTMLResponse(
                self.page, headers={"Cache-Control": "no-store", "Referrer-Policy": "no-referrer"}
            )

        async def script(request: Request) -> Response:
            if (denied := self.denied(request)) is not None:
                return denied
            return Response(
                self.script, media_type="text/javascript", headers={"Cache-Control": "no-store"}
            )

        async def state(request: Request) -> Response:
            if (denied := self.denied(request)) is not None:
                return denied
            if self.frame is None:
                return JSONResponse({"error": "no frame yet"}, status_code=404)
            text = self.frame[1].replace('{"type":"frame",', "{", 1)
            return Response(text, media_type="application/json")

        async def field_(request: Request) -> Response:
            if (denied := self.denied(request)) is not None:
                return denied
            if self.field_json is None:
                return JSONResponse({"error": "no field set"}, status_code=404)
            return Response(self.field_json, media_type="application/json")

        async def image(request: Request) -> Response:
            if (denied := self.denied(request)) is not None:
                return denied
            if self.image is None:
                return JSONResponse({"error": "no camera image"}, status_code=404)
            mime = "image/png" if self.image[:4] == b"\x89PNG" else "image/jpeg"
            return Response(self.image, media_type=mime)

        async def cameras(request: Request) -> Response:
            if (denied := self.denied(request)) is not None:
                return denied
            if not self.cameras:
                return JSONResponse({"error": "no robot cameras"}, status_code=404)
            return JSONResponse({"robots": self.cameras})

        async def camera(request: Request) -> Response:
            if (denied := self.denied(request)) is not None:
                return denied
            robot, bad = self.camera_robot(request.query_params.get("robot"))
            if bad is not None:
                return bad
            return await self.camera_view(robot)

        async def control(request: Request) -> Response:
            if (denied := self.denied(request)) is not None:
                return denied
            try:
                ctl = Control.from_dict(await request.json())
            except json.JSONDecodeError:
                return JSONResponse({"error": "body is not JSON"}, status_code=400)
            except ControlError as exc:
                return JSONResponse({"error": str(exc)}, status_code=400)
            self.forward(ctl)
            return JSONResponse({"ok": True, "control": ctl.to_dict()})

        routes = [
            Route("/", page),
            Route("/monitor.js", script),
            Route("/api/state", state),
            Route("/api/field", field_),
            Route("/api/image", image),
            Route("/api/cameras", cameras),
            Route("/api/camera", camera),
            Route("/api/control", control, methods=["POST"]),
            WebSocketRoute("/ws", self.websocket),
        ]
        return Starlette(routes=routes)

    def forward(self, ctl: Control) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.out.send_bytes(b"C" + json.dumps(ctl.to_dict()).encode())

    # ------------------------------------------------------------------ WebSocket
    async def websocket(self, ws: WebSocket) -> None:
        origin_ok = self.policy.origin_ok(ws.headers.get("origin"))
        if self.denied(ws) is not None or not origin_ok:
            if not origin_ok:
                self.counts["refused"] += 1
            await ws.close(code=1008)  # before accept: the handshake is answered with 403
            return
        await ws.accept()
        client = _Client(interval=1.0 / self.rate_hz)
        self.clients.add(client)
        self.status()
        sender = asyncio.create_task(self._send_loop(ws, client))
        try:
            while True:
                await self._on_message(ws, client, await ws.receive_text())
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            self.clients.discard(client)
            self.status()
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
            self.forward(ctl)
            await ws.send_text(json.dumps({"type": "ack", "ok": True, "control": ctl.to_dict()}))
        elif kind == "rate":
            try:
                hz = float(data.get("hz"))
            except (TypeError, ValueError):
                hz = self.rate_hz
            client.interval = 1.0 / min(max(hz, RATE_RANGE_HZ[0]), RATE_RANGE_HZ[1])
            self.status()
        else:
            await ws.send_text(json.dumps({"type": "error", "error": f"unknown type {kind!r}"}))

    async def _send_loop(self, ws: WebSocket, client: _Client) -> None:
        if self.field_json is not None:
            await ws.send_text(self.field_json)
        if self.timeline_json is not None:
            await ws.send_text(self.timeline_json)
        client.event.set()  # the latest frame at once
        sent_seq, next_at = -1, 0.0
        while not self.stopping:
            await client.event.wait()
            client.event.clear()
            delay = next_at - time.monotonic()
            if delay > 0:
                await asyncio.sleep(delay)
            if self.frame is None or self.frame[0] == sent_seq:
                continue
            seq, text = self.frame
            if self.image is not None and self.frame_image_seq != client.image_seq:
                await ws.send_bytes(self.image)
                client.image_seq = self.frame_image_seq
                self.counts["images_sent"] += 1
            await ws.send_text(text)
            self.counts["sent"] += 1
            sent_seq = seq
            # per-client schedule: at most 1/interval on average, jitter absorbed
            next_at = max(next_at + client.interval, time.monotonic() - 0.5 * client.interval)


def run_web(
    inbox: Connection, out: Connection, host: str, port: int, token: str, rate_hz: float, title: str
) -> None:
    """Serve: bind, report the port, serve until told to stop (or the pipe closes)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        out.send_bytes(b"E" + f"cannot bind {host}:{port}: {exc}".encode())
        return
    port = sock.getsockname()[1]
    web = WebApp(AccessPolicy(token, host, port), rate_hz, title, out, inbox)
    config = uvicorn.Config(
        web.app(),
        log_level="warning",
        lifespan="off",
        loop="asyncio",
        ws="websockets-sansio",
        ws_max_size=65536,
        access_log=False,
        ws_per_message_deflate=False,
    )  # loopback: spend no CPU on zlib
    web.server = uvicorn.Server(config)

    async def main() -> None:
        loop = asyncio.get_running_loop()
        loop.add_reader(inbox.fileno(), web.on_inbox)
        serve = asyncio.create_task(web.server.serve(sockets=[sock]))
        while not web.server.started and not serve.done():
            await asyncio.sleep(0.01)
        out.send_bytes(b"R" + json.dumps({"port": port}).encode())
        while not serve.done():  # periodic status so counters reach the match process
            await asyncio.wait([serve], timeout=0.5)
            web.status()
            web.expire_watch(time.monotonic())

    try:
        asyncio.run(main())
    finally:
        sock.close()
        with contextlib.suppress(OSError):
            out.close()


def main(argv: list[str] | None = None) -> None:
    """``python -m omnisoccer.monitor.app INBOX_FD OUT_FD``: the web process.

    The settings (token included: never on a command line, where ``ps`` would show it) come
    as the first message on the inbox pipe.
    """
    args = sys.argv[1:] if argv is None else argv
    inbox, out = Connection(int(args[0]), writable=False), Connection(int(args[1]), readable=False)
    cfg = json.loads(inbox.recv_bytes())
    run_web(
        inbox, out, cfg["host"], int(cfg["port"]), cfg["token"], float(cfg["rate_hz"]), cfg["title"]
    )


if __name__ == "__main__":
    main()
