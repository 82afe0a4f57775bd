"""5 v 5 matches on msl2024 under today's rules: the set pieces are taken, no stall outlives
the referee's dropped-ball rule, and the match's options reach the referee."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from omnisoccer.cli import app
from omnisoccer.core.config import load_field
from omnisoccer.match import load_match
from omnisoccer.match.cli import _half_minutes
from omnisoccer.sim.referee import RefereeRules


def test_the_half_length_is_selectable():
    assert _half_minutes(None, "msl2024", 10.0) == 5.0  # --minutes, two halves
    assert _half_minutes("15", "msl2024", 10.0) == 15.0
    assert _half_minutes("preset", "msl2024", 10.0) == 15.0  # today's halves
    assert _half_minutes("preset", "persia2003", 10.0) == 10.0
    for bad in ("soon", "0", "-3", "nan"):
        with pytest.raises(ValueError, match="positive number"):
            _half_minutes(bad, "msl2024", 10.0)
    out = CliRunner().invoke(app, ["match", "--field", "msl2024", "--half-minutes", "soon"])
    assert out.exit_code == 2 and "--half-minutes" in out.output


def test_a_match_takes_its_rules_from_the_field_preset():
    m = load_match("msl2024", seed=0, half_minutes=15.0)
    assert m.referee.rules == RefereeRules.from_field(load_field("msl2024"), 900.0)
    assert m.referee.rules.today and len(m.agents) == 10


@pytest.fixture(scope="module")
def half_minute():
    """20 s of a 5 v 5 msl2024 match under the default (realistic) world (about 20 s of CPU)."""
    m = load_match("msl2024", seed=1, half_minutes=5.0, realism="realistic")
    return m, m.run(20.0)


def test_a_short_match_takes_its_set_pieces_and_never_stalls_past_the_rule(half_minute):
    m, out = half_minute
    rules, stall = out["rules"], m.referee.rules.stall_s
    dt = m.sim.control_dt
    assert rules["longest_stuck_s"] <= stall + 2 * dt
    assert rules["longest_still_s"] <= stall + 2 * dt
    assert rules["set_pieces"]["KICKOFF"]["taken"] >= 1
    assert rules["slowest_take_s"] <= m.referee.rules.set_piece_seconds
    json.dumps(out)  # the summary stays JSON
    assert np.isfinite(out["localization_median_m"])


@pytest.mark.slow
def test_ten_minute_five_a_side_matches_over_three_seeds():
    """The issue's figure: 10-minute 5 v 5 msl2024 matches (default realism), seeds 0-2."""
    from omnisoccer.experiments.runner import run_jobs

    results = run_jobs(_ten_minutes, [0, 1, 2], "three ten-minute msl2024 matches")
    for out in results:
        print(out["seed"], out["score"], out["rules"], out["localization_median_m"])
    stall = RefereeRules.from_field(load_field("msl2024")).stall_s
    for out in results:
        assert out["minutes"] == pytest.approx(10.0, abs=0.05)
        assert out["rules"]["longest_stuck_s"] <= stall + 0.01
        assert out["localization_median_m"] <= 0.15
    # each team scores over the three (docs/measurements.md, "Today's league": with the
    # keepers saving about half the kicks on target, a shut-out in one match is chance)
    scores = [out["score"] for out in results]
    assert all(sum(s[side] for s in scores) >= 1 for side in ("home", "away")), scores


def _ten_minutes(seed: int) -> dict:
    return load_match("msl2024", seed=seed, half_minutes=5.0, realism="realistic").run()


#: A throw-in and a corner for each team (FCS spots as the referee places them: 0.1 m inside
#: the touch line, a corner ball 0.1 m inside both lines).
_LINE_PIECES = (
    ("THROWIN", 0, (3.0, 6.9)),
    ("CORNER", 0, (10.9, 6.9)),
    ("THROWIN", 1, (-3.0, -6.9)),
    ("CORNER", 1, (-10.9, -6.9)),
)


def _put_near(m, team: int, spot) -> None:
    """Put ``team``'s field players 2.5 m and 4 m from ``spot`` towards the field's centre,
    where its players are when its ball has just gone out; the goalkeepers stay."""
    poses = m.sim.truth().robot_poses.copy()
    spot = np.asarray(spot, float)
    inward = -spot / np.hypot(*spot)
    field = [i for i in np.flatnonzero(m.sim.team_of == team) if abs(poses[i, 0]) < 10.0]
    for k, i in enumerate(field):
        poses[i, :2] = spot + inward * (2.5 + 1.5 * k)
    m.sim.reset_robots(poses, only_moved=True)


def test_throw_ins_and_corners_are_taken_within_the_set_piece_time():
    """The taker comes from inside the field, walks round the ball on the line and plays it
    within today's 7 s (3 v 3, ideal world; about 15 s of CPU)."""
    m = load_match("msl2024", seed=1, half_minutes=5.0, realism="ideal", robots_per_team=3)
    m.run(3.0)
    ref = m.referee
    for piece, team, spot in _LINE_PIECES:
        n = len(ref.stats.taken)
        _put_near(m, team, spot)
        ref.award(piece, team, np.array(spot))
        for _ in range(round(12.0 / m.sim.control_dt)):
            m.step()
            if len(ref.stats.taken) > n:
                break
        assert ref.stats.taken[n:] and ref.stats.taken[n][:2] == (piece, team)
        took = ref.stats.taken[n][2]
        print(piece, team, spot, round(took, 2))
        assert took <= ref.rules.set_piece_seconds, (piece, team, took)
    assert ref.stats.summary()["slowest_take_s"] <= ref.rules.set_piece_seconds
