"""Rotations per robot per minute for the paper's three robot types (its figure 5).

The paper counted complete rotations per robot per minute in real matches: about 5 for an omni
robot with one kicker and 2 for the three-kicker robot (about 60 % fewer). Here every pairing of
the three types (diff2, omni3-onehead, omni3) plays over several seeds, and each robot's turning
(``match.stats``: |heading change| summed at 10 Hz, 2 pi per rotation) is averaged per type.
"""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import numpy as np

from omnisoccer.experiments.runner import (
    MatchJob,
    play,
    round_robin,
    run_jobs,
    save_figure,
    write_result,
)

TYPES = ("diff2", "omni3-onehead", "omni3")
PAPER_RPM = {"omni3-onehead": 5.0, "omni3": 2.0}  # the paper's measurement


def jobs(
    seeds: int, minutes: float, field: str = "persia2003", realism: str = "ideal"
) -> list[MatchJob]:
    """Every pairing of :data:`TYPES` over ``seeds`` seeds (sides swapped every other seed)."""
    return round_robin(combinations(TYPES, 2), seeds, minutes, field=field, realism=realism)


def summarise(results: list[dict]) -> dict:
    """Rotations per minute per robot type: mean over robots and matches, and its spread."""
    per_type: dict[str, list[float]] = {t: [] for t in TYPES}
    per_match: dict[str, list[float]] = {t: [] for t in TYPES}
    for r in results:
        rpm, presets = r["rotations_per_minute_per_robot"], r["presets"]
        for t in TYPES:
            vals = [v for v, p in zip(rpm, presets, strict=True) if p == t]
            per_type[t] += vals
            if vals:
                per_match[t].append(float(np.mean(vals)))
    mean = {t: float(np.mean(v)) for t, v in per_type.items() if v}
    return {
        "rotations_per_minute": {t: round(v, 3) for t, v in mean.items()},
        "rotations_per_minute_std": {t: round(float(np.std(per_match[t])), 3) for t in mean},
        "ratio_three_head_to_one_head": round(mean["omni3"] / mean["omni3-onehead"], 3),
        "paper": {"rotations_per_minute": PAPER_RPM, "ratio_three_head_to_one_head": 0.4},
        "matches": len(results),
        "match_minutes": results[0]["minutes"] if results else 0.0,
    }


def plot(figures: dict, path: Path) -> None:
    """A bar chart like the paper's figure 5, with the paper's values beside ours."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rpm, std = figures["rotations_per_minute"], figures["rotations_per_minute_std"]
    names = [t for t in TYPES if t in rpm]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.bar(
        x - 0.2,
        [rpm[n] for n in names],
        0.4,
        yerr=[std[n] for n in names],
        capsize=4,
        label="omnisoccer (mean, std over matches)",
        color="#3b7dd8",
    )
    paper = [PAPER_RPM.get(n, np.nan) for n in names]
    ax.bar(x + 0.2, paper, 0.4, label="paper (RoboCup 2003)", color="#aaaaaa")
    ax.set_xticks(
        x, ["two-wheel\n(diff2)", "omni, one head\n(omni3-onehead)", "omni, three heads\n(omni3)"]
    )
    ax.set_ylabel("complete rotations per robot per minute")
    ax.set_title(
        f"Rotation rate ({figures['matches']} matches of {figures['match_minutes']:.0f} min)"
    )
    ax.legend()
    save_figure(fig, path)


def run(
    out_dir: Path, quick: bool = False, workers: int | None = None, realism: str = "ideal"
) -> dict:
    """Play the matches, write ``rotation.json`` and ``rotation.png``; return the figures."""
    seeds, minutes = (2, 2.0) if quick else (3, 3.0)
    results = run_jobs(play, jobs(seeds, minutes, realism=realism), "rotation: matches", workers)
    figures = summarise(results)
    write_result(out_dir, "rotation", figures, realism)
    plot(figures, out_dir / "rotation.png")
    return figures
