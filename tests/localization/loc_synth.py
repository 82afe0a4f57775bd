"""Synthetic trajectories and sensor streams for the localization tests (no simulator)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omnisoccer.core.config import RobotConfig
from omnisoccer.hal.frames import SensorFrame
from omnisoccer.robot.kinematics import WheelGeometry


@dataclass(frozen=True)
class Run:
    t: np.ndarray  # (k,) nominal sample times (s)
    poses: np.ndarray  # (k, 3) true poses
    frames: list[SensorFrame]


def sensor_run(
    robot: RobotConfig,
    seconds: float,
    rng: np.random.Generator,
    stamp_jitter_s: float = 0.0,
    drive_slip: float = 0.0,
    start=(0.0, 0.0, 0.0),
    dt: float = 0.005,
) -> Run:
    """Frames every ``dt`` s from a known trajectory: exact free-wheel rims, drive rims with a
    random per-step slip ``drive_slip`` (relative, 1 sigma, biased forward), stamps jittered."""
    sub = 5
    n = round(seconds / dt) + 1
    h = dt / sub
    fw = WheelGeometry.from_config(robot.free_wheels)
    dw = WheelGeometry.from_config(robot.wheels)
    pose = np.array(start, float)
    free_rim, drive_rim = np.zeros(fw.n), np.zeros(dw.n)
    poses = np.zeros((n, 3))
    frames = []
    tt = 0.0
    for k in range(n):
        poses[k] = pose
        stamp = k * dt + (rng.normal(0, stamp_jitter_s) if stamp_jitter_s > 0 and k else 0.0)
        free = np.floor(free_rim / (2 * np.pi * fw.radius) * robot.free_wheels.encoder_cpr)
        drive = np.floor(drive_rim / (2 * np.pi * dw.radius) * robot.wheels.encoder_cpr)
        frames.append(
            SensorFrame(
                stamp, 0, drive.astype(np.int64), free.astype(np.int64), np.ones(3, bool), -1
            )
        )
        if k == n - 1:
            break
        slip = 1.0 + drive_slip * (0.5 + rng.normal(size=dw.n)) if drive_slip else 1.0
        for _ in range(sub):
            tw = np.array([1.5 * np.sin(0.7 * tt), np.cos(0.5 * tt) - 0.5, 2.0 * np.sin(0.9 * tt)])
            free_rim += h * (fw.jacobian @ tw)
            drive_rim += h * (dw.jacobian @ tw) * slip
            c, s = np.cos(pose[2]), np.sin(pose[2])
            pose = pose + h * np.array([c * tw[0] - s * tw[1], s * tw[0] + c * tw[1], tw[2]])
            tt += h
    return Run(np.arange(n) * dt, poses, frames)
