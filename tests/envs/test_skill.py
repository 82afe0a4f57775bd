"""A trained skill plays inside the region it was trained in and hands the robot back to its
behaviours outside it (``envs.skill``); an exported policy runs in NumPy (``envs.mlp``)."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from omnisoccer.envs.mlp import MlpPolicy, PolicyFileError
from omnisoccer.envs.observation import feature_names
from omnisoccer.envs.skill import Handover, SkillGate

NAMES = feature_names(3)
AXES = (0.0, 120.0, 240.0)


def observation(
    ball=(0.45, 0.0), goal=(3.45, 0.0), ball_vel=(0.0, 0.0), role="attacker", robot_vel=(0.0,)
):
    """An observation with the ball and the goal's centre at these robot-frame points (m),
    the ball's and the robot's velocities (m/s; the robot's ``vx, vy, omega``)."""
    obs = np.zeros(len(NAMES), np.float32)
    obs[NAMES.index("vx") : NAMES.index("vx") + len(robot_vel)] = robot_vel
    values = {
        "ball_x": ball[0],
        "ball_y": ball[1],
        "goal_x": goal[0],
        "goal_y": goal[1],
        "ball_vx": ball_vel[0],
        "ball_vy": ball_vel[1],
        "ball_confidence": 0.9,
        "running": 1.0,
        f"role_{role}": 1.0,
    }
    for name, v in values.items():
        obs[NAMES.index(name)] = v
    return obs


def test_the_gate_holds_the_training_region_and_nothing_else():
    gate = SkillGate()
    assert gate.enters(observation(), [math.radians(a) for a in AXES])
    axes = [math.radians(a) for a in AXES]
    # behind the ball on the line to the goal, the ball in front of kicker 1 (120 deg)
    c, s = math.cos(math.radians(120)), math.sin(math.radians(120))
    assert gate.enters(observation(ball=(0.4 * c, 0.4 * s), goal=(3.4 * c, 3.4 * s)), axes)
    refused = {
        "ball 0.8 m away": observation(ball=(0.8, 0.0), goal=(3.8, 0.0)),
        "ball behind the robot": observation(ball=(-0.45, 0.0), goal=(3.0, 0.0)),
        "50 deg off the line": observation(
            ball=(0.45, 0.0), goal=(0.45 + 3 * math.cos(0.87), 3 * math.sin(0.87))
        ),
        "ball between kickers (60 deg)": observation(
            ball=(0.45 * math.cos(1.05), 0.45 * math.sin(1.05)),
            goal=(3.45 * math.cos(1.05), 3.45 * math.sin(1.05)),
        ),
        "20 deg off the line": observation(
            ball=(0.45, 0.0), goal=(0.45 + 3 * math.cos(0.35), 3 * math.sin(0.35))
        ),
        "ball rolling at 1.5 m/s": observation(ball_vel=(1.5, 0.0)),
        "robot driving at 0.5 m/s": observation(robot_vel=(0.4, 0.3)),
        "robot turning at 2 rad/s": observation(robot_vel=(0.0, 0.0, 2.0)),
        "the supporter": observation(role="supporter"),
        "ball 7 m from the goal": observation(goal=(7.45, 0.0)),
        "ball 1 m from the goal": observation(goal=(1.45, 0.0)),
    }
    for why, obs in refused.items():
        assert not gate.enters(obs, axes), why
    wide = SkillGate(line_deg=45.0)  # the training region of the "mouth" starts
    assert wide.enters(refused["20 deg off the line"], axes)
    assert not wide.enters(refused["50 deg off the line"], axes)
    not_running = observation()
    not_running[NAMES.index("running")] = 0.0
    assert not gate.enters(not_running, axes)


def test_the_hand_over_has_a_hysteresis():
    h = Handover(SkillGate(), AXES)
    cycle = iter(np.arange(100) / 30.0)  # the planning cycles' times (s)
    assert not h.update(observation(ball=(0.8, 0.0), goal=(3.8, 0.0)), next(cycle))  # too far
    assert h.update(observation(), next(cycle))  # enters at 0.45 m
    assert h.update(observation(ball=(0.8, 0.0), goal=(3.8, 0.0)), next(cycle))  # stays to 1 m
    assert h.update(observation(ball=(0.9, 0.2), goal=(3.0, 0.0), ball_vel=(4.0, 0.0)), next(cycle))
    assert not h.update(observation(ball=(1.2, 0.0), goal=(3.0, 0.0)), next(cycle))  # kicked
    assert not h.update(observation(ball=(0.8, 0.0), goal=(3.8, 0.0)), next(cycle))  # stays out
    assert h.update(observation(), next(cycle))
    assert not h.update(observation(role="supporter"), next(cycle))  # the station's new role
    assert h.handovers == 2 and h.cycles == 4


def test_the_skill_plays_on_its_training_clock_for_its_horizon():
    """The skill's ``time_left`` runs from 1 at the hand-over to 0 after ``horizon_s`` (3 s, its
    training episodes'), whatever the match's clock; after it the behaviours play."""
    h = Handover(SkillGate(horizon_s=3.0), AXES)
    obs = observation()
    obs[NAMES.index("time_left")] = 0.4  # the match's clock: 40 % of the match left
    assert h.update(obs, 100.0)
    seen = [h.skill_obs(obs, 100.0 + dt)[NAMES.index("time_left")] for dt in (0.0, 1.5, 3.0)]
    assert seen == pytest.approx([1.0, 0.5, 0.0])
    assert h.update(obs, 103.0) and not h.update(obs, 103.04)  # its horizon is over
    assert h.update(obs, 103.07) and h.handovers == 2  # still inside: a fresh hand-over
    assert obs[NAMES.index("time_left")] == pytest.approx(0.4)  # the robot's own is unchanged


def test_gate_values_are_checked_and_round_trip():
    gate = SkillGate(reach_m=0.5, attacker_only=False)
    assert SkillGate.from_dict(gate.as_dict()) == gate
    with pytest.raises(ValueError, match="reach_m"):
        SkillGate(reach_m=1.2, leave_reach_m=1.0)
    with pytest.raises(ValueError, match="goal_min_m"):
        SkillGate(goal_min_m=6.0)
    with pytest.raises(ValueError, match="horizon_s"):
        SkillGate(horizon_s=0.0)
    with pytest.raises(ValueError, match=r"unknown entries \['reach'\]"):
        SkillGate.from_dict({"reach": 0.5})


@pytest.mark.parametrize("start", ["spot", "mouth"])
def test_the_gate_opens_at_the_training_starts_and_at_no_loose_ball(start):
    """The training region (``line_deg`` 45) covers every start the shooting skill is trained
    from: on truth at the first decision, on the robot's belief once it has seen the ball
    (within a third of a second, the robot holding still). The default gate (15 deg) covers
    every ``"spot"`` start and the ``"mouth"`` starts lined up within 15 deg (a third of them,
    the kicker's angle being uniform over +-45 deg); neither covers a ``"far"`` start."""
    import gymnasium as gym

    hold = np.array([0.0, 0.0, 0.0, 1.0, -1.0, -1.0, -1.0], np.float32)
    wide, default = SkillGate(line_deg=45.0), SkillGate()
    opened, lined_up = {}, 0
    for obs_source, stack in (("truth", "truth"), ("belief", "full")):
        env = gym.make("omnisoccer/Shoot-v0", start=start, obs=obs_source, stack=stack).unwrapped
        first = []
        for seed in range(12):
            obs, _ = env.reset(seed=seed)
            axes = [math.radians(a) for a in env.episode.stack.agents[0].config.kickers.angles_deg]
            if obs_source == "truth":
                lined_up += default.enters(obs, axes)
            for k in range(10):
                if wide.enters(obs, axes):
                    first.append(k)
                    break
                obs, *_ = env.step(hold)
        opened[obs_source] = first
        env.close()
    assert opened["truth"] == [0] * 12, opened
    assert len(opened["belief"]) == 12, opened
    if start == "spot":
        assert lined_up == 12
    else:
        assert 1 <= lined_up <= 8  # binomial(12, 1/3): 1-8 in 99 % of draws
    env = gym.make("omnisoccer/Shoot-v0", start="far", obs="truth", stack="truth").unwrapped
    far = 0
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        far += wide.enters(obs, axes)
    assert far <= 1


def test_start_seen_starts_an_episode_where_a_hand_over_starts():
    """With ``start_seen`` the reset holds the robot still until its belief has the ball (3
    planning cycles, 70 ms, from the ``"spot"`` starts) and the episode's clock starts there:
    the first observation is one the default gate opens at. On truth it changes nothing."""
    import gymnasium as gym

    env = gym.make("omnisoccer/Shoot-v0", start="spot", start_seen=True).unwrapped
    axes = [math.radians(a) for a in AXES]
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        assert obs[NAMES.index("ball_confidence")] > 0.3 and info["t"] == 0.0
        assert obs[NAMES.index("time_left")] == 1.0
        assert 0.03 < env.episode.t0 < 0.2 and SkillGate().enters(obs, axes)
        again, _ = env.reset(seed=seed)
        assert np.array_equal(again, obs)
    env.close()
    plain = gym.make("omnisoccer/Shoot-v0", start="spot", obs="truth", stack="truth").unwrapped
    seen = gym.make(
        "omnisoccer/Shoot-v0", start="spot", obs="truth", stack="truth", start_seen=True
    ).unwrapped
    a, _ = plain.reset(seed=3)
    b, _ = seen.reset(seed=3)
    assert np.array_equal(a, b) and seen.episode.t0 == 0.0


def tiny_policy(rng, sizes=(39, 5, 4, 7)) -> MlpPolicy:
    w = tuple(rng.normal(size=(o, i)) for i, o in itertools.pairwise(sizes))
    b = tuple(rng.normal(size=o) for o in sizes[1:])
    return MlpPolicy(w, b, rng.normal(size=sizes[0]), rng.uniform(0.5, 2.0, sizes[0]), 3.0)


def test_the_numpy_policy_is_the_formula_and_saves_and_loads(tmp_path):
    rng = np.random.default_rng(4)
    p = tiny_policy(rng)
    obs = rng.normal(scale=3.0, size=39)
    z = [
        min(max((o - m) / math.sqrt(v + 1e-8), -3.0), 3.0)
        for o, m, v in zip(obs, p.obs_mean, p.obs_var, strict=True)
    ]
    for k, (w, b) in enumerate(zip(p.weights, p.biases, strict=True)):
        z = [
            sum(wij * zj for wij, zj in zip(row, z, strict=True)) + bi
            for row, bi in zip(w, b, strict=True)
        ]
        if k < 2:
            z = [math.tanh(v) for v in z]
    expected = np.clip(z, -1.0, 1.0)
    assert np.allclose(p(obs), expected, atol=1e-6)
    gated = MlpPolicy(p.weights, p.biases, p.obs_mean, p.obs_var, 3.0, 1e-8, 1.0, SkillGate())
    gated.save(tmp_path / "p.npz")
    back = MlpPolicy.load(tmp_path / "p.npz")
    assert back.gate == SkillGate() and back.kick_margin == 1.0
    assert np.array_equal(back(obs), p(obs))
    with pytest.raises(ValueError, match=r"shape \(38,\)"):
        p(obs[:-1])


def test_a_bad_policy_file_is_refused_with_what_is_wrong(tmp_path):
    from omnisoccer.envs.policy import PolicySpecError, load_policy_spec

    with pytest.raises(PolicySpecError, match=r"no_such\.npz"):
        load_policy_spec(f"3={tmp_path / 'no_such.npz'}", 8)
    rng = np.random.default_rng(5)
    p = tiny_policy(rng)
    entries = {"obs_mean": p.obs_mean, "obs_var": p.obs_var, "obs_clip": 3.0, "epsilon": 1e-8}
    np.savez(
        tmp_path / "a.npz",
        **entries,
        kick_margin=0.0,
        w0=p.weights[0],
        b0=p.biases[0],
        w1=p.weights[2],
        b1=p.biases[2],
    )
    with pytest.raises(PolicyFileError, match="layer 1 has weights"):
        MlpPolicy.load(tmp_path / "a.npz")
    np.savez(tmp_path / "b.npz", **entries, w0=p.weights[0], b0=p.biases[0])
    with pytest.raises(PolicyFileError, match="no entry 'kick_margin'"):
        MlpPolicy.load(tmp_path / "b.npz")
    (tmp_path / "c.npz").write_text("not a zip")
    with pytest.raises(PolicyFileError, match=r"c\.npz"):
        MlpPolicy.load(tmp_path / "c.npz")


def test_a_gated_policy_leaves_the_robot_to_its_behaviours_outside_its_region():
    """Outside the gate the robot plays exactly as without the policy; inside it the policy
    plays, and only there."""
    from omnisoccer.envs.policy import attach_policy
    from omnisoccer.match import load_match

    def poses(gate):
        match = load_match(seed=2, half_minutes=1.0, robots_per_team=2)
        calls = []

        def policy(obs):
            calls.append(obs)
            return np.array([1 / 3, 0.0, 0.0, 1.0, -1.0, -1.0, -1.0], np.float32)

        runner = attach_policy(match, 0, policy, gate=gate) if gate else None
        match.run(seconds=9.0)  # the kick-off: play runs from 6 s on
        return match.sim.truth().robot_poses.copy(), runner, calls

    with pytest.raises(TypeError, match="SkillGate or None, not bool"):
        attach_policy(load_match(seed=2, robots_per_team=2), 0, lambda obs: obs, gate=True)
    plain, _, _ = poses(None)
    never = SkillGate(goal_min_m=50.0, goal_max_m=60.0, leave_goal_m=60.0)
    shut, runner, calls = poses(never)
    assert np.array_equal(shut, plain) and calls == [] and runner.handover.cycles == 0
    anywhere = SkillGate(
        reach_m=30.0,
        leave_reach_m=30.0,
        goal_min_m=0.0,
        goal_max_m=40.0,
        leave_goal_m=40.0,
        line_deg=180.0,
        kicker_deg=180.0,
        ball_speed_max=50.0,
        attacker_only=False,
    )
    moved, runner, calls = poses(anywhere)
    assert runner.handover.handovers >= 1 and len(calls) == runner.handover.cycles >= 30
    assert not np.allclose(moved[0], plain[0], atol=0.05)


def test_an_exported_policy_file_plays_a_robot_process_as_a_gated_skill(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from omnisoccer.cli import app
    from omnisoccer.runtime.robot_service import RobotService, RobotSettings

    p = tiny_policy(np.random.default_rng(6))
    MlpPolicy(p.weights, p.biases, p.obs_mean, p.obs_var, gate=SkillGate()).save(tmp_path / "p.npz")
    s = RobotSettings(robot=1, sim_port=1, station_port=1, policy=str(tmp_path / "p.npz"))
    svc = RobotService(s, bytes(32), bytes(32), None)
    assert svc.policy.handover is not None and svc.policy.handover.gate == SkillGate()
    svc.agent.plan(0.1)  # no ball seen, play not running: its behaviours plan
    assert svc.policy.handover.cycles == 0 and svc.policy.errors == 0
    assert svc.policy.stats()["policy_handovers"] == 0 == svc.policy.stats()["policy_skill_cycles"]
    monkeypatch.chdir(tmp_path)  # short paths: the error box does not wrap them
    for command in ("match", "up"):
        res = CliRunner().invoke(app, [command, "--policy", "3=none.npz"])
        assert res.exit_code != 0 and "'none.npz'" in res.output, command
    spec = "1=p.npz"
    res = CliRunner().invoke(app, ["match", "--minutes", "0.1", "--json", "--policy", spec])
    assert res.exit_code == 0, res.output
    policies = json.loads(res.output.strip().splitlines()[-1])["policies"]
    assert policies == {
        "1": {
            "policy_errors": 0,
            "policy_last_error": "",
            "policy_handovers": 0,  # 6 s: the kick-off is not taken yet
            "policy_skill_cycles": 0,
        }
    }
