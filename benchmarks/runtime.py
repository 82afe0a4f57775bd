"""Runtime benchmark: loopback UDP latency of a signed observation -> assignment, codec/signing
throughput, and the ground-station cycle time with 10 robots.

Usage: ``.venv/bin/python benchmarks/runtime.py [--quick]``. The last line printed is one JSON
object. Keys:

- ``latency_ms_p50`` / ``latency_ms_p99`` / ``latency_ms_max``: robot process sends a sealed
  ``Observation`` over loopback UDP to a station *process*, which opens it (verify + decode) and
  answers with a sealed ``Assignments`` of one row; the robot opens that. Round trip,
  ping-pong, wall clock.
  ``latency_scope`` says what the station did in between.
- ``latency_station_ms_p50`` / ``latency_station_ms_p99``: the same observation -> assignment
  trip, but the station process runs a full cycle (fusion, AI Core, Role Engine) per
  observation, as the deployed station (``station.GroundStation`` with
  ``StationSettings.station_params``) would.
- ``station_cycle_ms_median`` / ``station_cycle_ms_p99``: one 30 Hz ground-station cycle with
  10 robots (``station.GroundStation`` on msl2024): open (verify + decode) 10 observations,
  fuse, decide, seal the model and the ``Assignments`` (one frame for all ten robots, as
  ``runtime.StationService`` sends it); ``station_cycle_ms_max`` the slowest. Both
  station measurements freeze the start-up heap first, as a deployed station does
  (``runtime.process.freeze_heap``). ``station_cycle_cpu_ms_median`` is the same
  in this process's CPU time (what one core would give on a machine shared with other work),
  with ``station_cycle_parts_cpu_ms`` splitting it into open / fuse / decide / seal.
  ``station_net_ms_median``: the network share alone (open 10 observations, seal their
  assignments), the reference measured in the same run.
- ``seal_us_median`` / ``open_us_median`` (and p99) over blocks of 100 observations, and
  ``*_per_s``: codec + signing throughput (one observation: one ball, five obstacles).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import time

import numpy as np

from omnisoccer.net import messages as m
from omnisoccer.net.channel import Channel
from omnisoccer.net.codec import codec_for
from omnisoccer.net.signing import Signer, Verifier
from omnisoccer.net.transport import UdpEndpoint
from omnisoccer.runtime.process import freeze_heap

KEY = b"benchmark-team-key-0123456789abc"
N_ROBOTS = 10


def make_channel(sender: int) -> Channel:
    codec = codec_for(m.MESSAGE_TYPES, version=m.MESSAGE_VERSION)
    return Channel(codec, Signer(KEY, sender), Verifier({0: KEY}))


def observation(robot: int, t: float, rng: np.random.Generator) -> m.Observation:
    """A typical observation: one ball and five obstacles."""
    return m.Observation(
        robot=robot,
        team=0,
        t=t,
        pose_fcs=rng.normal(size=3),
        balls=m.ball_rows(rng.normal(size=2), 2.0, 0.05, 0.9),
        obstacles=m.obstacle_rows(rng.normal(size=(5, 2)), 3.0, 0.1),
        kicker_ready=(True, True, False),
    )


def assignments(robots: list[int], t: float) -> m.Assignments:
    """A station's assignments at ``t``: one attacker row per robot of ``robots``."""
    k = len(robots)
    return m.Assignments(
        t=t,
        robot=tuple(robots),
        role=("attacker",) * k,
        behaviour=("dribble",) * k,
        target_fcs=np.tile([1.0, 2.0, 0.5], (k, 1)),
        aim_fcs=np.zeros((k, 2)),
        kick_kicker=(1,) * k,
        kick_speed=np.full(k, 5.0),
        mark=(-1,) * k,
    )


# ----------------------------------------------------------------------------- latency
def _station_main(port_q: mp.Queue) -> None:
    async def serve() -> None:
        ep = await UdpEndpoint.open(make_channel(0))
        port_q.put(ep.address[1])
        while True:
            r = await ep.recv(timeout=30.0)
            if r is None or isinstance(r.msg, m.Heartbeat):
                break
            ep.send(assignments([r.msg.robot], r.msg.t), r.source)
        ep.close()

    asyncio.run(serve())


async def _trips(port: int, n: int, warmup: int, make_obs) -> tuple[list[float], int]:
    """Send ``make_obs(i, rng)`` to the station ``n + warmup`` times, each time waiting for the
    Assignments it answers with; returns the round trips after the warm-up (ms) and the losses."""
    ep = await UdpEndpoint.open(make_channel(1))
    rng = np.random.default_rng(0)
    station = ("127.0.0.1", port)
    rtts, lost = [], 0
    for i in range(n + warmup):
        obs = make_obs(i, rng)
        t0 = time.perf_counter()
        ep.send(obs, station)
        while True:
            r = await ep.recv(timeout=1.0)
            if r is None or isinstance(r.msg, m.Assignments):
                break
        dt = time.perf_counter() - t0
        if r is None:
            lost += 1
            continue
        if i >= warmup:
            rtts.append(dt * 1e3)
    ep.send(m.Heartbeat(sender=1, team=0, t=0.0, seq=0, status="stop"), station)
    await asyncio.sleep(0.05)
    ep.close()
    return rtts, lost


async def _robot(port: int, n: int, warmup: int) -> tuple[list[float], int]:
    return await _trips(port, n, warmup, lambda i, rng: observation(1, time.perf_counter(), rng))


def _round_trips(station_main, robot, n: int, warmup: int, start_timeout: float):
    """Start ``station_main`` in a spawned process, run ``robot(port, n, warmup)`` against it,
    and return its ``(rtts, lost)``; the station process is always reaped."""
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    proc = ctx.Process(target=station_main, args=(q,), daemon=True)
    proc.start()
    try:
        port = q.get(timeout=start_timeout)
        return asyncio.run(robot(port, n, warmup=warmup))
    finally:
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.terminate()
            proc.join()


def bench_latency(n: int) -> dict:
    rtts, lost = _round_trips(_station_main, _robot, n, warmup=50, start_timeout=30.0)
    a = np.array(rtts)
    return {
        "latency_ms_p50": round(float(np.percentile(a, 50)), 3),
        "latency_ms_p99": round(float(np.percentile(a, 99)), 3),
        "latency_ms_max": round(float(a.max()), 3),
        "latency_samples": int(a.size),
        "latency_lost": lost,
        "latency_scope": "round trip robot->station->robot over loopback UDP, two processes; "
        "station = open(observation) + seal(assignments, one row), no world-model logic",
    }


def _station_cycle_main(port_q: mp.Queue) -> None:
    """A station process that runs a real cycle per observation (the runtime's station)."""
    from omnisoccer.core.config import load_field
    from omnisoccer.core.field import FieldGeometry
    from omnisoccer.runtime.station_service import StationSettings, team_robots
    from omnisoccer.station.station import GroundStation

    s = StationSettings(team=0)
    field = FieldGeometry(load_field(s.field))
    robots = team_robots(s.field, s.home, s.away, None, 0)
    station = GroundStation(0, field, robots, 1, s.station_params)
    freeze_heap()  # as the station service does once it is warm

    async def serve() -> None:
        ep = await UdpEndpoint.open(make_channel(0))
        port_q.put(ep.address[1])
        while True:
            r = await ep.recv(timeout=30.0)
            if r is None or isinstance(r.msg, m.Heartbeat):
                break
            station.on_observation(r.msg)
            world, orders = station.cycle(r.msg.t, m.GameState(t=r.msg.t, command="START"))
            ep.send(world, r.source)
            ep.send(orders, r.source)
        ep.close()

    asyncio.run(serve())


def _cycle_observation(i: int, rng: np.random.Generator) -> m.Observation:
    """Robot ``i % 4``'s observation at 30 Hz simulation time, as the station cycle wants it."""
    t_sim = i / 30.0
    obs = observation(i % 4, t_sim, rng)
    return m.Observation(
        robot=i % 4,
        team=0,
        t=t_sim,
        pose_fcs=np.array([-2.0, 0.5, 0.0]),
        balls=obs.balls,
        obstacles=obs.obstacles,
    )


async def _robot_cycle(port: int, n: int, warmup: int) -> tuple[list[float], int]:
    return await _trips(port, n, warmup, _cycle_observation)


def bench_latency_station(n: int) -> dict:
    """Observation -> assignment through a station process that runs a full cycle (fusion, AI
    Core, Role Engine; persia2003, 4 robots) for every observation it receives."""
    rtts, lost = _round_trips(_station_cycle_main, _robot_cycle, n, warmup=30, start_timeout=60.0)
    a = np.array(rtts)
    return {
        "latency_station_ms_p50": round(float(np.percentile(a, 50)), 3),
        "latency_station_ms_p99": round(float(np.percentile(a, 99)), 3),
        "latency_station_lost": lost,
        "latency_station_scope": "observation -> assignment over loopback UDP, two processes; "
        "the station (the deployed GroundStation, 4 robots) fuses and decides on every observation",
    }


# ----------------------------------------------------------------------------- throughput
def bench_codec(reps: int, block: int = 100) -> dict:
    """Seal and open times per observation: the median (and p99) over blocks of ``block``."""
    rng = np.random.default_rng(1)
    tx, rx = make_channel(1), make_channel(0)
    obs = [observation(1, i * 0.033, rng) for i in range(reps)]
    seal_us, open_us = [], []
    for i in range(0, reps, block):
        chunk = obs[i : i + block]
        t0 = time.perf_counter()
        frames = [tx.seal(o) for o in chunk]
        t1 = time.perf_counter()
        opened = [rx.open(f) for f in frames]
        t2 = time.perf_counter()
        assert all(o is not None for o in opened)
        seal_us.append((t1 - t0) / len(chunk) * 1e6)
        open_us.append((t2 - t1) / len(chunk) * 1e6)
    s50, o50 = float(np.median(seal_us)), float(np.median(open_us))
    return {
        "observation_bytes": len(frames[0]),
        "seal_us_median": round(s50, 2),
        "seal_us_p99": round(float(np.percentile(seal_us, 99)), 2),
        "open_us_median": round(o50, 2),
        "open_us_p99": round(float(np.percentile(open_us, 99)), 2),
        "seal_per_s": round(1e6 / s50),
        "open_per_s": round(1e6 / o50),
    }


def _synthetic_observations(
    rng: np.random.Generator, t: float, poses: np.ndarray, opponents: np.ndarray, ball: np.ndarray
) -> list[m.Observation]:
    """Each of our robots sees the ball and five opponents, with noise."""
    out = []
    for i, pose in enumerate(poses):
        seen = opponents[rng.choice(len(opponents), 5, replace=False)]
        seen = seen + rng.normal(0.0, 0.05, seen.shape)
        out.append(
            m.Observation(
                robot=i,
                team=0,
                t=t,
                pose_fcs=pose,
                balls=m.ball_rows(
                    ball + rng.normal(0.0, 0.03, 2), float(np.hypot(*(ball - pose[:2]))), 0.05
                ),
                obstacles=m.obstacle_rows(seen, np.hypot(*(seen - pose[:2]).T), 0.1),
            )
        )
    return out


def _ground_station_cycles(n_cycles: int, warmup: int = 30) -> dict[str, np.ndarray]:
    """Full station cycles: open 10 observations, fuse, decide, seal model + assignments.

    Returns wall ms per cycle (``wall``) and CPU ms per cycle and per part (``cpu``, ``open``,
    ``fuse``, ``decide``, ``seal``)."""
    from omnisoccer.core.config import load_field, load_robot
    from omnisoccer.core.field import FieldGeometry
    from omnisoccer.station import GroundStation

    fc = load_field("msl2024").model_copy(update={"robots_per_team": N_ROBOTS})
    configs = {i: load_robot("omni3") for i in range(N_ROBOTS)}
    station = GroundStation(0, FieldGeometry(fc), configs, 1)
    rng = np.random.default_rng(3)
    hx, hy = fc.length / 2, fc.width / 2
    poses = np.c_[
        rng.uniform(-hx, hx, N_ROBOTS), rng.uniform(-hy, hy, N_ROBOTS), rng.uniform(-3, 3, N_ROBOTS)
    ]
    opponents = np.c_[rng.uniform(-hx, hx, N_ROBOTS), rng.uniform(-hy, hy, N_ROBOTS)]
    robots = [make_channel(i + 1) for i in range(N_ROBOTS)]
    ch = make_channel(0)
    ball = np.array([0.0, 0.0])
    out: dict[str, list[float]] = {k: [] for k in ("wall", "cpu", "open", "fuse", "decide", "seal")}
    cpu = time.process_time
    for c in range(n_cycles + warmup):
        t = c / 30.0
        ball = ball + np.array([0.03, 0.01])
        observations = _synthetic_observations(rng, t, poses, opponents, ball)
        frames = [r.seal(o) for r, o in zip(robots, observations, strict=True)]
        if c == warmup:
            freeze_heap()  # warm now: as the station service does before it is ready
        w0, c0 = time.perf_counter(), cpu()
        for f in frames:
            got = ch.open(f)
            if got is not None:
                station.on_observation(got.msg)
        c1 = cpu()
        world = station.fuse(t)
        c2 = cpu()
        world, orders = station.decide(world, m.GameState(t=t, command="START"))
        c3 = cpu()
        replies = [ch.seal(world), ch.seal(orders)]
        c4, w4 = cpu(), time.perf_counter()
        assert len(orders) == N_ROBOTS and all(replies)
        if c >= warmup:
            parts = ((w4 - w0), (c4 - c0), (c1 - c0), (c2 - c1), (c3 - c2), (c4 - c3))
            for k, v in zip(out, parts, strict=True):
                out[k].append(v * 1e3)
    return {k: np.array(v) for k, v in out.items()}


def _net_only_cycles(n_cycles: int) -> np.ndarray:
    rng = np.random.default_rng(2)
    robots = [make_channel(r + 1) for r in range(N_ROBOTS)]
    st = make_channel(0)
    times = np.empty(n_cycles)
    for c in range(n_cycles):
        frames = [ch.seal(observation(i + 1, c / 30.0, rng)) for i, ch in enumerate(robots)]
        t0 = time.perf_counter()
        got = [st.open(f) for f in frames]
        reply = st.seal(assignments([r.msg.robot for r in got if r is not None], c / 30.0))
        times[c] = (time.perf_counter() - t0) * 1e3
        assert None not in got and reply  # every observation opened, as before
    return times


def bench_station_cycle(n_cycles: int) -> dict:
    """The station cycle with 10 robots at 30 Hz, and its network share as the reference."""
    net = _net_only_cycles(n_cycles)
    cycles = _ground_station_cycles(n_cycles)

    def med(a: np.ndarray) -> float:
        return round(float(np.median(a)), 3)

    return {
        "station_net_ms_median": med(net),
        "station_net_scope": "open (verify+decode) 10 observations + seal their assignments",
        "station_cycle_ms_median": med(cycles["wall"]),
        "station_cycle_ms_p99": round(float(np.percentile(cycles["wall"], 99)), 3),
        "station_cycle_ms_max": round(float(cycles["wall"].max()), 3),
        "station_cycle_cpu_ms_median": med(cycles["cpu"]),
        "station_cycle_parts_cpu_ms": {
            k: med(cycles[k]) for k in ("open", "fuse", "decide", "seal")
        },
        "station_cycle_source": (
            "omnisoccer.station.GroundStation, one team of 10 robots on msl2024: open 10 "
            "observations (ball + 5 obstacles each), fuse, decide, seal model + assignments"
        ),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sample, well under a minute")
    args = ap.parse_args()
    n_rt, n_codec, n_cycles = (300, 2000, 150) if args.quick else (3000, 20000, 1500)
    out = {"quick": args.quick}
    out.update(bench_latency(n_rt))
    out.update(bench_latency_station(n_rt // 2))
    out.update(bench_codec(n_codec))
    out.update(bench_station_cycle(n_cycles))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
