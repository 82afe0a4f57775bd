"""Self-localization: odometry only, vision only and fused, with outliers and a kidnapping.

Runs the scripted aggressive course of ``experiments.course`` (hard starts and stops, turns,
a collision; 20 % of camera frames from a wrong pose for a second filter; a kidnapping at the
end) on both fields, and plots each estimator's error over time.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from omnisoccer.experiments.course import CourseParams, run_course
from omnisoccer.experiments.runner import run_jobs, save_figure, write_result

SHOWN = ("odometry_free_direct", "vision", "fused")


@dataclass(frozen=True)
class CourseJob:
    preset: str
    seed: int
    seconds: float
    realism: str = "ideal"


def course(job: CourseJob) -> dict:
    res = run_course(
        CourseParams(
            preset=job.preset,
            seconds=job.seconds,
            seed=job.seed,
            detector="vision",
            realism=job.realism,
        )
    )
    step = max(1, len(res.t) // 1500)
    return {
        "job": job.__dict__,
        "figures": res.as_dict(),
        "t": res.t[::step].round(3).tolist(),
        "t_kidnap": res.t_kidnap,
        "errors": {
            n: np.nan_to_num(res.errors[n][::step], nan=-1.0).round(4).tolist() for n in SHOWN
        },
    }


def summarise(results: list[dict]) -> dict:
    out: dict = {}
    for r in results:
        out.setdefault(r["job"]["preset"], []).append(r["figures"])
    figures: dict = {}
    for preset, runs in out.items():
        figures[preset] = {
            name: {
                k: round(float(np.mean([run[name][k] for run in runs])), 4)
                for k in ("rmse_m", "heading_rmse_deg", "max_error_m")
            }
            for name in (
                "odometry_drive",
                "odometry_free_differential",
                "odometry_free_direct",
                "vision",
                "fused",
            )
        }
        for k in ("relocalization_s", "outlier_shift_converged_m", "outliers_rejected_share"):
            figures[preset][k] = round(float(np.mean([run[k] for run in runs])), 4)
        figures[preset]["runs"] = len(runs)
    return figures


def plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    presets = sorted({r["job"]["preset"] for r in results})
    fig, axes = plt.subplots(len(presets), 1, figsize=(10, 3.2 * len(presets)), squeeze=False)
    colours = {"odometry_free_direct": "#f0a030", "vision": "#aaaaaa", "fused": "#3b7dd8"}
    for ax, preset in zip(axes[:, 0], presets, strict=True):
        r = next(r for r in results if r["job"]["preset"] == preset)
        t = np.array(r["t"])
        for name in SHOWN:
            e = np.array(r["errors"][name])
            ok = e >= 0
            style = {"ls": "none", "marker": ".", "ms": 2} if name == "vision" else {"lw": 1.2}
            ax.plot(t[ok], e[ok] * 100, color=colours[name], label=name.replace("_", " "), **style)
        ax.axvline(r["t_kidnap"], color="k", ls="--", lw=0.8)
        ax.text(r["t_kidnap"], ax.get_ylim()[1] * 0.8, " kidnapped", fontsize=8)
        ax.set(yscale="log", ylabel="position error (cm)", title=f"{preset}: error over the course")
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].legend(loc="upper left")
    save_figure(fig, path)


def run(
    out_dir: Path, quick: bool = False, workers: int | None = None, realism: str = "ideal"
) -> dict:
    seeds, seconds = (1, 15.0) if quick else (3, 60.0)
    jobs = [
        CourseJob(p, s, seconds, realism) for p in ("persia2003", "msl2024") for s in range(seeds)
    ]
    results = run_jobs(course, jobs, "localization: courses", workers)
    figures = summarise(results)
    write_result(out_dir, "localization", figures, realism)
    plot(results, out_dir / "localization.png")
    return figures
