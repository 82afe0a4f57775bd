"""A trained skill in matches: a team with the shipped shooting skill on every robot against
the same team without it.

Both teams are ``omni3`` with the default tactics, in the realistic world. Each seed is played
twice: once with the skill (``omnisoccer.envs.trained:shoot``, an exported PPO policy with its
gate: it plays only the finish of an attack, the robot's behaviours everything else;
``envs.skill``) on every robot of one side, and once with no skill at all. The skilled side
is home on even seeds and away on odd ones, and the plain match of a seed is scored from the
same side, so the two arms differ only in the skill.

Per match: the score, the goal difference from the skilled side, its shots, the skill's
hand-overs and the seconds it played (summed over the side's robots). Over all: per arm the
mean goal difference with a 95 % confidence interval (Student t over matches), the per-seed
difference between the arms with its interval, and how many seeds a paired test would need
to detect that difference with 80 % power (``heads.matches_for_power``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from omnisoccer.experiments.heads import matches_for_power
from omnisoccer.experiments.runner import run_jobs, save_figure, write_result

SKILL = "omnisoccer.envs.trained:shoot"


@dataclass(frozen=True)
class SkillJob:
    """One match: ``skilled`` (the skill on every robot of side ``seed % 2``: 0 home, 1 away,
    or no skill at all), seed, length (min, both halves), field and realism."""

    seed: int
    minutes: float
    skilled: bool
    field: str = "persia2003"
    realism: str = "realistic"
    skill: str = SKILL


def jobs(seeds: int, minutes: float, realism: str = "realistic") -> list[SkillJob]:
    """Every seed from 300 (no other experiment's matches) with and without the skill."""
    return [
        SkillJob(300 + s, minutes, skilled, realism=realism)
        for s in range(seeds)
        for skilled in (True, False)
    ]


def play_skill(job: SkillJob) -> dict:
    """Play one match to the end: its statistics (``match.stats``), the job, the skilled
    side and what the skill did (summed over that side's robots)."""
    from omnisoccer.envs.policy import attach_policy, load_policy
    from omnisoccer.match.runner import load_match

    side = job.seed % 2
    match = load_match(
        job.field,
        "omni3",
        "omni3",
        seed=job.seed,
        half_minutes=job.minutes / 2,
        realism=job.realism,
    )
    runners = []
    if job.skilled:
        policy = load_policy(job.skill)
        runners = [attach_policy(match, a.robot, policy) for a in match.agents if a.team == side]
    out = match.run()
    out["job"] = asdict(job)
    out["side"] = side
    out["skill"] = {
        "handovers": sum(r.handover.handovers for r in runners),
        "seconds": sum(r.handover.cycles for r in runners) / match.config.station_hz,
        "errors": sum(r.errors for r in runners),
    }
    return out


def _mean_ci(d: np.ndarray) -> tuple[float | None, list[float] | None]:
    n = len(d)
    if n == 0:
        return None, None
    mean = float(d.mean())
    if n < 2:
        return round(mean, 3), None
    half = float(stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n))
    return round(mean, 3), [round(mean - half, 3), round(mean + half, 3)]


def summarise(results: list[dict]) -> dict:
    """Per-match rows and the figures over all matches (see the module docs)."""
    rows = []
    for r in results:
        side, s = r["side"], r["score"]
        mine, theirs = ("home", "away") if side == 0 else ("away", "home")
        rows.append(
            {
                "seed": r["job"]["seed"],
                "skilled": r["job"]["skilled"],
                "side": mine,
                "score": [s["home"], s["away"]],
                "goals_for": s[mine],
                "goals_against": s[theirs],
                "goal_difference": s[mine] - s[theirs],
                "shots": r["shots"][mine],
                "minutes": r["minutes"],
                **{f"skill_{k}": v for k, v in r["skill"].items()},
            }
        )
    arms = {}
    for skilled, name in ((True, "skilled"), (False, "plain")):
        mine = [row for row in rows if row["skilled"] == skilled]
        mean, ci = _mean_ci(np.array([row["goal_difference"] for row in mine], float))
        minutes = sum(row["minutes"] for row in mine)
        arms[name] = {
            "matches": len(mine),
            "goal_difference_mean": mean,
            "goal_difference_ci95": ci,
            "goals_for": int(sum(row["goals_for"] for row in mine)),
            "goals_against": int(sum(row["goals_against"] for row in mine)),
            "shots_per_match": round(float(np.mean([row["shots"] for row in mine])), 2)
            if mine
            else None,
            "handovers_per_minute": round(sum(row["skill_handovers"] for row in mine) / minutes, 2)
            if minutes
            else None,
            "skill_seconds_per_minute": round(
                sum(row["skill_seconds"] for row in mine) / minutes, 2
            )
            if minutes
            else None,
            "policy_errors": int(sum(row["skill_errors"] for row in mine)),
        }
    by_seed: dict[int, dict[bool, int]] = {}
    for row in rows:
        by_seed.setdefault(row["seed"], {})[row["skilled"]] = row["goal_difference"]
    paired = np.array([v[True] - v[False] for v in by_seed.values() if len(v) == 2], float)
    mean, ci = _mean_ci(paired)
    sd = float(paired.std(ddof=1)) if len(paired) > 1 else float("nan")
    return {
        "matches": len(rows),
        "match_minutes": sorted({round(row["minutes"], 2) for row in rows}),
        "arms": arms,
        "paired_difference_mean": mean,
        "paired_difference_ci95": ci,
        "seeds_for_80pct_power": matches_for_power(mean or 0.0, sd) if len(paired) > 1 else None,
        "per_match": rows,
    }


def plot(figures: dict, path: Path) -> None:
    """Each arm's goal difference per seed, and the means with their 95 % intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = figures["per_match"]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for skilled, dx, colour, label in (
        (True, -0.2, "#3b7dd8", "with the skill"),
        (False, 0.2, "#999999", "without"),
    ):
        mine = [row for row in rows if row["skilled"] == skilled]
        ax.bar(
            [row["seed"] + dx for row in mine],
            [row["goal_difference"] for row in mine],
            0.4,
            color=colour,
            label=label,
        )
        arm = figures["arms"]["skilled" if skilled else "plain"]
        if arm["goal_difference_ci95"] is not None:
            lo, hi = arm["goal_difference_ci95"]
            ax.axhspan(lo, hi, color=colour, alpha=0.15)
            ax.axhline(arm["goal_difference_mean"], color=colour, lw=1.2)
    ax.axhline(0, color="k", lw=0.8)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("seed (the skilled side at home on even seeds)")
    ax.set_ylabel("goal difference, skilled side")
    ax.set_title(
        f"The shooting skill in {figures['matches']} matches "
        f"(bands: mean, 95 % CI; {figures['arms']['skilled']['handovers_per_minute']} "
        "hand-overs per minute)",
        fontsize=9,
    )
    save_figure(fig, path)


def run(
    out_dir: Path, quick: bool = False, workers: int | None = None, realism: str = "realistic"
) -> dict:
    seeds, minutes = (1, 1.0) if quick else (8, 2.0)
    results = run_jobs(play_skill, jobs(seeds, minutes, realism), "skill: matches", workers)
    figures = summarise(results)
    write_result(out_dir, "skill", figures, realism)
    plot(figures, out_dir / "skill.png")
    return figures
