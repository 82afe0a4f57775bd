"""The automatic referee makes the calls a human referee would."""

import numpy as np
import pytest

from omnisoccer.net.messages import GameState
from omnisoccer.sim import Simulator
from omnisoccer.sim.referee import Referee, RefereeRules, _farther


def _match(rules=None):
    sim = Simulator.from_presets(teams=(("omni3", 2), ("omni3", 2)))
    sim.reset(poses=np.array([[-5.4, 0, 0], [-2, 2, 0], [5.4, 0, np.pi], [2, -2, np.pi]]))
    ref = Referee(sim, rules or RefereeRules(half_seconds=120.0))
    ref.start()
    _run(ref, ref.rules.kickoff_prepare_s + 0.1)
    assert ref.running
    return sim, ref


def _run(ref, seconds):
    for _ in range(round(seconds / ref.sim.control_dt)):
        ref.sim.step_control()
        ref.step()


def _roll(sim, xy, v, toucher=None):
    sim.place_ball(xy, v)
    r = sim.ball_radius
    sim.data.qvel[sim._ball_d + 3 : sim._ball_d + 5] = [-v[1] / r, v[0] / r]
    if toucher is not None:
        sim.last_touch = toucher


def _names(ref, since=0):
    return [(c.command, c.team) for c in ref.calls[since:]]


def test_kickoff_sequence_at_start():
    _, ref = _match()
    assert _names(ref) == [("FIRST_HALF", -1), ("STOP", -1), ("KICKOFF", 0), ("START", -1)]


def test_goal_is_scored_and_the_other_team_kicks_off():
    sim, ref = _match()
    n = len(ref.calls)
    sim.teleport(2, (4.0, -2.0, np.pi))  # the keeper is elsewhere
    _roll(sim, (5.0, 0.2), (4.0, 0.0), toucher=0)
    _run(ref, 1.0)
    assert ("GOAL", 0) in _names(ref, n) and ("KICKOFF", 1) in _names(ref, n)
    assert ref.game_state().score_home == 1 and ref.game_state().score_away == 0
    np.testing.assert_allclose(sim.truth().ball_pos[:2], [0, 0], atol=0.01)


@pytest.mark.parametrize(
    "start,vel,toucher,call",
    [
        ((1.0, 3.5), (0.0, 3.0), 0, ("THROWIN", 1)),  # home touched it last over the touch line
        ((1.0, -3.5), (0.0, -3.0), 2, ("THROWIN", 0)),
        ((5.0, 2.5), (4.0, 0.0), 2, ("CORNER", 0)),  # away defender put it over its own line
        ((5.0, 2.5), (4.0, 0.0), 0, ("GOALKICK", 1)),  # home attacker missed wide
    ],
    ids=["throwin_away", "throwin_home", "corner", "goalkick"],
)
def test_ball_out_calls(start, vel, toucher, call):
    sim, ref = _match()
    n = len(ref.calls)
    sim.teleport(1, (-2, 0, 0))  # keep robots out of the ball's way
    sim.teleport(3, (2, 0, np.pi))
    _roll(sim, start, vel, toucher)
    _run(ref, 1.5)
    assert call in _names(ref, n)
    spot = ref.game_state().ball_pos_fcs
    assert ref.field.in_field(spot)


def test_stalled_ball_is_dropped():
    sim, ref = _match(RefereeRules(half_seconds=120.0, stall_s=4.0))
    n = len(ref.calls)
    sim.place_ball((1.0, 1.0))
    _run(ref, 3.5)
    assert ("DROP_BALL", -1) not in _names(ref, n)
    _run(ref, 1.0)
    assert ("DROP_BALL", -1) in _names(ref, n)


def test_set_piece_not_taken_in_time_becomes_a_dropped_ball():
    _, ref = _match()
    n = len(ref.calls)
    _run(ref, 6.5)  # nobody plays the kick-off ball
    assert ("DROP_BALL", -1) not in _names(ref, n)
    _run(ref, 1.0)
    assert ("DROP_BALL", -1) in _names(ref, n)


def test_opponents_too_close_are_moved_before_start():
    sim, ref = _match()
    sim.teleport(1, (-2, 0, 0))
    _roll(sim, (1.0, 3.5), (0.0, 3.0), toucher=0)  # throw-in for away at (1, 3.9)
    _run(ref, 0.3)
    sim.teleport(0, (1.3, 3.5, 0))  # a home robot camps next to the spot
    _run(ref, ref.rules.prepare_s)
    assert ref.running
    d = np.hypot(*(sim.truth().robot_poses[0, :2] - ref.game_state().ball_pos_fcs))
    assert d >= ref.rules.set_piece_distance


def test_halves_and_the_end():
    sim, ref = _match(RefereeRules(half_seconds=10.0, stall_s=100.0, set_piece_seconds=100.0))
    _run(ref, 10.0 - sim.t - 0.5)
    assert ref.phase == "first_half"
    _run(ref, 1.0)
    assert ref.phase == "second_half" and ("KICKOFF", 1) in _names(ref)
    _run(ref, 10.0)
    assert ref.ended and _names(ref)[-1] == ("END_GAME", -1)


def test_farther_is_the_hypot_test():
    """The referee's scalar test answers as ``np.hypot(dx, dy) > r`` does, on both sides of
    the threshold, near it and exactly at it."""
    rng = np.random.default_rng(0)
    r = 0.1
    legs = [(0.0, 0.0), (0.1, 0.0), (0.0, -0.1), (0.06, 0.08), (0.3, 0.0), (-0.05, 0.05)]
    legs += [tuple(v) for v in rng.uniform(-0.15, 0.15, (2000, 2))]
    angle = rng.uniform(0.0, 2 * np.pi, 500)
    near = r * (1.0 + rng.uniform(-1e-15, 1e-15, 500))  # within an ulp or so of r
    legs += list(zip((near * np.cos(angle)).tolist(), (near * np.sin(angle)).tolist(), strict=True))
    got = [_farther(dx, dy, r) for dx, dy in legs]
    assert got == [bool(np.hypot(dx, dy) > r) for dx, dy in legs]
    assert 0 < sum(got) < len(got)


def _fresh_state(ref):
    """The game state as built from the referee's fields, every time."""
    t = ref.sim.t
    return GameState(
        t=t,
        command=ref.command,
        target_team=ref.target_team,
        phase=ref.phase,
        score_home=ref.stats.goals[0],
        score_away=ref.stats.goals[1],
        time_remaining=max(0.0, ref.rules.half_seconds - (t - ref.half_start)),
        command_t=ref.command_t,
        ball_pos_fcs=ref._spot,
    )


def _same_state(a, b):
    return all(
        np.array_equal(getattr(a, f), getattr(b, f)) if f == "ball_pos_fcs" else
        getattr(a, f) == getattr(b, f)
        for f in ("t", "command", "target_team", "phase", "score_home", "score_away",
                  "time_remaining", "command_t", "ball_pos_fcs")
    )  # fmt: skip


def test_game_state_with_only_the_clock_moved_is_the_one_built_anew():
    sim, ref = _match()
    first = ref.game_state()
    _run(ref, 0.5)
    later = ref.game_state()
    assert later.t == pytest.approx(first.t + 0.5) and later.time_remaining < first.time_remaining
    assert _same_state(later, _fresh_state(ref))
    _roll(sim, (sim.field.half_length - 0.3, 0.0), (3.0, 0.0))  # a goal for the home team
    _run(ref, 0.5)
    scored = ref.game_state()
    assert (scored.score_home, scored.command) == (1, "KICKOFF")
    assert _same_state(scored, _fresh_state(ref))
    ref.award("FREEKICK", 1, spot=(1.0, -2.0))
    moved = ref.game_state()
    assert moved.ball_pos_fcs.tolist() == [1.0, -2.0] and _same_state(moved, _fresh_state(ref))
