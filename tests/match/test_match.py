"""Whole matches in one process: they run, they are deterministic, and the team sees better
than any one robot."""

import numpy as np
import pytest

from omnisoccer.experiments import heads
from omnisoccer.experiments.runner import MatchJob, play, run_jobs
from omnisoccer.match import load_match
from omnisoccer.match.runner import _distances, sees_each


def _strip(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in ("rtf", "share")}


def test_same_seed_same_match_other_seed_differs():
    a = load_match(seed=3, half_minutes=1.0).run(6.0)
    b = load_match(seed=3, half_minutes=1.0).run(6.0)
    c = load_match(seed=4, half_minutes=1.0).run(6.0)
    assert _strip(a) == _strip(b)
    assert _strip(a) != _strip(c)


@pytest.fixture(scope="module")
def half_minute():
    m = load_match(seed=1, half_minutes=2.0)
    return m, m.run(30.0)


def test_a_match_is_played_with_referee_calls(half_minute):
    m, out = half_minute
    assert out["calls"]["KICKOFF"] >= 1 and out["calls"]["START"] >= 1
    assert out["minutes"] == pytest.approx(0.5, abs=0.01)
    # someone played the ball: a kick, or at least a robot at it (a kick within the first
    # 30 s of this seed is chance: one, or none, depending on the last bit of a sighting)
    assert sum(out["kicks"].values()) >= 1 or sum(out["possession"].values()) > 0.99
    assert m.stations[0].observations > 8 * 0.5 * 30 * 30 * 0.8  # ~30 Hz from every robot


def test_localization_and_fusion_in_play(half_minute):
    _, out = half_minute
    assert out["localization_rmse_m"] < 0.25
    be = out["ball_error_m"]
    assert be["fused"] is not None and be["best_single"] is not None
    # The fast detection model is calibrated on the synthetic pipeline, whose errors are far
    # under real cameras': here fusion beats the typical robot and matches the best one; the
    # fused error of 0.8x the best robot's is shown on CAMBADA-noise observations in
    # tests/worldmodel.
    singles = [v for v in out["ball_error_single_m"] if v is not None]
    assert be["fused"] < 0.05 and be["fused"] < 1.5 * be["best_single"]
    assert be["fused"] < np.median(singles)
    assert out["opponents_right_fraction"] > 0.6
    # Issue 5: right in >= 95 % of the cycles in which several robots see all the opponents.
    assert out["opponents_right_fraction_when_seen"] >= 0.95


@pytest.mark.slow
def test_twenty_ten_minute_matches_three_heads_against_one_head():
    """Issue 5 over 20 seeds of 10-minute 4 v 4 matches (``experiments.heads``: omni3 against
    omni3-onehead, sides swapped on every other seed; a process pool, about 20 x 10 min /
    speed / cores). ``omnisoccer experiment heads`` plays the same matches and keeps each."""
    results = run_jobs(play, heads.jobs(20, 10.0), "20 ten-minute matches")
    assert len(results) == 20
    for r in results:
        assert r["minutes"] == pytest.approx(10.0, abs=0.05)
        assert np.isfinite(r["localization_rmse_m"])
    figures = heads.summarise(results)
    print({k: v for k, v in figures.items() if k != "per_match"})
    assert figures["both_scored"]
    # What 20 matches support: the kicker layout does not decide matches by two goals either
    # way (the committed run: +0.35, 95 % CI -0.98 .. 1.68); whether three kickers win at
    # all needs hundreds of matches (``matches_for_80pct_power``), not twenty.
    lo, hi = figures["goal_difference_ci95"]
    assert lo > -2.0 and hi < 2.0 and lo < figures["goal_difference_mean"] < hi
    assert figures["matches_for_80pct_power"] is None or figures["matches_for_80pct_power"] > 20
    rpm = figures["rotations_per_minute"]
    assert rpm["omni3"] < 0.5 * rpm["omni3-onehead"]  # the paper's ~60 % fewer rotations


def test_the_station_is_also_scored_on_its_best_robots_own_cycles():
    """``ratio_paired`` compares the fused ball with the best robot's over only the cycles that
    robot had a ball (both estimators on the same cycles); ``ratio`` keeps every cycle the
    station held the ball, hard ones included."""
    from omnisoccer.match.stats import MatchStats

    s = MatchStats(4, np.array([0, 0, 1, 1]), ["omni3"] * 4)
    for k in range(40):  # cycles on which robot 0 also has a ball: the station is 1 cm off
        s.ball_fused_err[0].append(0.01)
        s.ball_single_err[0].append(0.02)  # robot 0: 2 cm
        s.ball_fused_paired_err[0].append(0.01)
        if k % 2:
            s.ball_single_err[1].append(0.05)  # robot 1: 5 cm, on half of them
            s.ball_fused_paired_err[1].append(0.01)
    s.ball_fused_err[0] += [0.06] * 60  # harder cycles no robot had the ball on
    team = s.summary((0, 0))["ball_error_m"]["per_team"][0]
    assert team["best_single"] == 0.02
    assert team["fused"] == 0.06 and team["ratio"] == 3.0
    assert team["fused_paired"] == 0.01 and team["ratio_paired"] == 0.5


def test_two_robots_in_contact_seen_as_one_blob_are_not_both_seen():
    """Issue 5's "several robots see all opponents" needs each opponent as a sighting of its
    own: a blob between two robots in contact is within 0.5 m of both, yet counts one."""
    truth = np.array([[1.0, 0.0], [1.5, 0.0], [-3.0, 2.0]])  # the first two in contact
    blob = np.array([[1.25, 0.02], [-3.05, 2.0]])
    assert _distances(blob, truth).min(axis=0).max() < 0.5  # what the nearest test accepted
    assert not sees_each(_distances(blob, truth), 0.5)
    both = np.array([[1.02, 0.0], [1.46, 0.03], [-3.05, 2.0], [4.0, 4.0]])  # + a false one
    assert sees_each(_distances(both, truth), 0.5)
    assert not sees_each(_distances(both[:, :] + [0.6, 0.0], truth), 0.5)


def test_sees_each_finds_a_match_the_least_total_distance_would_miss():
    # sighting 0 - object 0 is closest, but then sighting 1 is 0.6 m from object 1; the other
    # pairing keeps both within 0.5 m
    d = np.array([[0.0, 0.45], [0.45, 0.6]])
    assert sees_each(d, 0.5)
    assert not sees_each(np.array([[0.0, 0.45], [0.55, 0.6]]), 0.5)


def test_the_batched_control_tick_gives_every_agent_its_own_command():
    """Match.control (one controller kernel call per preset) against each agent's own
    control(), on two matches played alike: the same voltages and kicks, to the bit."""
    a, b = (load_match(seed=2, half_minutes=1.0) for _ in range(2))
    for m in (a, b):
        m.start()
        m.run(1.0)
    for _ in range(20):
        batched = a.control.commands()
        alone = [agent.control() for agent in b.agents]
        for x, y in zip(batched, alone, strict=True):
            np.testing.assert_array_equal(x.voltages, y.voltages)
            assert (x.kick, x.kick_speed) == (y.kick, y.kick_speed)
        for m, cmds in ((a, batched), (b, alone)):
            for i, cmd in enumerate(cmds):
                m.sim.apply(i, cmd)
            m.sim.step_control()


def test_the_kept_control_rows_are_the_joined_inputs_tick_after_tick():
    """The one controller group's kept input rows, refilled where a pose or motion changed,
    are every agent's inputs joined anew, through odometry steps, camera fixes and plans."""
    m = load_match(seed=4, half_minutes=1.0)
    m.start()
    assert m.control._rows is not None  # the kept rows are what the match uses
    n = len(m.agents)
    for _ in range(300):
        m.step()
        kept = m.control._kept_rows().copy()
        np.testing.assert_array_equal(kept, m.control._joined_rows(range(n)))


def test_the_match_drives_every_agent_through_its_hal():
    """Each agent's inputs come from its HAL's read and its command goes out through its
    HAL's write: a spy in front of every robot's HAL sees one frame per tick, the detections
    a camera latency after each capture, and every command the simulator then holds."""
    from omnisoccer.hal import Hal

    m = load_match(seed=5, half_minutes=1.0)
    reads, writes = [[] for _ in m.agents], [[] for _ in m.agents]

    class Spy:
        def __init__(self, inner, i):
            self.inner, self.i = inner, i

        def read(self):
            got = self.inner.read()
            reads[self.i].append(got)
            return got

        def write(self, command):
            writes[self.i].append(command)
            self.inner.write(command)

    assert all(isinstance(h, Hal) for h in m.hal)
    m.hal.robots = tuple(Spy(h, i) for i, h in enumerate(m.hal.robots))
    m.start()
    ticks = 40
    for _ in range(ticks):
        m.step()
    for i, agent in enumerate(m.agents):
        assert len(reads[i]) == len(writes[i]) == ticks
        assert [len(r.frames) for r in reads[i]] == [1] * ticks
        assert all(r.frames[0].robot == i for r in reads[i])
        seen = [k for k, r in enumerate(reads[i]) for _ in r.detections]
        assert len(seen) >= 5 and seen[0] == 8  # captured at the first tick, 40 ms late
        np.testing.assert_array_equal(m.sim.wheels.voltage[i, :3], writes[i][-1].voltages)
        assert agent.localizer.estimate().t > 0.0


def test_a_realistic_world_is_hard_and_the_team_still_plays():
    """Under ``realistic`` the robots localize to centimetres, not millimetres (the systematic
    errors do not average out), and still play; the result names its profile. (This seed's
    first kick comes after 36.5 s since the goalkeeper stands on the posts' bisector.)"""
    m = load_match(seed=2, half_minutes=1.0, realism="realistic")
    out = m.run(40.0)
    assert out["realism"] == "realistic"
    assert 0.01 < out["localization_rmse_m"] < 0.25 and out["localization_median_m"] <= 0.15
    assert m.distortion is not None and m.sim.field.config != load_match(seed=2).sim.field.config
    assert sum(out["kicks"].values()) >= 1
    # Each sighting's own covariance: the station beats its best robot (0.46-0.50 here).
    assert all(t["ratio_paired"] <= 0.8 for t in out["ball_error_m"]["per_team"])


@pytest.mark.slow
def test_four_minute_matches_in_the_realistic_world():
    """The issue's figures over seeds 1-3, 4 minutes each, under ``realistic``: localization
    (median over robots) <= 15 cm, the fused ball <= 0.8x the best robot's (paired by cycle),
    opponents counted right >= 90 % of the cycles several robots see them all, <= 3 role
    changes per robot per minute, both teams score over the three."""
    jobs = [
        MatchJob("persia2003", "omni3", "omni3-onehead", s, 4.0, "realistic") for s in (1, 2, 3)
    ]
    results = run_jobs(play, jobs, "3 four-minute realistic matches")
    for r in results:
        assert r["realism"] == "realistic"
        assert r["localization_median_m"] <= 0.15
        assert all(t["ratio_paired"] <= 0.8 for t in r["ball_error_m"]["per_team"])
        assert r["opponents_right_fraction_when_seen"] >= 0.9
        assert r["role_changes_per_robot_per_minute"] <= 3.0
    assert all(sum(r["score"][side] for r in results) > 0 for side in ("home", "away"))


def _on_tick_arrays_reference(stats, dt, poses, ball):
    """The statistics' per-tick step on arrays: NumPy's hypot of every robot."""
    import math

    from omnisoccer.match.stats import POSSESSION_RADIUS_M, ROTATION_DEADBAND_RAD

    stats.seconds += dt
    headings = poses[:, 2].tolist()
    if stats._anchor is None:
        stats._anchor = list(headings)
    for i, h in enumerate(headings):
        d = math.pi - (math.pi - (h - stats._anchor[i])) % (2 * math.pi)
        if abs(d) >= ROTATION_DEADBAND_RAD:
            stats.rotation_rad[i] += abs(d)
            stats._anchor[i] = h
    dist = np.hypot(poses[:, 0] - ball[0], poses[:, 1] - ball[1])
    i = int(dist.argmin())
    if dist[i] < POSSESSION_RADIUS_M:
        stats.possession_s[stats.team_of[i]] += dt


def test_the_per_tick_statistics_on_floats_equal_the_array_version():
    # Random walks with the ball passing near robots, some right at the possession radius,
    # some with two robots at the same distance.
    from omnisoccer.match.stats import MatchStats

    rng = np.random.default_rng(5)
    team_of = np.array([0, 0, 1, 1])
    fast, ref = (MatchStats(4, team_of, ["omni3"] * 4) for _ in range(2))
    poses = rng.uniform(-2, 2, (4, 3))
    near = 0
    for k in range(3000):
        poses[:, :2] += rng.normal(0, 0.05, (4, 2))
        poses[:, 2] = np.pi - np.mod(np.pi - (poses[:, 2] + rng.normal(0, 0.1, 4)), 2 * np.pi)
        ball = np.r_[poses[k % 4, :2] + rng.normal(0, 0.3, 2), 0.11]
        if k % 7 == 0:  # exactly on the radius
            a = rng.uniform(-np.pi, np.pi)
            ball[:2] = poses[k % 4, :2] + 0.5 * np.array([np.cos(a), np.sin(a)])
        if k % 11 == 0:  # two robots at the same distance: the first is the nearest
            poses[(k + 1) % 4, :2] = 2 * ball[:2] - poses[k % 4, :2]
        near += np.hypot(*(poses[:, :2] - ball[:2]).T).min() < 0.5
        fast.on_tick(0.0, 0.005, poses, ball)
        _on_tick_arrays_reference(ref, 0.005, poses, ball)
    assert 300 < near < 2700  # both branches taken
    assert fast.possession_s.tolist() == ref.possession_s.tolist()
    assert fast.rotation_rad.tolist() == ref.rotation_rad.tolist()
    assert fast.summary((0, 0)) == ref.summary((0, 0))
