"""The brain's shortcuts give the answers of the plain formulas they stand for (gh-6: decide
cost). Each test computes the plain formula next to the shortcut, on many random inputs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.strategy.behaviours import BehaviourParams, face_point, face_tolerance, goal_aim
from omnisoccer.strategy.situation import Situation
from tests.strategy.worlds import FIELD, OMNI3, ONEHEAD, game, world

P = BehaviourParams()
BALL_R = FIELD.config.ball.diameter / 2

LAYOUTS = [OMNI3, ONEHEAD]


@pytest.mark.parametrize("robot", LAYOUTS, ids=["omni3", "onehead"])
def test_face_point_keeps_the_answer_of_the_kicker_choice(robot):
    """face_point skips the kicker choice for a layout that never turns while waiting; the
    heading is the one the choice gives, headings up to 1000 rad included."""
    kl = KickerLayout.from_config(robot)
    rng = np.random.default_rng(6)
    point = np.zeros(2)
    turned = 0
    for scale in (math.pi, 1e3):
        for x, y, th in zip(
            rng.uniform(-5, 5, 4000),
            rng.uniform(-5, 5, 4000),
            rng.uniform(-scale, scale, 4000),
            strict=True,
        ):
            pose = np.array([x, y, th])
            choice = kl.select(th, math.atan2(-y, -x))
            want = th if abs(choice.rotation) <= face_tolerance(kl, BALL_R, P) else choice.heading
            got = face_point(point, pose, kl, BALL_R, P)
            assert got == want
            turned += got != th
    if robot is OMNI3:
        assert turned == 0
    else:
        assert turned > 6000  # the one-head robot turns for most bearings


@pytest.mark.parametrize("robot", LAYOUTS, ids=["omni3", "onehead"])
def test_no_mouth_holds_a_ball_beyond_the_mouth_reach(robot):
    """The mouth test is skipped beyond ``mouth_reach``: no mouth reaches that far, and some
    ball inside it is held."""
    kl = KickerLayout.from_config(robot)
    reach = kl.mouth_reach(0.11)
    assert reach == pytest.approx(kl.body_radius + 0.11 + kl.mouth_depth + kl.mouth_width)
    rng = np.random.default_rng(7)
    held = 0
    for r, a in zip(
        rng.uniform(0.0, 1.5 * reach, 20000), rng.uniform(-np.pi, np.pi, 20000), strict=True
    ):
        j = kl.ball_in_mouth((r * math.cos(a), r * math.sin(a)), 0.11)
        assert j < 0 or r <= reach
        held += j >= 0
    assert held > 100


def _sit(ball=(1.0, 0.5), opps=((3.0, 0.4), (5.7, 0.2), (-2.0, 1.0)), d=1, team=0):
    mates = [[-5.5, 0.0, 0.0], [0.5, 0.3, 2.0], [2.0, -1.5, 1.0], [4.0, 2.0, -0.5]]
    w = world(team, 1.0, ball, mates, opps, ball_vel=(0.5, -0.2))
    return Situation.build(FIELD, w, game(1.0), team, d)


def test_situation_distances_and_read_only_arrays():
    """The ball distances are the plain hypot of every row; the arrays cannot be written."""
    for d, team in ((1, 0), (-1, 1)):
        sit = _sit(d=d, team=team)
        want_m = np.hypot(*(sit.mate_pose[:, :2] - sit.ball).T)
        want_o = np.hypot(*(sit.opp_pos - sit.ball).T)
        assert sit.mate_ball_distance.tolist() == want_m.tolist()
        assert sit.opp_ball_distance.tolist() == want_o.tolist()
        assert sit.nearest_mate == float(want_m.min())
        assert sit.nearest_opponent == float(want_o.min())
        assert sit.ball_xy == tuple(sit.ball.tolist())
        for a in (sit.ball, sit.ball_vel, sit.mate_pose, sit.opp_pos, sit.opp_vel, sit.spot):
            with pytest.raises(ValueError, match="read-only"):
                a[0] = 0.0
    assert _sit(opps=np.zeros((0, 2))).nearest_opponent == 9.0


def test_situation_memo_is_computed_once_and_not_copied():
    calls = []

    def fact(s: Situation) -> float:
        calls.append(s)
        return float(s.ball[0]) * 2.0

    sit = _sit()
    assert sit.memo(fact) == 2.0 and sit.memo(fact) == 2.0 and len(calls) == 1
    moved = dataclasses.replace(sit, ball=np.array([3.0, 0.0]))
    assert moved.memo(fact) == 6.0 and len(calls) == 2


def test_goal_aim_is_the_far_half_from_their_keeper():
    sit = _sit()  # an opponent 0.3 m from their goal centre, above it: aim below
    aim = goal_aim(sit)
    assert aim.tolist() == [FIELD.half_length, -0.6 * FIELD.config.goal.inner_width / 2]
    assert goal_aim(sit) is aim and not aim.flags.writeable
    assert goal_aim(_sit(opps=((0.0, 0.0),))).tolist() == [FIELD.half_length, 0.0]


@pytest.mark.parametrize(
    ("field_name", "d", "behaviour"),
    [
        ("persia2003", 1, "take_position"),
        ("persia2003", -1, "go_to_ball"),
        ("persia2003", 1, "leave_field"),
        ("msl2024", -1, "set_piece"),  # today's rules: targets beyond a line use the run-off
        ("msl2024", 1, "block"),
    ],
)
def test_runner_step_plans_as_the_batch_of_one(field_name, d, behaviour):
    """A robot's :meth:`BehaviourRunner.step` (its own one-robot planning call) gives the
    target, feed-forward and kick of :func:`run_batch` on the same intent, to the bit, and
    leaves the same escape memory; targets off the field (leaving, a run-off) included."""
    from omnisoccer.core.config import load_field
    from omnisoccer.core.field import FieldGeometry
    from omnisoccer.net.messages import Assignment
    from omnisoccer.strategy.potential import EscapeState
    from omnisoccer.strategy.runner import BehaviourRunner, run_batch
    from omnisoccer.strategy.situation import from_attack, to_attack

    field = FIELD if field_name == "persia2003" else FieldGeometry(load_field(field_name))
    team = 0 if d > 0 else 1
    rng = np.random.default_rng(11)
    fast = BehaviourRunner(field, OMNI3, 2, team, d)
    wide = 0
    for k in range(300):
        hx, hy = field.half_length, field.half_width
        mates = np.column_stack(
            [rng.uniform(-hx, hx, 4), rng.uniform(-hy, hy, 4), rng.uniform(-3, 3, 4)]
        )
        opps = np.column_stack([rng.uniform(-hx, hx, 4), rng.uniform(-hy, hy, 4)])
        ball = rng.uniform(-hx, hx), rng.uniform(-hy, hy)
        w = world(team, 0.1 * k, ball, mates, opps, ball_vel=tuple(rng.normal(0, 1, 2)))
        target = np.array([rng.uniform(-1.2 * hx, 1.2 * hx), rng.uniform(-1.2 * hy, 1.2 * hy), 0.5])
        wide += abs(target[0]) > hx or abs(target[1]) > hy
        a = Assignment(robot=2, t=w.t, role="supporter", behaviour=behaviour, target_fcs=target)
        pose = mates[2] + rng.normal(0, 0.05, 3)
        g = game(w.t)
        escape = EscapeState(fast.escape.side.copy())
        got = fast.step(a, pose, w, g)
        intent, sit = fast.intent(a, pose, w, g)
        p = to_attack(pose, d)
        (tg, tw) = run_batch(
            [intent], p[None], [sit], [2], [OMNI3.radius], fast.params, escape, fast.runoff
        )[0]
        assert got.target.tolist() == from_attack(tg, d).tolist()
        assert got.target_twist.tolist() == (tw * np.array([d, d, 1.0])).tolist()
        assert got.kick == intent.kick
        assert fast.escape.side.tolist() == escape.side.tolist()
    assert wide > 30


def _pass_target_by_masks(brain, sit, r):
    """The pass receiver by the plain mask formula (receivers, not ``r``, not the keeper, none
    out of play, lanes clear; the furthest up)."""
    from omnisoccer.strategy.brain import _line_clearance, _receivers

    ids = sit.mate_ids
    ok = _receivers(sit) & (ids != r) & (ids != brain.goalkeeper)
    if brain.out_of_play:
        ok &= ~np.isin(ids, [*brain.out_of_play, brain.role_keeper])
    m = sit.mate_pose[:, :2]
    if len(sit.opp_pos) and ok.any():
        ok[ok] = (
            _line_clearance(sit.ball, m[ok], sit.opp_pos) >= brain.behaviour_params.pass_clear_m
        )
    if not ok.any():
        return None
    return m[int(np.argmax(np.where(ok, m[:, 0], -np.inf)))]


@pytest.mark.parametrize("out", [{}, {3: "repair"}], ids=["all_in_play", "one_out"])
def test_pass_target_is_the_mask_formula(out):
    """The brain's pass receiver (plain floats over the rows) is the mask formula's, ties
    (robots level on x) included."""
    from omnisoccer.strategy.brain import TeamBrain

    brain = TeamBrain(FIELD, {i: OMNI3 for i in range(5)}, 0)
    brain.out_of_play = dict(out)
    rng = np.random.default_rng(12)
    found = 0
    for k in range(400):
        mates = np.column_stack(
            [rng.uniform(-6, 6, 5), rng.uniform(-4, 4, 5), rng.uniform(-3, 3, 5)]
        )
        if k % 4 == 0:
            mates[1:, 0] = np.round(mates[1:, 0])  # level robots: the first row wins
        opps = np.column_stack([rng.uniform(-6, 6, k % 5), rng.uniform(-4, 4, k % 5)])
        sit = Situation.build(
            FIELD, world(0, 0.1 * k, rng.uniform(-5, 5, 2), mates, opps), game(0.1 * k), 0, 1
        )
        r = int(rng.integers(0, 5))
        got = brain._pass_target(sit, r, sit.mate_pose[r])
        want = _pass_target_by_masks(brain, sit, r)
        assert (got is None) == (want is None)
        if got is not None:
            assert got.tolist() == want.tolist()
            found += 1
    assert found > 50


def _trap(x: float, a: float, b: float, c: float, d: float) -> float:
    """Trapezoid membership of scalar ``x`` (a <= b <= c <= d), written out per case."""
    if x < a or x > d:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x <= c:
        return 1.0
    return (d - x) / (d - c)


def test_memberships_are_the_trapezoids():
    """The AI Core's memberships of an input in its three sets are the trapezoid's, on
    the sets' corners and between them (-1 .. 1 in steps of 0.05, and random inputs)."""
    from omnisoccer.strategy.playstate import _OWNERSHIP, _REGION, _memberships

    xs = [k / 20 for k in range(-24, 25)] + np.random.default_rng(2).uniform(-2, 2, 500).tolist()
    for sets in (_REGION, _OWNERSHIP):
        for x in xs:
            assert _memberships(x, sets) == [_trap(x, *s) for s in sets]
    assert _memberships(-0.3, _REGION) == [0.5, 0.5, 0.0]


def test_play_state_centroid_is_the_four_set_formula():
    """The AI Core's centroid (only the fired output sets clipped and joined) is the one of
    all four sets clipped at their strengths, to the bit, saturated and mixed inputs alike."""
    from omnisoccer.strategy.playstate import _OWNERSHIP, _REGION, _RULES, AiCore

    core = AiCore()
    rng = np.random.default_rng(13)
    inputs = rng.uniform(-1.2, 1.2, (3000, 2))
    inputs[::5] = np.round(inputs[::5], 1)  # on the sets' corners
    for region, owner in inputs.tolist():
        mr = [_trap(min(1.0, max(-1.0, region)), *s) for s in _REGION]
        mo = [_trap(min(1.0, max(-1.0, owner)), *s) for s in _OWNERSHIP]
        strength = [0.0] * 4
        for r, o, out in _RULES:
            strength[out] = max(strength[out], min(mr[r], mo[o]))
        agg = np.minimum(np.array(strength)[:, None], core._out).max(axis=0)
        total = float(agg.sum())
        want = float(agg @ core._u / total) if total > 0 else 0.5
        core._centroids.clear()
        assert core.infer(min(1.0, max(-1.0, region)), min(1.0, max(-1.0, owner))) == want


def test_one_field_player_takes_the_hungarian_answer():
    """A Role Engine with one field player skips the assignment: its role, every cycle of a
    random walk through the play states, is the one :meth:`RoleEngine.propose` gives; a
    non-finite position still raises as the assignment does."""
    from omnisoccer.strategy.roles import RoleEngine, field_roles, role_positions

    rng = np.random.default_rng(21)
    eng, ref = RoleEngine(), RoleEngine()
    states = ("defend", "contain", "build", "attack")
    hx, hy, depth = FIELD.half_length, FIELD.half_width, FIELD.config.penalty_area.depth
    for k in range(400):
        xy = rng.uniform(-6, 6, (1, 2))
        ball = rng.uniform(-6, 6, 2)
        state = states[(k // 40) % 4]
        got = eng.tick(0.033 * k, np.array([4]), xy, state, ball, hx, hy, depth)
        roles = field_roles(eng.table_state, 1)
        ref.current = dict(eng.current)
        want = ref.propose(
            np.array([4]), xy, roles, role_positions(roles, ball, hx, hy, depth), ball
        )
        assert got == {4: eng.current[4]} and want == {4: roles[0]}
        assert eng.queues[4][-1] == want[4]
    with pytest.raises(ValueError):
        eng.tick(20.0, np.array([4]), np.array([[np.nan, 0.0]]), "defend", ball, hx, hy, depth)


def test_int_columns_are_shared_read_only_arrays():
    """A message's int column becomes a read-only int array equal to ``np.array(column,
    int)``, one array per tuple."""
    from omnisoccer.strategy.situation import _ints

    for column in [(), (1,), (0, 1, 2, 3), (-1, 2, -1), (7, 3)]:
        a = _ints(column)
        assert a.dtype == np.array(column, int).dtype and a.tolist() == list(column)
        assert not a.flags.writeable and _ints(tuple(column)) is a


def test_obstacles_share_the_tables_rows():
    """The planner's obstacles of situations built from one model's tables with different
    balls: each the plain stack of teammates, opponents and its own ball (velocity 0,
    radii 0.25 m and the ball's), the velocities and radii one pair of arrays."""
    from omnisoccer.strategy.runner import _OBSTACLE_RADIUS, _obstacles

    mates = [[-5.5, 0.0, 0.0], [0.5, 0.3, 2.0], [2.0, -1.5, 1.0]]
    opps = [(3.0, 0.4), (5.7, 0.2)]
    base = world(0, 1.0, (1.0, 0.5), mates, opps, opp_vel=[(0.3, -0.1), (0.0, 0.2)])
    g = game(1.0)
    got = []
    for ball in [(1.0, 0.5), (-2.0, 3.0), (4.5, -1.25)]:
        w = base.replace(ball_pos_fcs=np.array(ball))
        for d, team in ((1, 0), (-1, 0)):
            sit = Situation.build(FIELD, w, g, team, d)
            obs, vel, rad = sit.memo(_obstacles)
            want = np.vstack([sit.mate_pose[:, :2], sit.opp_pos, sit.ball])
            assert obs.tolist() == want.tolist()
            assert vel.tolist() == np.vstack([sit.mate_vel[:, :2], sit.opp_vel, [0, 0]]).tolist()
            assert rad.tolist() == [_OBSTACLE_RADIUS] * 5 + [sit.ball_radius]
            got.append((d, obs, vel, rad))
    same_d = [g for g in got if g[0] == 1]
    assert all(g[2] is same_d[0][2] and g[3] is same_d[0][3] for g in same_d)
    assert len({id(g[1]) for g in got}) == len(got)  # every situation its own centres


def test_obstacles_of_writable_tables_are_not_kept():
    """A situation made directly from arrays that can be written plans among their values
    now: one changed in place between two situations gives new obstacles."""
    from omnisoccer.strategy.runner import _obstacles

    sit = _sit()
    mp = np.array(sit.mate_pose)  # writable
    a = dataclasses.replace(sit, mate_pose=mp)
    first = a.memo(_obstacles)[0].tolist()
    mp[0, 0] = -3.0
    b = dataclasses.replace(sit, mate_pose=mp)
    assert b.memo(_obstacles)[0].tolist() != first
    assert b.memo(_obstacles)[0][0, 0] == -3.0
