"""Three heads against one: twenty 10-minute 4 v 4 matches, omni3 against
omni3-onehead (the same AI, only the kicker layout differs).

Seeds 0-19, the sides swapped on every other seed. Per match: the score, omni3's goal
difference and each type's rotations per robot per minute; over all: the mean goal difference
with a 95 % confidence interval (Student t over matches), omni3's wins, draws and losses, the
goals of each type and whether both scored, and a power calculation: how many matches a
two-sided test at the 5 % level needs to detect the measured mean goal difference with 80 %
power, given the measured spread between matches (:func:`matches_for_power`). It is long
(about 20 x 10 simulated minutes); with the experiment cache (``omnisoccer experiment heads``,
the default) a stopped run resumes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import stats

from omnisoccer.experiments.runner import (
    MatchJob,
    play,
    round_robin,
    run_jobs,
    save_figure,
    write_result,
)

THREE, ONE = "omni3", "omni3-onehead"


def jobs(
    seeds: int = 20, minutes: float = 10.0, field: str = "persia2003", realism: str = "ideal"
) -> list[MatchJob]:
    """omni3 against omni3-onehead over seeds ``0 .. seeds - 1``, sides swapped every other."""
    return round_robin([(THREE, ONE)], seeds, minutes, field=field, realism=realism)


def matches_for_power(
    effect: float, sd: float, alpha: float = 0.05, power: float = 0.8
) -> int | None:
    """Matches needed for a one-sample t test (two-sided, level ``alpha``) to detect a mean
    goal difference ``effect`` with probability ``power``, when matches spread by ``sd``:
    ``n = ((z_{1 - alpha/2} + z_power) sd / effect)^2`` (the normal approximation, which the t
    test reaches within a match or two at these sizes). None when ``effect`` is 0."""
    if effect == 0 or not np.isfinite(sd):
        return None
    z = stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(power)
    return int(np.ceil((z * sd / abs(effect)) ** 2))


def summarise(results: list[dict]) -> dict:
    """Per-match rows and the figures over all matches (see the module docs)."""
    rows = []
    for r in results:
        home, away = r["job"]["home"], r["job"]["away"]
        s, rpm = r["score"], r["rotations_per_minute"]
        sign = 1 if home == THREE else -1
        rows.append(
            {
                "seed": r["job"]["seed"],
                "home": home,
                "away": away,
                "score": [s["home"], s["away"]],
                "minutes": r["minutes"],
                "goal_difference": sign * (s["home"] - s["away"]),
                "goals": {home: s["home"], away: s["away"]},
                "rotations_per_minute": {home: rpm["home"], away: rpm["away"]},
            }
        )
    d = np.array([row["goal_difference"] for row in rows], float)
    n = len(d)
    half = float(stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n)) if n > 1 else None
    goals = {t: int(sum(row["goals"][t] for row in rows)) for t in (THREE, ONE)}
    rpm = (
        {
            t: round(float(np.mean([row["rotations_per_minute"][t] for row in rows])), 3)
            for t in (THREE, ONE)
        }
        if rows
        else {}
    )
    mean = round(float(d.mean()), 3) if n else None
    ci = None if half is None else [round(mean - half, 3), round(mean + half, 3)]
    sd = float(d.std(ddof=1)) if n > 1 else float("nan")
    return {
        "matches": n,
        "match_minutes": sorted({round(row["minutes"], 2) for row in rows}),
        "goal_difference_mean": mean,
        "goal_difference_ci95": ci,
        "goal_difference_sd": round(sd, 3) if n > 1 else None,
        "matches_for_80pct_power": matches_for_power(mean or 0.0, sd) if n > 1 else None,
        "omni3_wins_draws_losses": [int((d > 0).sum()), int((d == 0).sum()), int((d < 0).sum())],
        "goals": goals,
        "both_scored": all(g > 0 for g in goals.values()),
        "rotations_per_minute": rpm,
        "per_match": rows,
    }


def plot(figures: dict, path: Path) -> None:
    """omni3's goal difference per seed, with the mean and its 95 % interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = figures["per_match"]
    seeds = [row["seed"] for row in rows]
    diffs = [row["goal_difference"] for row in rows]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.bar(
        seeds,
        diffs,
        color=["#3b7dd8" if v > 0 else "#d85b3b" if v < 0 else "#999999" for v in diffs],
    )
    ax.axhline(0, color="k", lw=0.8)
    if figures["goal_difference_ci95"] is not None:
        lo, hi = figures["goal_difference_ci95"]
        ax.axhspan(lo, hi, color="#3b7dd8", alpha=0.15, label="mean, 95 % CI")
        ax.axhline(figures["goal_difference_mean"], color="#3b7dd8", lw=1.2)
        ax.legend(loc="upper right")
    ax.set_xlabel("seed (omni3 at home on even seeds)")
    ax.set_ylabel("omni3 goals minus one-head goals")
    ax.set_title(f"Three heads against one: {figures['matches']} matches")
    save_figure(fig, path)


def run(
    out_dir: Path, quick: bool = False, workers: int | None = None, realism: str = "ideal"
) -> dict:
    seeds, minutes = (2, 1.0) if quick else (20, 10.0)
    results = run_jobs(play, jobs(seeds, minutes, realism=realism), "heads: matches", workers)
    figures = summarise(results)
    write_result(out_dir, "heads", figures, realism)
    plot(figures, out_dir / "heads.png")
    return figures
