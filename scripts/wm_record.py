"""Record what the ground stations are given in a match, to replay the fusion offline.

Plays one match exactly as ``omnisoccer experiment worldmodel`` does (``load_match``) and keeps,
per station cycle and team: the observations that arrived since the last cycle, the true ball,
and each of that team's robots' own ball (``LocalWorldModel.own_ball``, the match's "best
single") at that cycle; per control tick the true ball and robot poses and twists. The match
itself is not changed (the recorder only wraps ``GroundStation.on_observation`` and reads after
each station cycle), so its summary equals an unrecorded run with the same seed.

The file format is ``wm_recording.py``'s (msgpack, the observations as team-codec bodies).

Usage: ``.venv/bin/python scripts/wm_record.py --seed 200 --minutes 2 --out /tmp/wm200.wmrec``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from wm_recording import save  # scripts/ is on sys.path when run as a script

from omnisoccer.match.runner import SAW_ALL_WINDOW_S, Match, load_match


class RecordingMatch:
    """Wraps a :class:`Match`: records station inputs, truth and single robots' balls."""

    def __init__(self, match: Match) -> None:
        self.m = match
        self.inbox: list[list] = [[], []]  # per team: observations since its last cycle
        self.cycles: list[dict] = []
        self.ticks: list[tuple] = []
        for team, st in enumerate(match.stations):
            st.on_observation = self._wrap(team, st.on_observation)
        orig = match._station_cycle

        def cycle(t, game, truth):
            inbox = [list(b) for b in self.inbox]
            self.inbox = [[], []]
            orig(t, game, truth)
            self._after_cycle(t, truth, inbox)

        match._station_cycle = cycle
        match.listeners.append(self._on_tick)

    def _wrap(self, team, fn):
        def on_observation(obs):
            self.inbox[team].append(obs)
            fn(obs)

        return on_observation

    def _after_cycle(self, t, truth, inbox) -> None:
        m = self.m
        for team, st in enumerate(m.stations):
            w = st.world
            own = {}
            for i, agent in enumerate(m.agents):
                if agent.team == team:
                    b = agent.local.own_ball(t)
                    own[i] = None if b is None else tuple(float(v) for v in b[:2])
            watching = (m.sim.team_of == team) & (t - m._saw_all_at <= SAW_ALL_WINDOW_S)
            self.cycles.append(
                {
                    "t": t,
                    "team": team,
                    "obs": inbox[team],
                    "ball": truth.ball_pos[:2].copy(),
                    "own": own,
                    "fused": w.ball_pos_fcs.copy(),
                    "fused_conf": float(w.ball_confidence),
                    "n_opp_conf": int((w.opponents.confidence > 0.3).sum()),
                    "several_see_all": bool(watching.sum() >= 2),
                    "true_opp": truth.robot_poses[m.sim.team_of != team, :2].copy(),
                }
            )

    def _on_tick(self, m: Match) -> None:
        tr = m.sim.truth()
        self.ticks.append(
            (
                tr.t,
                tr.ball_pos[:2].copy(),
                tr.ball_vel[:2].copy(),
                tr.robot_poses.copy(),
                tr.robot_twists_fcs.copy(),
            )
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=200)
    ap.add_argument("--minutes", type=float, default=2.0)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    match = load_match(
        "persia2003", "omni3", "omni3-onehead", seed=a.seed, half_minutes=a.minutes / 2
    )
    rec = RecordingMatch(match)
    summary = match.run()
    t = np.array([k[0] for k in rec.ticks])
    data = {
        "seed": a.seed,
        "minutes": a.minutes,
        "team_of": match.sim.team_of.copy(),
        "cycles": rec.cycles,
        "tick_t": t,
        "tick_ball": np.array([k[1] for k in rec.ticks]),
        "tick_ball_vel": np.array([k[2] for k in rec.ticks]),
        "tick_poses": np.array([k[3] for k in rec.ticks]),
        "tick_twists": np.array([k[4] for k in rec.ticks]),
        "summary": summary,
    }
    save(a.out, data)
    b = summary["ball_error_m"]
    print(json.dumps({"seed": a.seed, "ball_error_m": b, "rtf": summary["rtf"]}))
    print(f"recorded {len(rec.cycles)} station cycles, {len(t)} ticks -> {a.out}")


if __name__ == "__main__":
    main()
