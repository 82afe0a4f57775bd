"""The world model: a single robot's ball and opponent errors against the fused model's.

In matches (omni3 v omni3-onehead) every robot's own sightings are scored against ground truth
at their capture time, and each team's fused model at every station cycle (``match.stats``).
The paper's claim: fusing all robots' observations on the ground station beats any one robot.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from omnisoccer.experiments.runner import MatchJob, play, run_jobs, save_figure, write_result


def summarise(results: list[dict]) -> dict:
    singles = [v for r in results for v in r["ball_error_single_m"] if v is not None]
    fused = [r["ball_error_m"]["fused"] for r in results if r["ball_error_m"]["fused"] is not None]
    best = [r["ball_error_m"]["best_single"] for r in results if r["ball_error_m"]["best_single"]]
    opp_f = [r["opponent_error_m"]["fused"] for r in results if r["opponent_error_m"]["fused"]]
    opp_s = [
        r["opponent_error_m"]["best_single"]
        for r in results
        if r["opponent_error_m"]["best_single"]
    ]
    right = [
        r["opponents_right_fraction"] for r in results if r["opponents_right_fraction"] is not None
    ]
    seen = [
        r["opponents_right_fraction_when_seen"]
        for r in results
        if r["opponents_right_fraction_when_seen"] is not None
    ]
    # Each station against the best robot of its own team: over all the station's cycles, and
    # over only the cycles that robot had a ball of its own (the same cycles: paired).
    teams = [p for r in results for p in r["ball_error_m"]["per_team"]]
    per_team = [p["ratio"] for p in teams if p["ratio"]]
    paired = [p["ratio_paired"] for p in teams if p.get("ratio_paired")]
    return {
        "ball_error_m": {
            "fused_median": round(float(np.median(fused)), 4),
            "best_single_median": round(float(np.median(best)), 4),
            "single_robot_medians": [round(v, 4) for v in singles],
            "ratio_fused_to_best_single": round(float(np.median(fused) / np.median(best)), 3),
            "ratio_per_team": [round(v, 3) for v in per_team],
            "ratio_per_team_median": round(float(np.median(per_team)), 3) if per_team else None,
            "ratio_per_team_paired": [round(v, 3) for v in paired],
            "ratio_per_team_paired_median": (
                round(float(np.median(paired)), 3) if paired else None
            ),
        },
        "opponent_error_m": {
            "fused_median": round(float(np.median(opp_f)), 4) if opp_f else None,
            "best_single_median": round(float(np.median(opp_s)), 4) if opp_s else None,
        },
        "opponents_right_fraction": round(float(np.mean(right)), 3) if right else None,
        "opponents_right_fraction_when_seen": round(float(np.mean(seen)), 3) if seen else None,
        "matches": len(results),
    }


def plot(figures: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    b = figures["ball_error_m"]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    singles = sorted(b["single_robot_medians"])
    ax.bar(range(len(singles)), np.array(singles) * 100, color="#aaaaaa", label="one robot's own")
    ax.axhline(b["fused_median"] * 100, color="#3b7dd8", lw=2, label="fused (ground station)")
    ax.set_xlabel("robot (sorted)")
    ax.set_ylabel("median ball error (cm)")
    ax.set_title("Ball position: each robot alone vs the fused world model")
    ax.legend()
    save_figure(fig, path)


def run(
    out_dir: Path, quick: bool = False, workers: int | None = None, realism: str = "ideal"
) -> dict:
    seeds, minutes = (2, 1.0) if quick else (3, 2.0)
    jobs = [
        MatchJob("persia2003", "omni3", "omni3-onehead", 200 + s, minutes, realism)
        for s in range(seeds)
    ]
    results = run_jobs(play, jobs, "worldmodel: matches", workers)
    figures = summarise(results)
    write_result(out_dir, "worldmodel", figures, realism)
    plot(figures, out_dir / "worldmodel.png")
    return figures
