"""Time to score from a loose ball: one robot alone against an empty goal, omni3 against
omni3-onehead from the same starts (truth as belief: the AI, the trajectory and the robot,
not sensing).

The paper's case for three kickers is that the robot turns at most 60 degrees to kick, so it
should get to the ball and shoot sooner. This drill measures how much sooner, for two kinds of
start (the same random starts for both layouts, per seed):

- ``far``: the ball anywhere in a 4 m x 5 m box in front of the goal, the robot anywhere in a
  6 m x 6 m box, any heading (the drill test's starts);
- ``near``: the ball 0.4-0.7 m from the robot in any direction, any heading: the turn is most
  of what the robot has to do.

Per trial: whether it scored within ``seconds``, when, and the complete rotations it made. Per
layout and kind: the share scored, the median time to score and the mean rotations; and over
the starts both layouts scored from, omni3's time minus one-head's (mean, 95 % CI).

Under a realism profile (``DrillJob.realism``) the drill plays in the profile's world as far as
motion goes: the robot's body as built (motor constants, wheel radii, kick spread) and its
actuation delay, the field as built; the AI still plays on truth, so sensing errors are not
part of this measure (the matches measure them).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from omnisoccer.experiments.runner import run_jobs, save_figure, write_result

THREE, ONE = "omni3", "omni3-onehead"
STARTS = ("far", "near")
NEAR_GAP = (0.4, 0.7)  # m, robot centre to ball, for "near" starts


@dataclass(frozen=True)
class DrillJob:
    """``trials`` starts of one kind for one layout; the starts depend on ``seed`` only."""

    preset: str
    start: str
    seed: int
    trials: int
    seconds: float = 10.0
    realism: str = "ideal"


def starts(kind: str, seed: int, trials: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``trials`` (robot pose (3,), ball (2,)) starts of ``kind`` (FCS, m, rad), persia2003
    field (the goal attacked at +x)."""
    if kind not in STARTS:
        raise ValueError(f"drill start {kind!r}: choose from {STARTS}")
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(trials):
        if kind == "far":
            ball = np.array([rng.uniform(-1, 3), rng.uniform(-2.5, 2.5)])
            pose = np.array([rng.uniform(-4, 2), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)])
        else:
            pose = np.array(
                [rng.uniform(-1, 3), rng.uniform(-2.5, 2.5), rng.uniform(-np.pi, np.pi)]
            )
            a, gap = rng.uniform(-np.pi, np.pi), rng.uniform(*NEAR_GAP)
            ball = pose[:2] + gap * np.array([math.cos(a), math.sin(a)])
        out.append((pose, ball))
    return out


def shooting_trials(job: DrillJob) -> dict:
    """Run ``job``'s trials: brain, runner and pose controller drive robot 0 against an empty
    goal (robot 1, parked in a corner, stands still). Returns the job and per trial
    ``scored_s`` (s, None: no goal in time or the ball left the field) and ``rotations``."""
    from omnisoccer.core.config import SimConfig, load_field, load_robot
    from omnisoccer.core.field import FieldGeometry
    from omnisoccer.core.realism import load_realism
    from omnisoccer.hal.frames import ActuatorCommand
    from omnisoccer.match.oracle import truth_world
    from omnisoccer.net.messages import GameState
    from omnisoccer.robot.control import PoseController
    from omnisoccer.sim.realism import simulator_in
    from omnisoccer.strategy import BehaviourRunner, TeamBrain

    field, cfg = load_field("persia2003"), load_robot(job.preset)  # what the AI believes
    sim, world = simulator_in(
        load_realism(job.realism),
        field,
        [cfg, load_robot(THREE)],
        [0, 1],
        SimConfig(),
        job.seed,
        job.seed,
    )
    geometry = sim.field if world.field is field else FieldGeometry(field)
    n_plan = round(1 / 30 / sim.control_dt)
    goal_half = sim.field.config.goal.inner_width / 2
    game = GameState(t=0.0, command="START")
    trials = []
    for pose, ball in starts(job.start, job.seed, job.trials):
        sim.reset(poses=[pose, [-5.8, 3.8, 0.0]], ball=ball)
        brain = TeamBrain(geometry, {0: cfg, 9: cfg}, 0, 1, goalkeeper=9)  # no keeper
        runner = BehaviourRunner(geometry, cfg, 0, 0, 1)
        ctl = PoseController(cfg, 1, sim.control_dt)
        turned, last, scored = 0.0, float(pose[2]), None
        for s in range(round(job.seconds / sim.control_dt)):
            tr = sim.truth()
            mouth = sim.ball_in_mouth(0)
            if s % n_plan == 0:
                w = truth_world(sim, 0, [0])
                cmd = runner.step(brain.decide(w, game)[0], tr.robot_poses[0], w, game, mouth)
            out = ctl.step(
                tr.robot_poses[0][None],
                tr.robot_twists_fcs[0][None],
                cmd.target[None],
                cmd.target_twist[None],
            )
            kick = cmd.kick if cmd.kick is not None and cmd.kick[0] == mouth else (-1, 0.0)
            sim.apply(0, ActuatorCommand(out.voltages[0], *kick))
            sim.apply(1, ActuatorCommand(np.zeros(3)))
            sim.step_control()
            tr = sim.truth()
            turned += abs(math.remainder(float(tr.robot_poses[0, 2]) - last, 2 * math.pi))
            last = float(tr.robot_poses[0, 2])
            bx, by = float(tr.ball_pos[0]), float(tr.ball_pos[1])
            if bx > sim.field.half_length and abs(by) < goal_half:
                scored = round(sim.t, 3)
                break
            if not sim.field.in_field((bx, by)):
                break
        trials.append({"scored_s": scored, "rotations": round(turned / (2 * math.pi), 3)})
    return {"job": asdict(job), "trials": trials}


def jobs(seeds: int, trials: int, seconds: float = 10.0, realism: str = "ideal") -> list[DrillJob]:
    """Every start kind and seed ``0 .. seeds - 1`` for both layouts."""
    return [
        DrillJob(p, kind, seed, trials, seconds, realism)
        for kind in STARTS
        for seed in range(seeds)
        for p in (THREE, ONE)
    ]


def _mean_ci(d: np.ndarray) -> tuple[float | None, list[float] | None]:
    if len(d) == 0:
        return None, None
    mean = float(d.mean())
    if len(d) < 2:
        return round(mean, 3), None
    from scipy import stats  # here: the environments import this module for its starts

    half = float(stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / np.sqrt(len(d)))
    return round(mean, 3), [round(mean - half, 3), round(mean + half, 3)]


def summarise(results: list[dict]) -> dict:
    """Per start kind: each layout's share scored, median time to score (s) and mean
    rotations per trial, and omni3's paired time difference (s) where both scored."""
    out: dict = {"trials_per_layout": {}, "starts": {}}
    for kind in STARTS:
        per: dict[str, list[dict]] = {THREE: [], ONE: []}
        for r in sorted(results, key=lambda r: r["job"]["seed"]):
            if r["job"]["start"] == kind:
                per[r["job"]["preset"]] += r["trials"]
        if not per[THREE]:
            continue
        row: dict = {}
        for p, trials in per.items():
            times = [t["scored_s"] for t in trials if t["scored_s"] is not None]
            row[p] = {
                "trials": len(trials),
                "scored": len(times),
                "scored_share": round(len(times) / max(len(trials), 1), 3),
                "time_to_score_median_s": round(float(np.median(times)), 3) if times else None,
                "rotations_mean": round(float(np.mean([t["rotations"] for t in trials])), 3),
            }
        both = [
            (a["scored_s"], b["scored_s"])
            for a, b in zip(per[THREE], per[ONE], strict=True)
            if a["scored_s"] is not None and b["scored_s"] is not None
        ]
        mean, ci = _mean_ci(np.array([a - b for a, b in both], float))
        row["paired"] = {"starts": len(both), "omni3_minus_onehead_s": mean, "ci95": ci}
        out["starts"][kind] = row
        out["trials_per_layout"][kind] = len(per[THREE])
    return out


def plot(figures: dict, path: Path) -> None:
    """Median time to score per start kind and layout, and omni3's paired difference with
    its 95 % interval (the share scored in the tick labels)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = list(figures["starts"])
    rows = [figures["starts"][kind] for kind in kinds]
    x = np.arange(len(kinds))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8, 3.5))
    for k, (p, colour) in enumerate(((THREE, "#3b7dd8"), (ONE, "#d8963b"))):
        med = [r[p]["time_to_score_median_s"] or 0.0 for r in rows]
        a1.bar(x + (k - 0.5) * 0.38, med, 0.38, label=p, color=colour)
    a1.set_xticks(
        x,
        [
            f"{kind} starts\nscored {r[THREE]['scored']} and {r[ONE]['scored']}"
            f"\nof {r[ONE]['trials']}"
            for kind, r in zip(kinds, rows, strict=True)
        ],
    )
    a1.set_ylabel("median time to score (s)")
    a1.legend(loc="lower right")
    mean = [r["paired"]["omni3_minus_onehead_s"] or 0.0 for r in rows]
    ci = [r["paired"]["ci95"] or [m, m] for m, r in zip(mean, rows, strict=True)]
    err = np.array(
        [
            [m - lo for m, (lo, _) in zip(mean, ci, strict=True)],
            [hi - m for m, (_, hi) in zip(mean, ci, strict=True)],
        ]
    )
    a2.bar(x, mean, 0.5, yerr=err, capsize=6, color="#3b7dd8")
    a2.axhline(0, color="k", lw=0.8)
    a2.set_xticks(x, [f"{kind} starts" for kind in kinds])
    a2.set_ylabel("omni3 minus one-head (s), 95 % CI")
    fig.suptitle("Loose ball, empty goal: three kickers against one")
    save_figure(fig, path)


def run(
    out_dir: Path, quick: bool = False, workers: int | None = None, realism: str = "ideal"
) -> dict:
    seeds, trials = (2, 3) if quick else (8, 25)
    results = run_jobs(
        shooting_trials, jobs(seeds, trials, realism=realism), "drill: starts", workers
    )
    figures = summarise(results)
    write_result(out_dir, "drill", figures, realism)
    plot(figures, out_dir / "drill.png")
    return figures
