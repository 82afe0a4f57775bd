"""The offline replay of recorded station inputs (``scripts/wm_record.py``, ``wm_replay.py``)
reproduces the match's fused balls exactly, so parameters tuned on a replay are tuned on the
match."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np

from omnisoccer.match.runner import load_match

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def _script(name: str):
    if str(SCRIPTS) not in sys.path:  # wm_analyse imports wm_replay as a sibling
        sys.path.insert(0, str(SCRIPTS))
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_replay_reproduces_the_recorded_fused_ball_and_its_score():
    rec_mod, rep = _script("wm_record"), _script("wm_replay")
    match = load_match(seed=5, half_minutes=1.0)
    rec = rec_mod.RecordingMatch(match)
    match.run(8.0)
    data = {"cycles": rec.cycles, "seed": 5}
    out = rep.replay(data)
    for team in (0, 1):
        recorded = np.array([c["fused"] for c in rec.cycles if c["team"] == team])
        replayed = np.array([f[1] for f in out[team]])
        assert len(recorded) == len(replayed) == 8 * 30 + 1
        assert np.array_equal(recorded, replayed)
    res = rep.score(data, out)
    summary = match.summary()["ball_error_m"]["per_team"]
    for team in (0, 1):
        # the match rounds its medians (m) to 0.1 mm: at most half a step apart (and a
        # float's rounding of that half step)
        assert abs(res[team]["fused"] - summary[team]["fused"]) <= 5e-5 + 1e-12
        assert abs(res[team]["best_single"] - summary[team]["best_single"]) <= 5e-5 + 1e-12
    # a different filter gives a different replay: the parameters reach the fusion
    other = rep.replay(
        data, lambda team: rep.StationFusion(team, rep.default_params(ball_vel_significance=0.0))
    )
    assert not np.array_equal(np.array([f[1] for f in other[0]]), np.array([f[1] for f in out[0]]))
