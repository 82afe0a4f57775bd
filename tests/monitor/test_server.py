"""The monitor server without a browser: access rules, controls, rate, publish cost."""

from __future__ import annotations

import http.client
import json
import threading
import time

import numpy as np
import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from omnisoccer.monitor import MonitorError, MonitorServer, SyntheticMatch
from omnisoccer.monitor.security import AccessPolicy


def _request(server, path, method="GET", body=None, headers=None):
    conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=5)
    conn.request(method, path, body=body, headers=headers or {})
    resp = conn.getresponse()
    data = resp.read()
    conn.close()
    return resp.status, data


@pytest.fixture(scope="module")
def server():
    match = SyntheticMatch(np.random.default_rng(5))
    srv = MonitorServer(field=match.field_view)
    srv.start(announce=False)
    srv.publish(match.step())
    yield srv
    srv.stop()


def test_binds_loopback_and_prints_a_token_url(capsys):
    srv = MonitorServer()
    url = srv.start()
    try:
        assert srv.host == "127.0.0.1"
        assert url.startswith(f"http://127.0.0.1:{srv.port}/?token=")
        assert len(srv.token) >= 40
        assert url in capsys.readouterr().out
        assert MonitorServer().token != srv.token
    finally:
        srv.stop()
        srv.stop()  # idempotent


@pytest.mark.parametrize("path", ["/", "/monitor.js", "/api/state", "/api/field", "/api/image"])
def test_requests_without_the_token_are_refused(server, path):
    assert _request(server, path)[0] == 403
    assert _request(server, path + "?token=" + "x" * 43)[0] == 403
    sep = "&" if "?" in path else "?"
    assert _request(server, f"{path}{sep}token={server.token}")[0] in (200, 404)


def test_foreign_host_header_is_refused_even_with_the_token(server):
    # DNS rebinding: the browser thinks it talks to evil.example, which resolves to 127.0.0.1
    status, body = _request(
        server, f"/?token={server.token}", headers={"Host": f"evil.example:{server.port}"}
    )
    assert status == 403 and b"Host" in body
    assert (
        _request(server, f"/?token={server.token}", headers={"Host": f"localhost:{server.port}"})[0]
        == 200
    )


def test_websocket_checks_token_origin_and_host(server):
    base = f"ws://127.0.0.1:{server.port}/ws"
    good = f"http://127.0.0.1:{server.port}"
    for url, headers in [
        (base, {"Origin": good}),
        (f"{base}?token=wrong", {"Origin": good}),
        (f"{base}?token={server.token}", {"Origin": "http://evil.example"}),
        (f"{base}?token={server.token}", {"Origin": f"http://127.0.0.1:{server.port + 1}"}),
        (f"{base}?token={server.token}", {"Origin": "null"}),
    ]:
        with pytest.raises(InvalidStatus) as info:
            connect(url, additional_headers=headers, open_timeout=5).close()
        assert info.value.response.status_code == 403, (url, headers)
    with connect(f"{base}?token={server.token}", additional_headers={"Origin": good}) as ws:
        first = json.loads(ws.recv(timeout=5))
        assert first["type"] == "field" and first["name"] == "persia2003"
        assert json.loads(ws.recv(timeout=5))["type"] == "frame"


def test_controls_over_http_and_websocket_reach_the_queue(server):
    body = json.dumps({"kind": "referee", "value": "KICKOFF_HOME"})
    assert _request(server, "/api/control", "POST", body)[0] == 403
    status, data = _request(server, f"/api/control?token={server.token}", "POST", body)
    assert status == 200 and json.loads(data)["ok"]
    status, data = _request(
        server,
        f"/api/control?token={server.token}",
        "POST",
        json.dumps({"kind": "speed", "value": -2}),
    )
    assert status == 400 and b"control speed" in data
    with connect(f"ws://127.0.0.1:{server.port}/ws?token={server.token}") as ws:
        ws.send(json.dumps({"type": "control", "kind": "pause"}))
        ws.send(json.dumps({"type": "control", "kind": "seek", "value": "soon"}))
        kinds: list[str] = []
        while not {"ack", "error"} <= set(kinds):
            kinds.append(json.loads(ws.recv(timeout=5))["type"])
    assert kinds.count("ack") == 1 and kinds.count("error") == 1
    deadline = time.monotonic() + 3.0
    got: list = []
    while len(got) < 2 and time.monotonic() < deadline:  # controls cross a pipe
        got += [(c.kind, c.value) for c in server.controls.drain()]
        time.sleep(0.02)
    assert got == [("referee", "KICKOFF_HOME"), ("pause", None)]


@pytest.mark.serial  # counts frames per wall second: beside another test worker on a busy
# machine the 300 Hz publisher falls behind (420 frames in 4.3 s at a load of 6 on 2 cores)
def test_fast_publisher_is_downsampled_to_the_client_rate(server):
    match = SyntheticMatch(np.random.default_rng(6), robots_per_team=5)
    stop = threading.Event()

    def publish_fast():  # ~300 Hz: a match at 10x real time with a 30 Hz monitor tick
        while not stop.is_set():
            server.publish(match.step())
            time.sleep(1 / 300)

    th = threading.Thread(target=publish_fast, daemon=True)
    with connect(f"ws://127.0.0.1:{server.port}/ws?token={server.token}") as ws:
        th.start()
        ws.recv(timeout=5)  # field
        t0, n = time.monotonic(), 0
        while time.monotonic() - t0 < 2.0:
            if json.loads(ws.recv(timeout=5))["type"] == "frame":
                n += 1
        ws.send(json.dumps({"type": "rate", "hz": 10}))
        time.sleep(0.3)
        t1, m = time.monotonic(), 0
        while time.monotonic() - t1 < 2.0:
            if json.loads(ws.recv(timeout=5))["type"] == "frame":
                m += 1
    stop.set()
    th.join()
    assert 40 <= n <= 66, f"{n} frames in 2 s at 30 Hz"  # 30 Hz, noisy machine
    assert 14 <= m <= 24, f"{m} frames in 2 s at 10 Hz"
    assert server.stats.published > 5 * server.stats.encoded


def test_publish_without_clients_encodes_nothing_and_wants_frame_needs_a_client(server):
    frame = SyntheticMatch(np.random.default_rng(8)).step()
    deadline = time.monotonic() + 3.0
    while server.client_count and time.monotonic() < deadline:  # earlier tests' clients
        time.sleep(0.05)
    assert server.client_count == 0
    assert not server.wants_frame()
    n = 20000
    encoded, published = server.stats.encoded, server.stats.published
    for _ in range(n):
        server.publish(frame)
    # Nobody watching: every frame is taken, none is encoded (the cost is measured in
    # benchmarks/monitor.py).
    assert server.stats.published - published == n
    assert server.stats.encoded == encoded
    with pytest.raises(MonitorError, match="expected MonitorFrame"):
        server.publish({"t": 0})


def test_bad_arguments_are_clear_errors(server):
    with pytest.raises(MonitorError, match="rate_hz"):
        MonitorServer(rate_hz=500)
    with pytest.raises(MonitorError, match="token"):
        MonitorServer(token="short")
    with pytest.raises(MonitorError, match="cannot bind"):
        MonitorServer(port=server.port).start(announce=False)
    with pytest.raises(MonitorError, match="already started"):
        server.start()


def test_access_policy_rules():
    p = AccessPolicy("t" * 43, "127.0.0.1", 8765)
    assert p.host_ok("127.0.0.1:8765") and p.host_ok("LOCALHOST:8765") and p.host_ok("[::1]:8765")
    assert not p.host_ok("127.0.0.1:8766") and not p.host_ok(None) and not p.host_ok("a.b:8765")
    assert p.origin_ok(None) and p.origin_ok("http://localhost:8765")
    assert not p.origin_ok("https://localhost:9999") and not p.origin_ok("file://")
    assert p.token_ok({"token": "t" * 43}, {})
    assert not p.token_ok({"token": "t" * 43}, {"x-monitor-token": "bad"})
    assert not p.token_ok({}, {})


def test_web_process_holds_no_token_on_its_command_line_and_its_death_is_survived():
    srv = MonitorServer()
    srv.start(announce=False)
    try:
        pid = srv._proc.pid
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            cmdline = f.read()
        assert srv.token.encode() not in cmdline  # ps must not show it
        frame = SyntheticMatch(np.random.default_rng(9)).step()
        srv._proc.kill()
        srv._proc.wait(5)
        srv._clients = 1  # pretend a client: force a send
        srv._next_due = 0.0
        srv.publish(frame)  # the pipe is broken: no exception
        assert srv.latest() is frame
    finally:
        srv.stop()
