"""Benchmark of the team-play algorithms: ground-station fusion, the team brain
(AI Core + Role Engine + behaviour choice) and the robot-side runners (behaviour + potential
field), on a moving synthetic 4 v 4 scene.

Run: ``.venv/bin/python benchmarks/teamplay.py [--quick]``; the last line is one JSON object
(times in ms, medians and p99 over the timed cycles, single thread). ``ai_cycle_8_ms`` is one
full AI cycle for 8 robots: both teams' ``TeamBrain.decide`` plus both ``TeamRunner.step``
(target < 1 ms); ``ai_cycle_8_per_robot_ms`` the same with one ``BehaviourRunner.step`` per robot
(the distributed agents' way). ``ai_cycle_8_cpu_ms`` is the full cycle in process CPU time,
less sensitive to the other processes sharing the machine than the wall-clock figures.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.net.messages import (
    GameState,
    Observation,
    Opponents,
    Teammates,
    WorldModel,
    ball_rows,
    obstacle_rows,
)
from omnisoccer.strategy import BehaviourRunner, TeamBrain, TeamRunner
from omnisoccer.worldmodel import FusionParams, StationFusion, cambada_sigma


def _stats(samples_s: list[float]) -> tuple[float, float]:
    a = np.asarray(samples_s) * 1e3
    return float(np.median(a)), float(np.percentile(a, 99))


class _Scene:
    """Ball bouncing at ~2 m/s, 8 robots wandering at ~1 m/s (FCS, 30 Hz)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.ball, self.bv = np.zeros(2), np.array([1.8, 0.9])
        self.pos = np.column_stack([rng.uniform(-5, 5, 8), rng.uniform(-3.5, 3.5, 8)])
        self.vel = rng.normal(0, 0.7, (8, 2))
        self.t = 0.0

    def step(self, dt: float = 1 / 30) -> None:
        self.t += dt
        self.ball += self.bv * dt
        for k, h in ((0, 5.5), (1, 3.5)):
            if abs(self.ball[k]) > h:
                self.bv[k] = -self.bv[k]
        self.vel = np.clip(self.vel + self.rng.normal(0, 0.1, self.vel.shape), -1, 1)
        self.pos += self.vel * dt
        for k, h in ((0, 5.5), (1, 3.5)):
            out = np.abs(self.pos[:, k]) > h
            self.vel[out, k] *= -1

    def observations(self, team: int) -> list[Observation]:
        ids = range(4) if team == 0 else range(4, 8)
        out = []
        for r in ids:
            p = self.pos[r]
            d = float(np.hypot(*(self.ball - p)))
            s = float(cambada_sigma(d))
            balls = ball_rows(self.ball + self.rng.normal(0, s, 2), d, s, 0.9)
            near = [j for j in range(8) if j != r and np.hypot(*(self.pos[j] - p)) < 5.0]
            obst = obstacle_rows(
                self.pos[near] + self.rng.normal(0, 0.1, (len(near), 2)),
                np.hypot(*(self.pos[near] - p).T),
                0.1,
            )
            out.append(
                Observation(r, team, self.t, np.array([*p, 0.0]), balls=balls, obstacles=obst)
            )
        return out

    def world(self, team: int) -> WorldModel:
        mine = list(range(4) if team == 0 else range(4, 8))
        other = list(range(4, 8) if team == 0 else range(4))
        zeros = np.zeros((4, 1))
        return WorldModel(
            team=team,
            t=self.t,
            ball_pos_fcs=self.ball,
            ball_vel_fcs=self.bv,
            ball_confidence=1.0,
            ball_sigma=0.05,
            teammates=Teammates(
                robot=mine,
                pose_fcs=np.hstack([self.pos[mine], zeros]),
                vel_fcs=np.hstack([self.vel[mine], zeros]),
                confidence=np.ones(4),
                ball_engaged=[-1] * 4,
                role=[""] * 4,
            ),
            opponents=Opponents(
                track=other,
                pos_fcs=self.pos[other],
                vel_fcs=self.vel[other],
                sigma=np.full(4, 0.1),
                confidence=np.ones(4),
            ),
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    n = 300 if ap.parse_args().quick else 3000
    field = FieldGeometry(load_field("persia2003"))
    omni = load_robot("omni3")
    rng = np.random.default_rng(1)
    scene = _Scene(rng)
    fusion = StationFusion(0, FusionParams.for_field(6.0, 4.0, 4))
    brains = [
        TeamBrain(field, {r: omni for r in range(4)}, 0, 1),
        TeamBrain(field, {r: omni for r in range(4, 8)}, 1, -1),
    ]
    singles = [
        [BehaviourRunner(field, omni, r, 0, 1) for r in range(4)],
        [BehaviourRunner(field, omni, r, 1, -1) for r in range(4, 8)],
    ]
    teams = [TeamRunner(singles[0]), TeamRunner(singles[1])]
    game = GameState(t=0.0, command="START")
    t_fusion, t_decide, t_team, t_robot, t_cycle, t_cycle_pr = [], [], [], [], [], []
    t_cpu: list[float] = []
    for k in range(n + 30):
        scene.step()
        obs = scene.observations(0)
        t0 = time.perf_counter()
        for o in obs:
            fusion.add(o)
        fusion.step(scene.t)
        t1 = time.perf_counter()
        worlds = [scene.world(0), scene.world(1)]
        poses = {r: np.array([*scene.pos[r], 0.0]) for r in range(8)}
        c2 = time.process_time()
        t2 = time.perf_counter()
        asg = [b.decide(w, game) for b, w in zip(brains, worlds, strict=True)]
        t3 = time.perf_counter()
        for tr, a, w in zip(teams, asg, worlds, strict=True):
            tr.step(a, poses, w, game)
        t4 = time.perf_counter()
        c4 = time.process_time()
        for run, a, w in zip(singles, asg, worlds, strict=True):
            for rr, ai in zip(run, a, strict=True):
                rr.step(ai, poses[ai.robot], w, game)
        t5 = time.perf_counter()
        if k >= 30:  # warm-up: numba load, filters settle
            t_fusion.append(t1 - t0)
            t_decide.append((t3 - t2) / 2)
            t_team.append((t4 - t3) / 2)
            t_robot.append((t5 - t4) / 8)
            t_cycle.append(t4 - t2)
            t_cycle_pr.append((t3 - t2) + (t5 - t4))
            t_cpu.append(c4 - c2)
    out = {"cycles": n}
    for name, s in (
        ("fusion_step_4_robots_ms", t_fusion),
        ("team_brain_decide_ms", t_decide),
        ("team_runner_step_4_ms", t_team),
        ("behaviour_runner_step_ms", t_robot),
        ("ai_cycle_8_ms", t_cycle),
        ("ai_cycle_8_per_robot_ms", t_cycle_pr),
        ("ai_cycle_8_cpu_ms", t_cpu),
    ):
        med, p99 = _stats(s)
        out[f"{name}_median"] = round(med, 4)
        out[f"{name}_p99"] = round(p99, 4)
    out["ai_cycle_8_under_1ms"] = out["ai_cycle_8_ms_median"] < 1.0
    print(json.dumps(out))


if __name__ == "__main__":
    main()
