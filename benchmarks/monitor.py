"""Monitor benchmark: updates per second delivered to a WebSocket client for 10 robots (target
30) and the monitor's overhead on the speed of the match loop (target < 5%).

The loop is the real in-process match (``omnisoccer.match``, 5 v 5 on persia2003) when it can
be built, else a synthetic loop at a fixed CPU cost per tick (labelled so in ``loop``). The
client is a separate process (as a browser would be) that counts frames.

Overhead: the loop runs in alternating segments with the monitor off (no listener) and on
(MatchMonitor listener building a frame whenever the server wants one), a client connected
throughout. ``overhead_fraction`` = median on-segment / median off-segment CPU time of this
process per tick - 1: the CPU the monitor (frame building in the loop, encoding and sending in
the server thread, all under one GIL) takes from the loop. CPU time, not wall time, because
the machine is shared and wall time swings by tens of percent between segments; the wall-time
figure is printed too (``overhead_fraction_wall``).

Prints one JSON object as its last line.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from omnisoccer.monitor import MonitorServer, SyntheticMatch
from omnisoccer.monitor.frames import FieldView
from omnisoccer.monitor.match_adapter import MatchMonitor

ROBOTS_PER_TEAM = 5


def client_main(url: str, seconds: float) -> None:
    """Child process: count frames for ``seconds``; print JSON stats."""
    from websockets.sync.client import connect

    arrivals = []
    with connect(url, max_size=2**22) as ws:
        ws.recv(timeout=10)  # field
        print("ready", flush=True)
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            try:
                msg = ws.recv(timeout=max(0.01, t_end - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(msg, str) and msg.startswith('{"type":"frame"'):
                arrivals.append(time.monotonic())
    gaps = np.diff(arrivals) * 1e3 if len(arrivals) > 1 else np.zeros(1)
    print(
        json.dumps(
            {
                "frames": len(arrivals),
                "seconds": seconds,
                "gap_ms_median": float(np.median(gaps)),
                "gap_ms_p99": float(np.percentile(gaps, 99)),
            }
        ),
        flush=True,
    )


def start_client(server: MonitorServer, seconds: float) -> subprocess.Popen:
    url = f"ws://127.0.0.1:{server.port}/ws?token={server.token}"
    proc = subprocess.Popen(
        [sys.executable, str(Path(__file__).resolve()), "--client", url, str(seconds)],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline().strip()
    if line != "ready":
        raise RuntimeError(f"benchmark client failed to connect: {line!r}")
    return proc


class _SyntheticLoop:
    """Stand-in for a match: a fixed CPU cost per 5 ms tick, frames from SyntheticMatch."""

    def __init__(self) -> None:
        self.frames = SyntheticMatch(
            np.random.default_rng(0), robots_per_team=ROBOTS_PER_TEAM, dt=0.005
        )
        self.listeners: list[Any] = []
        self.sim = self
        self.t = 0.0
        rng = np.random.default_rng(1)
        self._a = rng.normal(size=(60, 60))

    def step(self) -> None:
        x = self._a
        for _ in range(60):  # about 1 ms of numpy and interpreter work
            x = np.tanh(x @ self._a * 0.01)
        self.t += 0.005
        self.frames.t = self.t
        for listener in self.listeners:
            listener(self)


def _build(label_only: bool = False) -> tuple[Any, FieldView, str, Any]:
    try:
        from omnisoccer.match import load_match

        m = load_match("persia2003", "omni3", "omni3", seed=0, robots_per_team=ROBOTS_PER_TEAM)
        m.start()
        field = FieldView.from_geometry(m.sim.field)
        return m, field, "omnisoccer.match (5 v 5, persia2003)", None
    except Exception as exc:
        loop = _SyntheticLoop()
        label = (
            f"synthetic loop at fixed CPU cost (omnisoccer.match unavailable: "
            f"{type(exc).__name__}: {exc})"
        )
        return loop, loop.frames.field_view, label, loop.frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short segments (well under a minute)")
    ap.add_argument("--client", nargs=2, metavar=("URL", "SECONDS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.client:
        client_main(args.client[0], float(args.client[1]))
        return
    seg_ticks = 100 if args.quick else 200
    n_pairs = 14 if args.quick else 60
    rate_s = 4.0 if args.quick else 10.0

    loop, field, label, synthetic = _build()
    server = MonitorServer(field=field)
    server.start(announce=False)
    if synthetic is not None:

        class _SynthMonitor(MatchMonitor):
            def __call__(self, match: Any) -> None:
                if self.server.wants_frame():
                    self.server.publish(synthetic.frame())
                    self.frames_built += 1

        listener: MatchMonitor = _SynthMonitor(server=server)
    else:
        listener = MatchMonitor(server=server)
    for _ in range(50):
        loop.step()  # warm-up (numba, caches)

    # ---- updates per second to one client, with the loop running flat out
    client = start_client(server, rate_s)
    loop.listeners.append(listener)
    sim0, wall0 = loop.sim.t, time.perf_counter()
    while client.poll() is None:
        loop.step()
    rtf_on = (loop.sim.t - sim0) / (time.perf_counter() - wall0)
    out, _ = client.communicate()
    rate = json.loads(out.strip().splitlines()[-1])
    loop.listeners.remove(listener)

    # ---- overhead: alternate off / on segments, same loop
    client = start_client(server, 3600.0)
    off, on, off_wall, on_wall, off_main, on_main = [], [], [], [], [], []
    for k in range(2 * n_pairs):
        monitor_on = k % 2 == 1
        if monitor_on:
            loop.listeners.append(listener)
        c0, m0, t0 = time.process_time(), time.thread_time(), time.perf_counter()
        for _ in range(seg_ticks):
            loop.step()
        (on if monitor_on else off).append((time.process_time() - c0) / seg_ticks)
        (on_main if monitor_on else off_main).append((time.thread_time() - m0) / seg_ticks)
        (on_wall if monitor_on else off_wall).append((time.perf_counter() - t0) / seg_ticks)
        if monitor_on:
            loop.listeners.remove(listener)
    client.terminate()
    client.wait(5)
    stats = server.stats
    server.stop()
    med_off, med_on = statistics.median(off), statistics.median(on)
    print(
        json.dumps(
            {
                "loop": label,
                "robots": 2 * ROBOTS_PER_TEAM,
                "updates_per_s": round(rate["frames"] / rate["seconds"], 1),
                "update_gap_ms_median": round(rate["gap_ms_median"], 1),
                "update_gap_ms_p99": round(rate["gap_ms_p99"], 1),
                "overhead_fraction": round(med_on / med_off - 1.0, 4),
                "overhead_fraction_wall": round(
                    statistics.median(on_wall) / statistics.median(off_wall) - 1.0, 4
                ),
                "overhead_fraction_main_thread": round(
                    statistics.median(on_main) / statistics.median(off_main) - 1.0, 4
                ),
                "other_threads_cpu_ms_per_tick": round(
                    (statistics.fmean(on) - statistics.fmean(on_main)) * 1e3, 4
                ),
                # The monitor's CPU per wall second as a share of one core: what the overhead
                # would be with the loop on a core of its own (this machine is shared, so the
                # loop gets less than a core and each of its ticks spans more of the monitor's
                # 30 Hz work).
                "monitor_core_share": round(
                    (statistics.fmean(on) - statistics.fmean(off)) / statistics.fmean(on_wall), 4
                ),
                "tick_cpu_ms_median_off": round(med_off * 1e3, 3),
                "tick_cpu_ms_median_on": round(med_on * 1e3, 3),
                "tick_ms_p99_off": round(float(np.percentile(off_wall, 99)) * 1e3, 3),
                "tick_ms_p99_on": round(float(np.percentile(on_wall, 99)) * 1e3, 3),
                "rtf_with_monitor": round(rtf_on, 2),
                "frames_built": listener.frames_built,
                "frames_encoded": stats.encoded,
                "targets": {"updates_per_s": 30, "overhead_fraction": 0.05},
            }
        )
    )


if __name__ == "__main__":
    main()
