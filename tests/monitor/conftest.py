"""Fixtures for the monitor tests: a live server fed by the synthetic match, and a real
headless Chromium driven through chromedriver's W3C HTTP API (urllib only, no selenium)."""

from __future__ import annotations

import base64
import json
import shutil
import socket
import subprocess
import tempfile
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from omnisoccer.monitor import MonitorServer, SyntheticMatch, feed

REPO = Path(__file__).resolve().parents[2]
CHROME_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--window-size=1400,900",
    "--hide-scrollbars",
]


def _find(*names: str) -> str | None:
    for n in names:
        if p := shutil.which(n):
            return p
    return None


def ensure_chromium() -> tuple[str | None, str | None, str]:
    """(chromium, chromedriver, reason): install via scripts/ensure-chromium.sh when absent."""
    chrome, driver = _find("chromium", "chromium-browser"), _find("chromedriver")
    if chrome and driver:
        return chrome, driver, ""
    script = REPO / "scripts" / "ensure-chromium.sh"
    try:
        out = subprocess.run(["bash", str(script)], capture_output=True, text=True, timeout=900)
        reason = (out.stdout + out.stderr).strip().splitlines()[-1:] or ["?"]
    except (OSError, subprocess.TimeoutExpired) as exc:
        reason = [str(exc)]
    chrome, driver = _find("chromium", "chromium-browser"), _find("chromedriver")
    return chrome, driver, f"chromium absent and could not be installed: {reason[0]}"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Browser:
    """One chromedriver process and one Chromium session (W3C WebDriver over HTTP)."""

    def __init__(self, chrome: str, driver: str) -> None:
        self.port = _free_port()
        self.profile = tempfile.mkdtemp(prefix="omnisoccer-chromium-")
        self.proc = subprocess.Popen(
            [driver, f"--port={self.port}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        self.base = f"http://127.0.0.1:{self.port}"
        deadline = time.monotonic() + 20
        while True:
            try:
                if self._call("GET", "/status")["value"].get("ready"):
                    break
            except (urllib.error.URLError, ConnectionError, OSError):
                pass
            if time.monotonic() > deadline:
                self.proc.kill()
                raise RuntimeError("chromedriver did not become ready in 20 s")
            time.sleep(0.1)
        caps = {
            "capabilities": {
                "alwaysMatch": {
                    "browserName": "chrome",
                    "goog:chromeOptions": {
                        "binary": chrome,
                        "args": [*CHROME_ARGS, f"--user-data-dir={self.profile}"],
                    },
                }
            }
        }
        self.session = self._call("POST", "/session", caps)["value"]["sessionId"]

    def _call(self, method: str, path: str, body: Any = None) -> Any:
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(
            self.base + path, data=data, method=method, headers={"Content-Type": "application/json"}
        )
        try:
            with urllib.request.urlopen(req, timeout=60) as resp:
                return json.loads(resp.read())
        except urllib.error.HTTPError as exc:
            raise RuntimeError(f"webdriver {method} {path}: {exc.read()[:300]!r}") from None

    def cmd(self, method: str, path: str, body: Any = None) -> Any:
        return self._call(method, f"/session/{self.session}{path}", body)["value"]

    def get(self, url: str) -> None:
        self.cmd("POST", "/url", {"url": url})

    def js(self, script: str, *args: Any) -> Any:
        return self.cmd("POST", "/execute/sync", {"script": script, "args": list(args)})

    def screenshot(self) -> bytes:
        return base64.b64decode(self.cmd("GET", "/screenshot"))

    def click(self, css: str) -> None:
        el = self.cmd("POST", "/element", {"using": "css selector", "value": css})
        eid = next(iter(el.values()))
        self.cmd("POST", f"/element/{eid}/click", {})

    def wait_for(self, script: str, timeout: float = 10.0) -> Any:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if value := self.js(script):
                return value
            time.sleep(0.1)
        raise AssertionError(f"timed out after {timeout} s waiting for: {script}")

    def quit(self) -> None:
        try:
            self._call("DELETE", f"/session/{self.session}")
        finally:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
            shutil.rmtree(self.profile, ignore_errors=True)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    chrome, driver, reason = ensure_chromium()
    if not (chrome and driver):
        pytest.skip(reason)
    b = Browser(chrome, driver)
    yield b
    b.quit()


class LiveMonitor:
    def __init__(self, camera: bool = True) -> None:
        self.match = SyntheticMatch(np.random.default_rng(7), camera=camera)
        self.server = MonitorServer(field=self.match.field_view)
        self.stop_event = threading.Event()

    def start(self) -> LiveMonitor:
        self.server.start(announce=False)
        self.thread = feed(self.server, self.match, self.stop_event, hz=30.0)
        return self

    def close(self) -> None:
        self.stop_event.set()
        self.thread.join(5)
        self.server.stop()


@pytest.fixture(scope="module")
def live() -> Iterator[LiveMonitor]:
    mon = LiveMonitor().start()
    yield mon
    mon.close()
