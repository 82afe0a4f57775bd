"""The strategy's tuning is data: the team preset loads today's values, a bad one is rejected
with its key, value and reason, and a changed parameter changes what the team does."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from omnisoccer.core.config import ConfigError
from omnisoccer.strategy import (
    AiCoreParams,
    BehaviourParams,
    BrainParams,
    RoleParams,
    TeamBrain,
    TeamParams,
    load_team,
    team_presets,
)
from tests.strategy.test_playstate_roles import _open_play_minute
from tests.strategy.worlds import FIELD, OMNI3, game, world


def test_default_preset_is_todays_tuning():
    assert team_presets() == ["default"]
    tp = load_team()
    assert tp == TeamParams()
    assert tp.brain == BrainParams(
        set_piece_distance_m=2.0, drop_ball_distance_m=1.0, taker_window_s=5.0, pass_pressure_m=1.0
    )
    assert tp.play_state == AiCoreParams(tau_s=0.6, margin=0.06, dwell_s=1.0, resolution=101)
    assert tp.roles == RoleParams(
        change_cost_m=2.0,
        queue_len=45,
        queue_share=0.8,
        min_hold_s=4.0,
        table_hold_s=3.0,
        attacker_weight=3.0,
    )
    b = tp.behaviours
    assert (b.shoot_range_m, b.opponent_radius_m, b.shot_reaction_s, b.shot_accel_mps2) == (
        7.0,
        0.25,
        0.1,
        3.0,
    )
    degrees = (b.align_max_rad, b.align_min_rad, b.clear_cone_rad, b.ready_turn_rad)
    assert degrees == tuple(math.radians(d) for d in (12.0, 4.0, 70.0, 60.0))  # to the bit
    assert b.ahead_cone_rad == math.radians(60.0)
    assert (b.press_distance_m, b.shot_spread_m_per_m, b.ahead_speed_mps) == (1.0, 0.04, 4.0)


def test_default_preset_lists_every_parameter():
    """The shipped file is the reference: every field of every record is written in it."""
    text = resources.files("omnisoccer.core.presets").joinpath("team-default.toml").read_text()
    data = tomllib.loads(text)
    assert set(data) == set(TeamParams.model_fields)
    for table, record in TeamParams.model_fields.items():
        assert set(data[table]) == {f.name for f in dataclasses.fields(record.annotation)}, table


def test_a_preset_may_change_only_what_differs(tmp_path):
    path = tmp_path / "team-quick.toml"
    path.write_text('base = "default"\n[roles]\nmin_hold_s = 1.0\nqueue_len = 15\n')
    tp = load_team(path)
    assert tp.roles == RoleParams(min_hold_s=1.0, queue_len=15)
    assert (tp.brain, tp.play_state, tp.behaviours) == (
        BrainParams(),
        AiCoreParams(),
        BehaviourParams(),
    )


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("[roles]\nmin_hold_s = -1.0\n", "roles.min_hold_s = -1.0: Input should be greater than"),
        ("[roles]\nqueue_share = 1.5\n", "roles.queue_share = 1.5: Input should be less than"),
        ("[behaviours]\nshoot_rang_m = 5.0\n", "behaviours.shoot_rang_m = 5.0: Unexpected keyword"),
        ("[brain]\ntaker_window_s = 'soon'\n", "brain.taker_window_s = 'soon': Input should be"),
        ("[tactics]\nx = 1\n", "tactics = {...}: Extra inputs are not permitted"),
        (
            "[behaviours]\nalign_min_rad = 0.5\n",
            "align_min_rad (0.5) exceeds align_max_rad (0.20943951023931956)",
        ),
    ],
    ids=["negative", "above-one", "unknown-key", "wrong-type", "unknown-table", "min-over-max"],
)
def test_bad_values_name_file_key_value_and_reason(tmp_path, toml, message):
    path = tmp_path / "team-bad.toml"
    path.write_text(toml)
    with pytest.raises(ConfigError) as err:
        load_team(path)
    assert str(path) in str(err.value) and message in str(err.value)


def test_unknown_preset_is_named():
    with pytest.raises(ConfigError, match=r"no team preset named 'fast'.*default"):
        load_team("fast")


def _role_changes(role_params: RoleParams | None) -> int:
    brain, _, _ = _open_play_minute(1, 30.0, role_params)
    return sum(len(brain.roles.change_times(r)) for r in range(1, 4))


def test_hysteresis_sets_how_often_roles_switch():
    """The same scripted half minute: a shorter queue and hold switch roles more often, a hold
    longer than the run never after the first roles."""
    today = _role_changes(None)
    assert today == _role_changes(load_team().roles)
    assert _role_changes(RoleParams(min_hold_s=0.5, queue_len=10)) > today > 0
    assert _role_changes(RoleParams(min_hold_s=60.0)) == 0


def test_shoot_range_sets_where_the_attacker_shoots():
    """The attacker with the ball 5 m from the goal shoots; with a 4 m range it dribbles."""
    mates = [[-5.5, 0.0, 0.0], [0.7, 0.0, 0.0], [-2.0, 2.0, 0.0], [-2.0, -2.0, 0.0]]
    opps = [[5.5, 0.0], [-4.0, 3.0], [-4.0, -3.0], [-1.0, 3.5]]
    w = world(0, 1.0, (1.0, 0.0), mates, opps)

    def behaviour(params: BehaviourParams | None) -> str:
        brain = TeamBrain(FIELD, {r: OMNI3 for r in range(4)}, 0, 1, behaviour_params=params)
        return {a.robot: a.behaviour for a in brain.decide(w, game(1.0))}[1]

    assert behaviour(None) == behaviour(load_team().behaviours) == "shoot"
    assert behaviour(BehaviourParams(shoot_range_m=4.0)) == "dribble"


def test_ball_radius_is_the_field_presets():
    from omnisoccer.strategy import Situation

    sit = Situation.build(FIELD, world(0, 0.0, (0.0, 0.0), [[0, 0, 0]], []), game(0.0), 0, 1)
    assert sit.ball_radius == FIELD.config.ball.diameter / 2 == 0.11
    assert np.isfinite(sit.ball_radius)


def test_a_match_plays_each_teams_preset(tmp_path: Path) -> None:
    """``MatchConfig.tactics`` reaches the station's AI and every robot of that team, and only
    them; a bad preset is refused before anything is built."""
    from omnisoccer.match.runner import Match, MatchConfig

    f = tmp_path / "team-cautious.toml"
    f.write_text('base = "default"\n[behaviours]\nshoot_range_m = 3.5\n[roles]\nmin_hold_s = 9.0\n')
    m = Match(MatchConfig(half_minutes=0.1, tactics=(str(f), "default")))
    home, away = m.stations
    assert home.brain.behaviour_params.shoot_range_m == 3.5
    assert home.brain.roles.params.min_hold_s == 9.0
    assert away.brain.behaviour_params.shoot_range_m == 7.0
    ranges = {a.team: set() for a in m.agents}
    for a in m.agents:
        ranges[a.team].add(a.runner.behaviour_params.shoot_range_m)
    assert ranges == {0: {3.5}, 1: {7.0}}
    f.write_text("[behaviours]\nshoot_range_m = -1.0\n")
    with pytest.raises(ConfigError, match="shoot_range_m"):
        Match(MatchConfig(half_minutes=0.1, tactics=(str(f), "default")))
