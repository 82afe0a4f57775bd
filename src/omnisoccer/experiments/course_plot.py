"""The error plot of a course run: every estimator's position error over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omnisoccer.experiments.course import CourseResult


def plot_errors(result: CourseResult, path: str | Path, title: str = "") -> Path:
    """Write a PNG of the position error (m, log scale) of each estimator against time (s),
    collision windows shaded and the kidnapping marked.

    Args:
        result: a course run.
        path: where to write the PNG.
        title: the figure title.

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, ax = plt.subplots(figsize=(11, 5.5), dpi=110)
    t = result.t
    for name, err in result.errors.items():
        if name == "vision":
            ok = np.isfinite(err)
            ax.plot(t[ok], np.maximum(err[ok], 1e-4), ".", ms=2.5, alpha=0.5, label=name)
        else:
            ax.plot(t, np.maximum(err, 1e-4), lw=1.2 if name == "fused" else 0.9, label=name)
    coll = result.collision.astype(float)
    ax.fill_between(
        t, 1e-4, 20, where=coll > 0, color="grey", alpha=0.2, lw=0, label="collision window"
    )
    if np.isfinite(result.t_kidnap):
        ax.axvline(result.t_kidnap, color="r", ls="--", lw=0.8)
        ax.text(result.t_kidnap, 3.0, " kidnapped", color="r", fontsize=8)
    ax.axhline(0.05, color="k", ls=":", lw=0.8)
    ax.text(t[0], 0.055, "5 cm", fontsize=8)
    ax.set_yscale("log")
    ax.set_ylim(1e-3, 10)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position error (m)")
    sub = (
        f"relocalization after a {result.kidnap_distance_m:.1f} m kidnapping: "
        f"{result.relocalization_s:.2f} s"
    )
    ax.set_title(f"{title}\n{sub}" if title else sub, fontsize=10)
    ax.legend(loc="upper left", fontsize=8, ncol=3)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
