"""Odometry under slip: drive-wheel against free-wheel encoders, differential against direct.

One omni3 robot is driven hard (full-acceleration legs between random waypoints, so the drive
wheels slip on every launch and stop) by its controllers on ground truth, with the encoder
frames' time stamps jittered as a real robot's clock is. Four odometries integrate the same
frames: {drive, free} wheels x {differential, direct} method (paper section 6.1). Each one's
position and heading drift are recorded against the distance the robot really drove.

Under a realism profile (``OdometryJob.realism``) the robot's body is the one the profile
draws (wheel radii and motor constants off nominal, actuation delay), while the odometries
integrate with the nominal preset's geometry: the wheel-radius error is then a systematic drift
no filter sees.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from omnisoccer.core.config import RobotConfig, SimConfig, load_field, load_robot
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.core.realism import load_realism
from omnisoccer.experiments.runner import run_jobs, save_figure, write_result
from omnisoccer.localization.odometry import EncoderWheels, Odometry
from omnisoccer.sim.realism import simulator_in
from omnisoccer.sim.scenarios import TeamDriver

ESTIMATORS = ("drive_differential", "drive_direct", "free_differential", "free_direct")


@dataclass(frozen=True)
class OdometryJob:
    seed: int
    seconds: float
    stamp_jitter_s: float = 0.0005
    realism: str = "ideal"


def drive(job: OdometryJob) -> dict:
    """Drive the course once; return per estimator the drift traces and final figures."""
    nominal = load_robot("omni3")
    sim, _ = simulator_in(
        load_realism(job.realism),
        load_field("persia2003"),
        [nominal],
        [0],
        SimConfig(encoder_jitter_s=job.stamp_jitter_s),
        job.seed,
        job.seed,
    )
    sim.reset(poses=np.zeros((1, 3)), ball=(5.0, 3.5))
    rng = np.random.default_rng(job.seed)

    def hard(c: RobotConfig) -> RobotConfig:
        """A hard driver: accelerating at 4 m/s^2 (the preset: 3), near the traction limit."""
        controller = c.controller.model_copy(update={"accel_max": 4.0})
        return c.model_copy(update={"controller": controller})

    sim.robot_configs[0] = hard(sim.robot_configs[0])
    cfg = hard(nominal)  # what the odometries know of the robot
    driver = TeamDriver(sim)
    odos = {
        name: Odometry(
            EncoderWheels.from_robot(cfg, name.split("_")[0]),
            name.split("_")[1],
            np.zeros(3),
            sim.control_dt,
        )
        for name in ESTIMATORS
    }
    dist, last_xy, slipping = 0.0, np.zeros(2), 0
    trace = {
        "distance_m": [],
        **{f"{n}_m": [] for n in ESTIMATORS},
        **{f"{n}_deg": [] for n in ESTIMATORS},
    }
    target = np.zeros((1, 3))
    n_ticks = round(job.seconds / sim.control_dt)
    for k in range(n_ticks):
        if k % round(1.5 / sim.control_dt) == 0:
            target = np.array(
                [[rng.uniform(-4, 4), rng.uniform(-2.8, 2.8), rng.uniform(-np.pi, np.pi)]]
            )
        driver.step(target)
        frame = sim.sensor_frame(0)
        frame = replace(frame, t=frame.t + rng.normal(0.0, job.stamp_jitter_s))
        tr = sim.truth()
        truth = tr.robot_poses[0]
        slipping += int(tr.slipping[0])
        dist += float(np.hypot(*(truth[:2] - last_xy)))
        last_xy = truth[:2].copy()
        for odo in odos.values():
            odo.update(frame)
        if k % 20 == 0:
            trace["distance_m"].append(round(dist, 3))
            for name, odo in odos.items():
                p = odo.pose
                trace[f"{name}_m"].append(round(float(np.hypot(*(p[:2] - truth[:2]))), 4))
                trace[f"{name}_deg"].append(
                    round(float(np.degrees(abs(wrap_pi(p[2] - truth[2])))), 3)
                )
    final = {
        n: {
            "position_error_m": trace[f"{n}_m"][-1],
            "heading_error_deg": trace[f"{n}_deg"][-1],
            "drift_percent_of_distance": round(100 * trace[f"{n}_m"][-1] / max(dist, 1e-9), 3),
        }
        for n in ESTIMATORS
    }
    return {
        "seed": job.seed,
        "distance_m": dist,
        "final": final,
        "trace": trace,
        "slip_share": slipping / n_ticks,
    }


def summarise(results: list[dict]) -> dict:
    out = {
        "runs": len(results),
        "distance_m_mean": round(float(np.mean([r["distance_m"] for r in results])), 2),
        "slip_share": round(float(np.mean([r["slip_share"] for r in results])), 3),
    }
    for n in ESTIMATORS:
        out[n] = {
            k: round(float(np.mean([r["final"][n][k] for r in results])), 4)
            for k in ("position_error_m", "heading_error_deg", "drift_percent_of_distance")
        }
    out["drive_over_free_drift"] = round(
        out["drive_direct"]["position_error_m"] / max(out["free_direct"]["position_error_m"], 1e-9),
        2,
    )
    return out


def plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    colours = dict(zip(ESTIMATORS, ("#d85b3b", "#f0a030", "#3b7dd8", "#2a9d5c"), strict=True))
    for r in results:
        tr = r["trace"]
        for n in ESTIMATORS:
            label = n.replace("_", " ") if r is results[0] else None
            axes[0].plot(tr["distance_m"], tr[f"{n}_m"], color=colours[n], lw=1, label=label)
            axes[1].plot(tr["distance_m"], tr[f"{n}_deg"], color=colours[n], lw=1, label=label)
    axes[0].set(
        xlabel="distance driven (m)",
        ylabel="position drift (m)",
        yscale="log",
        title="Position drift under slip",
    )
    axes[1].set(
        xlabel="distance driven (m)",
        ylabel="heading drift (deg)",
        yscale="log",
        title="Heading drift under slip",
    )
    axes[0].legend()
    save_figure(fig, path)


def run(
    out_dir: Path, quick: bool = False, workers: int | None = None, realism: str = "ideal"
) -> dict:
    seeds, seconds = (2, 20.0) if quick else (6, 120.0)
    results = run_jobs(
        drive,
        [OdometryJob(s, seconds, realism=realism) for s in range(seeds)],
        "odometry: courses",
        workers,
    )
    figures = summarise(results)
    write_result(out_dir, "odometry", figures, realism)
    plot(results, out_dir / "odometry.png")
    return figures
