"""The monitor in real headless Chromium: loads, moves, obeys a control, refuses
requests without the token, and is not blank."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

# Wall-clock figures (a seek under 1 s, robots moving within 1 s): `make test` runs these alone.
pytestmark = pytest.mark.serial


def _decode(png: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None, "screenshot is not a PNG"
    return img


def _canvas_box(browser) -> tuple[int, int, int, int]:
    r = browser.js(
        "const r = document.getElementById('field').getBoundingClientRect();"
        "return [r.left, r.top, r.width, r.height];"
    )
    return tuple(int(v) for v in r)


def _load(browser, live) -> None:
    browser.get(live.server.url)
    browser.wait_for(
        "return window.monitor && window.monitor.field && window.monitor.frames > 5;", timeout=15
    )


def test_page_loads_and_draws_every_robot(browser, live):
    _load(browser, live)
    title = browser.js("return document.title;")
    assert "omnisoccer" in title
    n_robots = browser.js("return window.monitor.frame.robots.length;")
    assert n_robots == 8
    rows = browser.js("return document.querySelectorAll('#robots tbody tr').length;")
    assert rows == 8
    assert browser.js("return document.getElementById('status').textContent;") == "live"


def test_robots_move_between_two_screenshots(browser, live):
    _load(browser, live)
    x, y, w, h = _canvas_box(browser)
    pos0 = browser.js("return window.monitor.frame.robots.map(r => r.truth);")
    a = _decode(browser.screenshot())[y : y + h, x : x + w]
    time.sleep(1.0)
    b = _decode(browser.screenshot())[y : y + h, x : x + w]
    pos1 = browser.js("return window.monitor.frame.robots.map(r => r.truth);")
    changed = np.any(np.abs(a.astype(int) - b.astype(int)) > 30, axis=2)
    # Robots drive 0.4-1.5 m/s: in 1 s each moves tens of pixels; 8 robots, ball and trails
    # change well over 1000 canvas pixels.
    assert changed.sum() > 1000, f"only {changed.sum()} canvas pixels changed"
    moved = np.hypot(*(np.array(pos1)[:, :2] - np.array(pos0)[:, :2]).T)
    # Most robots are on their way somewhere; a keeper or a robot holding its position may
    # stand (a robot with no head direction need not even turn while it waits).
    assert np.sum(moved > 0.2) >= 6, f"robots moved {moved} m in 1 s"


def test_screenshot_is_not_blank(browser, live, tmp_path):
    _load(browser, live)
    x, y, w, h = _canvas_box(browser)
    png = browser.screenshot()
    (tmp_path / "monitor.png").write_bytes(png)
    img = _decode(png)
    canvas = img[y : y + h, x : x + w]
    assert canvas.std() > 20.0
    # grass green, white lines, two team colours and the orange ball are all present
    b, g, r = (canvas[..., i].astype(int) for i in range(3))
    white = (b > 220) & (g > 220) & (r > 220)
    home = (b > 200) & (r < 120) & (g > 120)  # #4fa3ff
    away = (r > 220) & (g < 140) & (b < 120)  # #ff6b5e
    orange = (r > 220) & (g > 130) & (g < 200) & (b < 60)
    grass = (g > 90) & (r < 60) & (b < 70)
    for name, mask, least in (
        ("white lines", white, 2000),
        ("home robots", home, 300),
        ("away robots", away, 300),
        ("ball", orange, 20),
        ("grass", grass, 100_000),
    ):
        assert mask.sum() >= least, f"{name}: {mask.sum()} pixels < {least}"


def test_pause_control_changes_the_match(browser, live):
    _load(browser, live)
    assert not live.match.paused
    browser.click("#btn-pause")
    browser.wait_for("return window.monitor.frame.paused === true;", timeout=15)
    assert live.match.paused
    t0 = browser.js("return window.monitor.frame.t;")
    time.sleep(0.6)
    t1 = browser.js("return window.monitor.frame.t;")
    assert t1 == t0, "simulated time advanced while paused"
    assert browser.js("return document.getElementById('btn-pause').textContent;") == "resume"
    browser.click("#btn-pause")
    browser.wait_for("return window.monitor.frame.paused === false;", timeout=15)
    browser.wait_for(f"return window.monitor.frame.t > {t1} + 0.2;", timeout=10)  # it plays on


def test_referee_command_and_speed_reach_the_match(browser, live):
    _load(browser, live)
    browser.js("document.getElementById('sel-referee').value = 'FREEKICK_AWAY';")
    browser.click("#btn-referee")
    browser.wait_for("return window.monitor.frame.referee === 'FREEKICK_AWAY';", timeout=15)
    assert live.match.referee == "FREEKICK_AWAY"
    assert browser.js("return document.getElementById('referee').textContent;") == "FREEKICK_AWAY"
    browser.js(
        "const s = document.getElementById('sel-speed'); s.value = '5';"
        "s.dispatchEvent(new Event('change'));"
    )
    browser.wait_for("return window.monitor.frame.speed === 5;", timeout=15)
    # The wall time between the two reads lies between these bounds (each read is a WebDriver
    # round trip, slow on a loaded machine); the pacer may also catch up a backlog of 0.25 s.
    w0 = time.monotonic()
    t0 = browser.js("return window.monitor.frame.t;")
    w1 = time.monotonic()
    time.sleep(2.0)
    w2 = time.monotonic()
    dt = browser.js("return window.monitor.frame.t;") - t0
    w3 = time.monotonic()
    fastest, slowest = dt / (w2 - w1), dt / (w3 - w0)
    wall = f"{w2 - w1:.2f}-{w3 - w0:.2f} s"
    assert fastest > 3.0 and slowest < 7.0, f"at speed 5, {wall} of wall time advanced {dt} s"
    browser.js(
        "const s = document.getElementById('sel-speed'); s.value = '1';"
        "s.dispatchEvent(new Event('change'));"
    )
    browser.wait_for("return window.monitor.frame.speed === 1;", timeout=15)


def test_browser_without_token_is_refused(browser, live):
    url = live.server.url.split("?")[0]
    for bad in (url, url + "?token=wrong", url + "monitor.js", url + "api/state"):
        browser.get(bad)
        text = browser.js("return document.body.innerText;")
        assert "403" in text, f"{bad}: {text[:80]!r}"
        assert browser.js("return typeof window.monitor;") == "undefined"


def test_camera_image_is_shown(browser, live):
    _load(browser, live)
    browser.wait_for("return window.monitor.images > 2;", timeout=15)
    w = browser.js("return document.getElementById('camera').naturalWidth;")
    assert w == 120
    assert browser.js("return window.monitor.imageErrors;") == 0
    label = browser.js("return document.getElementById('camera-label').textContent;")
    assert label.startswith("home/1") and "1 ball" in label
    n_lines = browser.js("return window.monitor.frame.camera.detections.lines.length;")
    assert n_lines > 5


def test_replay_seek_bar_in_the_browser(browser, tmp_path):
    from omnisoccer.logs import LogReader, MatchRecorder, ReplayPlayer
    from omnisoccer.monitor import MonitorServer, SyntheticMatch

    match = SyntheticMatch(np.random.default_rng(11), dt=1 / 15)
    path = tmp_path / "replay.mcap"
    with MatchRecorder(path, match.field_view, foxglove_channels=False) as rec:
        for _ in range(15 * 120):  # two minutes
            rec.write(match.step())
    with LogReader(path) as log:
        server = MonitorServer(field=log.field(), title="replay")
        server.set_timeline(log.start, log.end)
        server.start(announce=False)
        player = ReplayPlayer(log, server)
        player.start()
        try:
            browser.get(server.url)
            browser.wait_for(
                "return window.monitor && window.monitor.timeline && window.monitor.frames > 3;",
                timeout=15,
            )
            assert (
                browser.js("return getComputedStyle(document.getElementById('seek-row')).display;")
                == "flex"
            )
            assert browser.js("return +document.getElementById('seek').max;") > 119.0
            t0 = time.perf_counter()
            browser.js(
                "const s = document.getElementById('seek'); s.value = '95';"
                "s.dispatchEvent(new Event('change'));"
            )
            browser.wait_for("return Math.abs(window.monitor.frame.t - 95) < 0.5;", timeout=10)
            assert time.perf_counter() - t0 < 1.0, "seek in the browser took over 1 s"
            label = browser.js("return document.getElementById('seek-label').textContent;")
            assert label.startswith("95.") and label.endswith("120.0 s")
        finally:
            player.stop()
            server.stop()


def test_real_match_in_the_browser_pauses_on_click(browser):
    import threading

    from omnisoccer.match import load_match
    from omnisoccer.monitor import FieldView, MonitorServer, play_with_monitor

    def make():
        return load_match("persia2003", "omni3", "omni3-onehead", seed=9)

    server = MonitorServer(field=FieldView.from_geometry(make().sim.field))
    server.start(announce=False)
    stop = threading.Event()
    th = threading.Thread(
        target=play_with_monitor,
        args=(make, server),
        daemon=True,
        kwargs={"speed": 1.0, "stop": stop},
    )
    th.start()
    try:
        browser.get(server.url)
        browser.wait_for(
            "return window.monitor && window.monitor.frame && window.monitor.frame.t > 0.5;",
            timeout=30,
        )
        assert browser.js("return window.monitor.frame.robots.length;") == 8
        browser.click("#btn-pause")
        browser.wait_for("return window.monitor.frame.paused === true;", timeout=15)
        t0 = browser.js("return window.monitor.frame.t;")
        time.sleep(0.5)
        assert browser.js("return window.monitor.frame.t;") == t0
        browser.click("#btn-pause")
        browser.wait_for(f"return window.monitor.frame.t > {t0} + 0.1;", timeout=15)
    finally:
        stop.set()
        th.join(10)
        server.stop()


def test_picking_a_robot_shows_its_camera_frame(browser):
    """A live in-process match with robot 0 on images: picked in the page's list, its
    camera frame (the camera's 640x480, detections drawn) refreshes a few times a second."""
    import threading

    from omnisoccer.match import load_match
    from omnisoccer.monitor import MonitorServer, play_with_monitor

    def make():
        return load_match("persia2003", "omni3", "omni3-onehead", seed=2, camera_source="images:0")

    server = MonitorServer()
    server.start(announce=False)
    stop = threading.Event()
    loop = threading.Thread(
        target=lambda: play_with_monitor(make, server, speed=1.0, stop=stop), daemon=True
    )
    loop.start()
    try:
        browser.get(server.url)
        browser.wait_for("return document.getElementById('sel-robotcam').length === 9;", 20)
        assert browser.js("return document.getElementById('sel-robotcam')[1].textContent;") == (
            "home 1 (images)"
        )
        browser.js(
            "const s = document.getElementById('sel-robotcam'); s.value = '0';"
            "s.dispatchEvent(new Event('change'));"
        )
        browser.wait_for("return window.monitor.robotCamera.shots >= 1;", 15)
        t0, n0 = time.monotonic(), browser.js("return window.monitor.robotCamera.shots;")
        time.sleep(2.0)
        n1 = browser.js("return window.monitor.robotCamera.shots;")
        assert (n1 - n0) / (time.monotonic() - t0) >= 2.0  # a few times a second
        size = browser.js(
            "const i = document.getElementById('robotcam');"
            "return [i.naturalWidth, i.naturalHeight];"
        )
        assert size == [640, 480]
        label = browser.js("return document.getElementById('robotcam-label').textContent;")
        assert label.startswith("images · t ")
    finally:
        stop.set()
        loop.join(10)
        server.stop()
