"""Team strength: three-head against one-head against differential teams.

Every pairing plays over N seeds, each side at home half of the time; the figure is the goal
difference from the first-named type's side, with a 95 % confidence interval (Student t over
matches).
"""

from __future__ import annotations

from itertools import combinations
from pathlib import Path

import numpy as np
from scipy import stats

from omnisoccer.experiments.rotation import TYPES
from omnisoccer.experiments.runner import (
    MatchJob,
    play,
    round_robin,
    run_jobs,
    save_figure,
    write_result,
)

PAIRINGS = tuple(
    combinations(reversed(TYPES), 2)
)  # (omni3, onehead), (omni3, diff2), (onehead, diff2)


def jobs(
    seeds: int, minutes: float, field: str = "persia2003", realism: str = "ideal"
) -> list[MatchJob]:
    """Every pairing over ``seeds`` seeds from 100 (not the rotation experiment's matches)."""
    return round_robin(PAIRINGS, seeds, minutes, first_seed=100, field=field, realism=realism)


def summarise(results: list[dict]) -> dict:
    """Goal difference per pairing (first type's view): mean, 95 % CI, wins/draws/losses."""
    figures: dict = {"pairings": {}, "matches": len(results)}
    for a, b in PAIRINGS:
        diffs = []
        for r in results:
            home, away = r["job"]["home"], r["job"]["away"]
            s = r["score"]
            if (home, away) == (a, b):
                diffs.append(s["home"] - s["away"])
            elif (home, away) == (b, a):
                diffs.append(s["away"] - s["home"])
        d = np.asarray(diffs, float)
        n = len(d)
        half = (
            float(stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
        )
        figures["pairings"][f"{a} v {b}"] = {
            "goal_difference_mean": round(float(d.mean()), 3) if n else None,
            "ci95": [round(float(d.mean()) - half, 3), round(float(d.mean()) + half, 3)]
            if n > 1
            else None,
            "wins": int((d > 0).sum()),
            "draws": int((d == 0).sum()),
            "losses": int((d < 0).sum()),
            "goals_total": int(
                sum(
                    r["score"]["home"] + r["score"]["away"]
                    for r in results
                    if {r["job"]["home"], r["job"]["away"]} == {a, b}
                )
            ),
            "n": n,
        }
    return figures


def plot(figures: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(figures["pairings"])
    means = [figures["pairings"][n]["goal_difference_mean"] or 0.0 for n in names]
    ci = [figures["pairings"][n]["ci95"] or [m, m] for n, m in zip(names, means, strict=True)]
    err = np.array([[m - lo, hi - m] for m, (lo, hi) in zip(means, ci, strict=True)]).T
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.barh(
        names, means, xerr=err, capsize=4, color=["#3b7dd8" if m >= 0 else "#d85b3b" for m in means]
    )
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("goal difference per match (first team's view), 95 % CI")
    ax.set_title(f"Team strength over {figures['matches']} matches")
    save_figure(fig, path)


def run(
    out_dir: Path, quick: bool = False, workers: int | None = None, realism: str = "ideal"
) -> dict:
    seeds, minutes = (2, 2.0) if quick else (3, 3.0)
    results = run_jobs(play, jobs(seeds, minutes, realism=realism), "team: matches", workers)
    figures = summarise(results)
    write_result(out_dir, "team", figures, realism)
    plot(figures, out_dir / "team.png")
    return figures
