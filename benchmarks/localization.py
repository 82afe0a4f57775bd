"""Benchmark of self-localization: one camera update (line matching with 100 points plus the
filter, with a 0.1 s latency replay), goal triangulation, the pieces, and one robot's load in
a match.

The *match* figures replay what the agent asks of its Localizer (``agent/agent.py`` with the
default ``AgentParams``): a 200 Hz control loop that predicts on every 4th encoder frame and
reads ``estimate()`` on every tick (twice: own velocity and control) and once per camera frame,
30 Hz camera frames delivered 0.1 s after capture, no ``refine_vision_pose``. The time of all
those calls is summed per camera-frame interval (``match_frame_ms``) and per simulated second
(``match_ms_per_sim_s``; a 4 v 4 match needs 8 of them per simulated second).

Run: ``.venv/bin/python benchmarks/localization.py [--quick]``; the last line is one JSON
object (times in ms, medians and p99 over the timed calls, single thread).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.frames import SensorFrame
from omnisoccer.localization import (
    Localizer,
    LocalizerParams,
    match_lines,
    triangulate_goals,
)
from omnisoccer.localization.relocalization import global_hypotheses
from omnisoccer.robot.kinematics import WheelGeometry
from omnisoccer.sim.camera.synthetic import SyntheticDetector


def _stats(samples_s: list[float]) -> tuple[float, float]:
    a = np.asarray(samples_s) * 1e3
    return float(np.median(a)), float(np.percentile(a, 99))


class _Stream:
    """Encoder frames of a robot turning on a circle at 1.5 m/s, 0.8 rad/s (200 Hz)."""

    def __init__(self, robot, start):
        self.robot = robot
        self.fw = WheelGeometry.from_config(robot.free_wheels)
        self.dw = WheelGeometry.from_config(robot.wheels)
        self.twist = np.array([1.5, 0.0, 0.8])
        self.pose = np.array(start, float)
        self.t, self.free, self.drive = 0.0, np.zeros(3), np.zeros(3)

    def next(self, dt=0.005) -> SensorFrame:
        self.t += dt
        self.free += dt * self.fw.jacobian @ self.twist
        self.drive += dt * self.dw.jacobian @ self.twist
        c, s = np.cos(self.pose[2]), np.sin(self.pose[2])
        tw = self.twist
        self.pose = self.pose + dt * np.array([c * tw[0] - s * tw[1], s * tw[0] + c * tw[1], tw[2]])
        cpr = self.robot.free_wheels.encoder_cpr
        ticks = np.floor(self.free / (2 * np.pi * self.fw.radius) * cpr).astype(np.int64)
        dticks = np.floor(self.drive / (2 * np.pi * self.dw.radius) * 2048).astype(np.int64)
        return SensorFrame(self.t, 0, dticks, ticks, np.ones(3, bool), -1)


def bench_updates(preset: str, n: int, rng: np.random.Generator) -> dict[str, tuple[float, float]]:
    geo = FieldGeometry(load_field(preset))
    robot = load_robot("omni3")
    stream = _Stream(robot, (1.0, 0.5, 0.0))
    det = SyntheticDetector(geo, rng)
    loc = Localizer(geo, robot, rng, stream.pose.copy(), 0.0)
    pending, upd, pred, used = [], [], [], 0
    for _ in range(n * 7 + 40):
        frame = stream.next()
        t0 = time.perf_counter()
        loc.on_sensor_frame(frame)
        pred.append(time.perf_counter() - t0)
        if round(frame.t / 0.005) % 7 == 0:
            pending.append(det.detect(stream.pose, frame.t))
        if pending and pending[0].t <= frame.t - 0.1 + 1e-9:
            d = pending.pop(0)
            t0 = time.perf_counter()
            rep = loc.on_detections(d)
            upd.append(time.perf_counter() - t0)
            used += any(r.accepted for r in rep.results.values())
    assert used > 0.8 * len(upd), f"{preset}: only {used}/{len(upd)} updates accepted"
    return {"update": _stats(upd[5:]), "predict": _stats(pred[50:])}


def bench_match(preset: str, seconds: float, rng: np.random.Generator) -> dict[str, float]:
    """One robot's localization calls as in a match (see module docs), timed per camera-frame
    interval; the detections are made beforehand so only the Localizer is timed."""
    geo = FieldGeometry(load_field(preset))
    robot = load_robot("omni3")
    stream = _Stream(robot, (1.0, 0.5, 0.0))
    det = SyntheticDetector(geo, rng)
    params = LocalizerParams(refine_vision_pose=False, period_s=0.02)  # as the agent sets it
    loc = Localizer(geo, robot, rng, stream.pose.copy(), 0.0, params)
    n_ticks = round(seconds / 0.005)
    frames, cams, next_cam = [], {}, 0.0
    for k in range(n_ticks):
        frames.append(stream.next())
        if frames[-1].t >= next_cam - 1e-9:
            cams[k] = det.detect(stream.pose, frames[-1].t)
            next_cam += 1 / 30
    pending, per_frame, spent, used, n_det = [], [], 0.0, 0, 0
    for k, frame in enumerate(frames):
        t0 = time.perf_counter()
        if (k + 1) % 4 == 0:
            loc.on_sensor_frame(frame, now=frame.t)
        loc.estimate()  # the agent's own-velocity update
        if k in cams:
            pending.append(cams[k])
        if pending and pending[0].t <= frame.t - 0.1 + 1e-9:
            rep = loc.on_detections(pending.pop(0), now=frame.t)
            loc.estimate()  # the observation for the station
            used += any(r.accepted for r in rep.results.values())
            n_det += 1
        loc.estimate()  # control
        spent += time.perf_counter() - t0
        if k in cams and k:  # a camera-frame interval ends
            per_frame.append(spent)
            spent = 0.0
    total = sum(per_frame) + spent
    assert used > 0.8 * n_det, f"{preset}: only {used}/{n_det} camera frames accepted"
    med, p99 = _stats(per_frame[10:])
    return {"frame_median": med, "frame_p99": p99, "per_sim_s": total * 1e3 / seconds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions (well under 1 min)")
    args = ap.parse_args()
    n = 150 if args.quick else 1500
    rng = np.random.default_rng(0)

    msl = bench_updates("msl2024", n, rng)
    persia = bench_updates("persia2003", n // 3, rng)
    match = bench_match("persia2003", 10.0 if args.quick else 60.0, rng)

    geo = FieldGeometry(load_field("persia2003"))
    det = SyntheticDetector(geo, rng)
    poses = np.column_stack(
        [rng.uniform(-5, 5, n), rng.uniform(-3.5, 3.5, n), rng.uniform(-np.pi, np.pi, n)]
    )
    dets = [det.detect(p, 0.0) for p in poses]
    tri = []
    for p, d in zip(poses, dets, strict=True):
        t0 = time.perf_counter()
        triangulate_goals(d.goals, geo, p)
        tri.append(time.perf_counter() - t0)

    geo_m = FieldGeometry(load_field("msl2024"))
    from omnisoccer.localization import distance_map_for

    dmap = distance_map_for(geo_m.config)
    det_m = SyntheticDetector(geo_m, rng)
    lm, rel = [], []
    for k in range(n):
        p = np.array([rng.uniform(-9, 9), rng.uniform(-6, 6), rng.uniform(-np.pi, np.pi)])
        pts = det_m.detect(p, 0.0).line_points_rcs
        if len(pts) < 10:
            continue
        t0 = time.perf_counter()
        match_lines(pts, p + rng.normal(0, [0.05, 0.05, 0.02]), dmap)
        lm.append(time.perf_counter() - t0)
        if k < (10 if args.quick else 40):
            t0 = time.perf_counter()
            global_hypotheses(pts, geo_m, dmap, rng, heading_hint=p[2])
            rel.append(time.perf_counter() - t0)

    out = {
        "update_ms_median": round(msl["update"][0], 4),
        "update_ms_p99": round(msl["update"][1], 4),
        "update_goals_and_lines_ms_median": round(persia["update"][0], 4),
        "update_goals_and_lines_ms_p99": round(persia["update"][1], 4),
        "triangulation_ms_median": round(_stats(tri)[0], 4),
        "triangulation_ms_p99": round(_stats(tri)[1], 4),
        "line_match_100_points_ms_median": round(_stats(lm)[0], 4),
        "line_match_100_points_ms_p99": round(_stats(lm)[1], 4),
        "odometry_predict_ms_median": round(msl["predict"][0], 4),
        "odometry_predict_ms_p99": round(msl["predict"][1], 4),
        "relocalization_ms_median": round(_stats(rel[1:])[0], 3),
        "match_frame_ms_median": round(match["frame_median"], 4),
        "match_frame_ms_p99": round(match["frame_p99"], 4),
        "match_ms_per_sim_s": round(match["per_sim_s"], 2),
        "target_update_ms_median": 1.0,
        "repetitions": n,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
