"""RefBox: framing, commands, legacy codes, game state, world-state schema, client <-> emulator."""

from __future__ import annotations

import asyncio
import json
import math
from collections import Counter

import numpy as np
import pytest
from typer.testing import CliRunner

from omnisoccer.net import messages as m
from omnisoccer.net.refbox import RefBoxClient, RefBoxClientConfig, game_state_message
from omnisoccer.net.refbox_emulator import (
    RefBoxEmulator,
    parse_script,
    parse_script_line,
    refbox_cli,
)
from omnisoccer.net.refbox_protocol import (
    LOCALHOST_MULTICAST as US,
)
from omnisoccer.net.refbox_protocol import (
    Command,
    NulFramer,
    Phase,
    Play,
    RefBoxCommand,
    RefBoxProtocolError,
    RefereeState,
    apply_command,
    parse_command,
    parse_legacy,
)
from omnisoccer.net.worldstate import (
    WorldState,
    WorldStateValidator,
    WsBall,
    WsObstacle,
    WsRobot,
    encode_worldstate,
    world_state_from_model,
)

THEM = "224.16.32.74"


# ----------------------------------------------------------------------------- framing
def test_framer_handles_every_split_point() -> None:
    msgs = [RefBoxCommand(Command.START).encode(), RefBoxCommand(Command.KICKOFF, US).encode()]
    stream = b"".join(msgs) * 3
    for cut in range(len(stream) + 1):
        f = NulFramer()
        out = f.feed(stream[:cut]) + f.feed(stream[cut:])
        assert [parse_command(t).command for t in out] == [Command.START, Command.KICKOFF] * 3


def test_framer_drops_a_buffer_past_100k_chars_and_recovers() -> None:
    f = NulFramer()
    assert f.feed(b"x" * 60_000) == []
    assert f.feed(b"y" * 40_001) == []  # 100,001 without a NUL: dropped
    assert f.overflows == 1 and f.pending == 0
    out = f.feed(b"tail of the dropped one\0" + RefBoxCommand(Command.STOP).encode())
    assert [parse_command(t).command for t in out] == [Command.STOP]
    assert f.feed(b"z" * 100_000) == [] and f.overflows == 1  # exactly the limit is kept


def test_parse_command_rejects_bad_messages() -> None:
    bad = [
        '{"command": "DANCE"}',
        "[1, 2]",
        "not json",
        '{"command": "KICKOFF", "targetTeam": 5}',
        '{"command": "REPAIR", "targetTeam": ""}',
        '{"command": "IS_ALIVE", "robotID": "3"}',
        "[" * 100_000,
    ]
    for text in bad:
        with pytest.raises(RefBoxProtocolError):
            parse_command(text)
    c = parse_command(json.dumps({"command": "SUBSTITUTION", "targetTeam": US, "robotID": 4}))
    assert (c.command, c.target_team, c.robot_id) == (Command.SUBSTITUTION, US, 4)


def test_legacy_protocol() -> None:
    unknown: Counter[str] = Counter()
    cmds = parse_legacy("1sSKkAaYjOIh2e z?", cyan=US, magenta=THEM, unknown=unknown)
    assert [(c.command.value, c.target_team) for c in cmds] == [
        ("FIRST_HALF", ""),
        ("START", ""),
        ("STOP", ""),
        ("KICKOFF", US),
        ("KICKOFF", THEM),
        ("GOAL", US),
        ("GOAL", THEM),
        ("YELLOW_CARD", US),
        ("DOUBLE_YELLOW", THEM),
        ("REPAIR", US),
        ("REPAIR_END", US),
        ("HALF_TIME", ""),
        ("SECOND_HALF", ""),
        ("END_GAME", ""),
        ("GAMEOVER", ""),
    ]
    assert unknown == Counter({"?": 1})


# ----------------------------------------------------------------------------- game state
def run_cmds(*cmds: RefBoxCommand) -> RefereeState:
    s = RefereeState()
    for c in cmds:
        s = apply_command(s, c, US)
    return s


def cmd(name: str, team: str = "", robot: int | None = None) -> RefBoxCommand:
    return RefBoxCommand(Command(name), team, robot)


def test_game_state_follows_a_match() -> None:
    s = run_cmds(cmd("WELCOME", US), cmd("FIRST_HALF"), cmd("KICKOFF", US))
    assert (s.phase, s.play, s.set_piece, s.ours, s.welcomed) == (
        Phase.FIRST_HALF,
        Play.SET_PIECE,
        Command.KICKOFF,
        True,
        True,
    )
    s = apply_command(s, cmd("START"), US)
    assert s.play is Play.RUNNING and s.set_piece is None
    for c in (
        cmd("GOAL", US),
        cmd("GOAL", US),
        cmd("GOAL", THEM),
        cmd("SUBGOAL", US),
        cmd("YELLOW_CARD", THEM),
    ):
        s = apply_command(s, c, US)
    assert (s.us.goals, s.them.goals, s.them.yellow) == (1, 1, 1)
    s = apply_command(s, cmd("FREEKICK", THEM), US)
    assert s.set_piece is Command.FREEKICK and s.ours is False
    s = run_cmds(
        cmd("FIRST_HALF"),
        cmd("REPAIR", US, 3),
        cmd("REPAIR", THEM, 2),
        cmd("REPAIR", US, 4),
        cmd("REPAIR_END", US, 3),
        cmd("END_PART"),
    )
    assert s.robots_in_repair == frozenset({4}) and s.phase is Phase.HALF_TIME
    s = apply_command(apply_command(s, cmd("SECOND_HALF"), US), cmd("END_PART"), US)
    assert s.phase is Phase.ENDED and s.play is Play.STOPPED and s.n_commands == 8
    assert apply_command(s, cmd("RESET"), US).phase is Phase.PRE_GAME


def test_game_state_message_mapping() -> None:
    s = run_cmds(cmd("FIRST_HALF"), cmd("GOAL", THEM), cmd("CORNER", US))
    home = game_state_message(s, 12.0, our_team=0)
    assert (home.command, home.target_team, home.phase, home.score_home, home.score_away) == (
        "CORNER",
        0,
        "first_half",
        0,
        1,
    )
    away = game_state_message(s, 12.0, our_team=1)
    assert (away.target_team, away.score_home, away.score_away) == (1, 1, 0)
    assert game_state_message(apply_command(s, cmd("START"), US), 13.0, 0).running
    assert game_state_message(apply_command(s, cmd("DROP_BALL"), US), 13.0, 0).target_team == -1


# ----------------------------------------------------------------------------- world state
def sample_ws() -> WorldState:
    robots = tuple(
        WsRobot(
            i,
            (i * 1.0, -1.0, 0.5),
            velocity=(0.1, 0.0, 0.0),
            intention="attack",
            ball_engaged=i == 1,
        )
        for i in range(1, 5)
    )
    return WorldState(
        "OMNI",
        "attack",
        robots,
        (WsBall((0.1, 0.0, 0.0), confidence=0.9),),
        (WsObstacle((1.0, 2.0)),),
        age_ms=20,
    )


def test_world_state_validates_against_the_league_schema() -> None:
    v = WorldStateValidator()
    obj = sample_ws().to_json()
    assert v.errors(obj) == []
    wire = encode_worldstate(obj)
    assert wire.endswith(b"\0") and v.is_valid(json.loads(wire[:-1]))
    nan_ws = WorldState("OMNI", robots=(WsRobot(1, (math.nan, 0.0, math.inf)),))
    obj2 = json.loads(encode_worldstate(nan_ws)[:-1])
    assert obj2["robots"][0]["pose"] == [None, 0.0, None] and v.is_valid(obj2)


@pytest.mark.parametrize(
    ("mutate", "path"),
    [
        (lambda o: o.pop("ageMs"), "$"),
        (lambda o: o.pop("robots"), "$"),
        (lambda o: o.update(teamName=7), "$.teamName"),
        (lambda o: o["robots"][0].update(pose="north"), "$.robots[0].pose"),
        (lambda o: o["balls"][0].update(confidence="high"), "$.balls[0].confidence"),
        (lambda o: o["obstacles"][0]["position"].append("x"), "$.obstacles[0].position[2]"),
    ],
    ids=[
        "no_age",
        "no_robots",
        "team_name_number",
        "pose_string",
        "confidence_string",
        "position_string",
    ],
)
def test_schema_catches_bad_world_states(mutate, path: str) -> None:
    obj = sample_ws().to_json()
    mutate(obj)
    errors = WorldStateValidator().errors(obj)
    assert len(errors) == 1 and errors[0].startswith(path + ":"), errors


def test_world_state_from_the_fused_model_validates() -> None:
    wm = m.WorldModel(
        team=1,
        t=3.0,
        ball_pos_fcs=np.array([1.0, 2.0]),
        ball_confidence=0.8,
        teammates=m.Teammates(
            robot=range(4),
            pose_fcs=[[i, 1.0, 0.3] for i in range(4)],
            vel_fcs=np.zeros((4, 3)),
            confidence=np.full(4, 0.9),
            ball_engaged=[-1] * 4,
            role=["defender"] * 4,
        ),
        opponents=m.Opponents(
            track=[9],
            pos_fcs=[[2.0, -1.0]],
            vel_fcs=np.zeros((1, 2)),
            sigma=[0.2],
            confidence=[0.7],
        ),
    )
    ws = world_state_from_model(
        wm, "OMNI", "defend", 33.0, targets={1: (0.0, 0.0, 0.0)}, mirror=True
    )
    obj = ws.to_json()
    assert WorldStateValidator().errors(obj) == []
    assert obj["balls"][0]["position"] == [-1.0, -2.0, 0.0]
    assert obj["robots"][2]["pose"][:2] == [-2.0, -1.0]
    assert abs(obj["robots"][2]["pose"][2] - (0.3 - math.pi)) < 1e-12
    assert obj["robots"][1]["targetPose"] == [-0.0, -0.0, math.pi]
    assert obj["robots"][0]["intention"] == "defender" and len(obj["obstacles"]) == 1


# ----------------------------------------------------------------------------- client <-> emulator
def test_script_parsing() -> None:
    steps = parse_script(
        "# demo\n0.5 START\nKICKOFF 224.16.32.127\n1 REPAIR - 3\n"
        '{"delay": 0.25, "command": "STOP"}\n'
    )
    assert [(s.delay_s, s.command.command.value) for s in steps] == [
        (0.5, "START"),
        (0.0, "KICKOFF"),
        (1.0, "REPAIR"),
        (0.25, "STOP"),
    ]
    assert steps[2].command.robot_id == 3 and steps[2].command.target_team == ""
    for bad in ("1.0", "0.5 JUMP", "-1 START", "1 REPAIR x y"):
        with pytest.raises(RefBoxProtocolError):
            parse_script_line(bad, 7)


async def _client_session() -> dict:
    emu = RefBoxEmulator(port=0)
    port = await emu.start()
    cfg = RefBoxClientConfig(port=port, worldstate_hz=10.0)
    client = RefBoxClient(cfg, sample_ws, np.random.default_rng(0))
    task = asyncio.create_task(client.run())
    assert await emu.wait_for_clients(1, 3.0)
    burst = [
        cmd("FIRST_HALF"),
        cmd("KICKOFF", US),
        cmd("START"),
        cmd("GOAL", US),
        cmd("STOP"),
        cmd("FREEKICK", THEM),
        cmd("START"),
        cmd("GOAL", THEM),
        cmd("GOAL", US),
        cmd("STOP"),
    ] * 3
    await emu.send_raw(b"".join(c.encode() for c in burst))  # one write, 30 commands
    await emu.send_raw(b"{broken json\0")
    await asyncio.sleep(1.2)
    got = [c.command for c in client.drain()]
    state = client.state
    stats_before = emu.clients[0].summary()
    await emu.drop_clients()  # the RefBox drops us: the client must come back
    t0 = asyncio.get_running_loop().time()
    assert await emu.wait_for_clients(1, 3.0)
    reconnect_s = asyncio.get_running_loop().time() - t0
    client.stop()
    await task
    await emu.close()
    return {
        "burst": [c.command for c in burst],
        "got": got,
        "state": state,
        "emu": stats_before,
        "reconnect_s": reconnect_s,
        "stats": client.stats,
    }


def test_client_queues_bursts_sends_valid_world_states_and_reconnects() -> None:
    out = asyncio.run(_client_session())
    assert out["got"] == [Command.WELCOME, *out["burst"]]  # nothing lost, nothing reordered
    assert out["state"].us.goals == 6 and out["state"].them.goals == 3
    assert out["stats"]["bad_messages"] == 1
    emu = out["emu"]
    assert emu["invalid"] == 0 and emu["valid"] >= 10
    assert emu["rate_hz"] >= 9.5  # world state at >= 10 Hz (1.2 s observed)
    assert out["reconnect_s"] < 1.0
    assert out["stats"]["connects"] == 2 and out["stats"]["disconnects"] == 1


def test_client_backs_off_until_the_refbox_appears() -> None:
    async def run() -> tuple[list[float], bool]:
        emu = RefBoxEmulator(port=0)
        port = await emu.start()
        await emu.close()  # a port nobody listens on (for now)
        cfg = RefBoxClientConfig(port=port, backoff_initial_s=0.05, backoff_max_s=0.4)
        client = RefBoxClient(cfg, None, np.random.default_rng(1))
        task = asyncio.create_task(client.run())
        await asyncio.sleep(1.5)
        emu2 = RefBoxEmulator(port=port)
        await emu2.start()
        ok = await client.wait_connected(2.0)
        client.stop()
        await task
        await emu2.close()
        return client.backoff_delays, ok

    delays, ok = asyncio.run(run())
    assert ok
    assert delays[0] == pytest.approx(0.05, rel=0.21) and delays[1] == pytest.approx(0.1, rel=0.21)
    assert delays[2] == pytest.approx(0.2, rel=0.21) and max(delays) <= 0.4 * 1.2
    assert delays[4] == pytest.approx(0.4, rel=0.21)  # capped


def test_invalid_world_states_are_not_sent() -> None:
    async def run() -> tuple[Counter, dict]:
        emu = RefBoxEmulator(port=0)
        port = await emu.start()
        client = RefBoxClient(
            RefBoxClientConfig(port=port, worldstate_hz=20.0),
            lambda: {"type": "worldstate", "teamName": "OMNI"},
        )
        task = asyncio.create_task(client.run())
        await asyncio.sleep(0.5)
        client.stop()
        await task
        await emu.close()
        return client.stats, emu.clients[0].summary()

    stats, emu = asyncio.run(run())
    assert stats["worldstates_invalid"] >= 5 and stats["worldstates_sent"] == 0
    assert emu["received"] == 0


def test_cli_rejects_a_bad_script(tmp_path) -> None:
    import typer

    app = typer.Typer()
    app.command()(refbox_cli)
    bad = tmp_path / "bad.txt"
    bad.write_text("0.5 START\n1 JUMP\n")
    result = CliRunner().invoke(app, ["--script", str(bad), "--port", "0"])
    assert result.exit_code == 2 and "line 2" in result.output


def test_emulator_main_runs_a_script_against_a_client(tmp_path) -> None:
    from omnisoccer.net.refbox_emulator import _main

    script = tmp_path / "match.txt"
    script.write_text("0.1 FIRST_HALF\n0 KICKOFF 224.16.32.127\n0.3 START\n0.3 STOP\n")

    async def run() -> tuple[dict, RefereeState]:
        emu_task = asyncio.create_task(_main("127.0.0.1", 28_197, script, 3.0, 0.3, US))
        await asyncio.sleep(0.1)
        client = RefBoxClient(RefBoxClientConfig(port=28_197, worldstate_hz=12.0), sample_ws)
        c_task = asyncio.create_task(client.run())
        summary = await emu_task
        client.stop()
        await c_task
        return summary, client.state

    summary, state = asyncio.run(run())
    assert summary["commands_sent"] == 4
    (c,) = summary["clients"]
    # The league's 10 Hz, from a client set to 12: over this one second a single stall of the
    # loaded test machine (one period lost) brought 11.0 down to 10.97 once.
    assert c["invalid"] == 0 and c["valid"] >= 8 and c["rate_hz"] >= 10.0
    assert state.phase is Phase.FIRST_HALF and state.last is Command.STOP and state.welcomed


def test_legacy_client_and_a_failing_world_state_provider() -> None:
    def broken() -> WorldState:
        raise RuntimeError("world model not ready")

    async def run() -> tuple[RefBoxClient, RefBoxClient]:
        emu = RefBoxEmulator(port=0, welcome_team="")
        port = await emu.start()
        legacy = RefBoxClient(RefBoxClientConfig(port=port, legacy=True, legacy_cyan=False))
        flaky = RefBoxClient(RefBoxClientConfig(port=port, worldstate_hz=20.0), broken)
        tasks = [asyncio.create_task(c.run()) for c in (legacy, flaky)]
        assert await emu.wait_for_clients(2, 3.0)
        await emu.send_raw(b"1kKsa?")  # first half, kick-off magenta (us), cyan, start, goal
        await asyncio.sleep(0.4)
        for c in (legacy, flaky):
            c.stop()
        for t in tasks:
            await t
        await emu.close()
        return legacy, flaky

    legacy, flaky = asyncio.run(run())
    assert [c.command.value for c in legacy.drain()] == [
        "FIRST_HALF",
        "KICKOFF",
        "KICKOFF",
        "START",
        "GOAL",
    ]
    assert legacy.state.us.goals == 1 and legacy.state.play is Play.RUNNING
    assert legacy.stats["legacy_unknown"] == 1
    assert flaky.stats["worldstate_errors"] >= 4 and flaky.stats["disconnects"] == 0
    assert flaky.connected is False and "world model not ready" in flaky.last_errors[0]
