"""Replay recorded station inputs (``scripts/wm_record.py``) through the fusion, offline.

Scores the replayed fused ball as ``match.stats`` does: per team, on every station cycle where
the replayed model's ball confidence exceeds 0.3, the fused ball against the true one and, on
the same cycles, each robot's recorded own ball (None where it had none). ``ratio`` is the
station's median over the best robot's median, each over its own cycles (the match's
``per_team``); ``paired`` takes the fused median only over the cycles of that best robot.

Usage: ``.venv/bin/python scripts/wm_replay.py /tmp/wm200.wmrec [more.wmrec] [--set k=v ..]``
(``--set`` overrides ``FusionParams`` fields, e.g. ``--set pose_time_sigma_s=0.0005``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from wm_recording import load  # scripts/ is on sys.path when run as a script

from omnisoccer.worldmodel.fusion import FusionParams, StationFusion


def default_params(**kw) -> FusionParams:
    """The station's parameters for persia2003 (``GroundStation``), with overrides."""
    from omnisoccer.core.config import load_field

    fc = load_field("persia2003")
    base = FusionParams.for_field(fc.length / 2, fc.width / 2, fc.robots_per_team)
    return dataclasses.replace(base, **kw)


def replay(
    data: dict, make: Callable[[int], StationFusion] | None = None
) -> dict[int, list[tuple[float, np.ndarray, float, int]]]:
    """Per team: ``(t, fused ball (2,), confidence, opponents with confidence > 0.3)`` per
    recorded station cycle."""
    make = make or (lambda team: StationFusion(team, default_params()))
    fusions = {0: make(0), 1: make(1)}
    out: dict[int, list] = {0: [], 1: []}
    for c in data["cycles"]:
        f = fusions[c["team"]]
        for o in c["obs"]:
            f.add(o)
        w = f.step(c["t"])
        n_opp = int((w.opponents.confidence > 0.3).sum())
        out[c["team"]].append((c["t"], w.ball_pos_fcs.copy(), float(w.ball_confidence), n_opp))
    return out


def score(data: dict, fused: dict[int, list]) -> list[dict]:
    """Per team: fused and best-single medians (m), ratio, paired ratio, opponents right."""
    res = []
    for team in (0, 1):
        cyc = [c for c in data["cycles"] if c["team"] == team]
        fe, single = [], {}
        paired_f: dict[int, list[float]] = {}
        right, right_seen = [], []
        for c, (_, fb, conf, n_opp) in zip(cyc, fused[team], strict=True):
            right.append(n_opp == len(c["true_opp"]))
            if c["several_see_all"]:
                right_seen.append(n_opp == len(c["true_opp"]))
            if conf <= 0.3:
                continue
            bx, by = c["ball"]
            e = math.hypot(fb[0] - bx, fb[1] - by)
            fe.append(e)
            for i, own in c["own"].items():
                if own is not None:
                    single.setdefault(i, []).append(math.hypot(own[0] - bx, own[1] - by))
                    paired_f.setdefault(i, []).append(e)
        meds = {i: float(np.median(v)) for i, v in single.items() if len(v) >= 10}
        best = min(meds, key=meds.get)
        fm = float(np.median(fe))
        res.append(
            {
                "team": team,
                "fused": round(fm, 5),
                "best_single": round(meds[best], 5),
                "ratio": round(fm / meds[best], 3),
                "paired": round(float(np.median(paired_f[best])) / meds[best], 3),
                "opp_right_seen": round(float(np.mean(right_seen)), 3) if right_seen else None,
            }
        )
    return res


def _recorded(data: dict) -> list:
    """The match's own per-team figures for this recording (``ball_error_m.per_team``)."""
    return [p["ratio"] for p in data["summary"]["ball_error_m"]["per_team"]]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("paths", nargs="+", type=Path)
    ap.add_argument("--set", nargs="*", default=[], help="FusionParams field=value")
    a = ap.parse_args()
    kw = {k: float(v) for k, v in (s.split("=") for s in a.set)}
    ratios = []
    for p in a.paths:
        data = load(p)
        res = score(data, replay(data, lambda team: StationFusion(team, default_params(**kw))))
        ratios += [r["ratio"] for r in res]
        print(json.dumps({"seed": data["seed"], "per_team": res, "recorded": _recorded(data)}))
    print(json.dumps({"ratio_per_team": ratios, "median": round(float(np.median(ratios)), 3)}))


if __name__ == "__main__":
    main()
