"""The runtime's commands: ``omnisoccer simulator | station | robot | up | warm-up``.

Keys come from the environment (``OMNISOCCER_TEAM_KEY``, ``OMNISOCCER_HAL_KEY``, hex), never
from the command line; ``omnisoccer up`` makes fresh ones and hands them to its children.
This module is also runnable (``python -m omnisoccer.runtime.cli``), which is how ``up``
starts its children without loading every other subsystem's command.
"""

from __future__ import annotations

import typer

from omnisoccer.net.transport import LOOPBACK

app = typer.Typer(help="omnisoccer runtime processes", no_args_is_help=True, add_completion=False)

_FIELD = typer.Option("persia2003", "--preset", "--field", help="field preset")
_HOME = typer.Option("omni3", help="home team's robot preset")
_AWAY = typer.Option("omni3-onehead", help="away team's robot preset")
_N = typer.Option(None, "--robots", help="robots per team (default: the field preset's)")
_SPEED = typer.Option(1.0, help="simulation seconds per wall second")
_HOST = typer.Option(LOOPBACK, help="address to bind")
_SEED = typer.Option(0, help="match seed")
_LOSS = typer.Option(0.0, help="team network: packet loss probability (0..1)")
_DELAY = typer.Option(0.0, "--delay-ms", help="team network: mean one-way delay (ms)")
_REALISM = typer.Option(
    "realistic",
    "--realism",
    help="realism profile of the world (realistic, ideal, harsh, or a TOML file)",
)
_TUNING = typer.Option(
    "default", help="the robot's tuning for its world (default, realistic, harsh, TOML file)"
)
_JITTER = typer.Option(None, "--jitter-ms", help="delay spread +- (ms); default delay/2")
_TACTICS = typer.Option("default", help="the team's team preset (name or TOML file)")
_CAMERA = typer.Option(
    "model",
    "--camera",
    help="what the cameras deliver: model (fast detection model), images (rendered images "
    "through each robot's vision pipeline), images:0,4 (images for those robots only)",
)


def _faults(loss: float, delay_ms: float, jitter_ms: float | None):
    from omnisoccer.runtime.netfaults import TeamNetFaults

    return TeamNetFaults(loss, delay_ms, delay_ms / 2 if jitter_ms is None else jitter_ms)


def simulator(
    preset: str = _FIELD,
    home: str = _HOME,
    away: str = _AWAY,
    robots: int | None = _N,
    minutes: float = typer.Option(2.0, help="match length, both halves (simulation min)"),
    seed: int = _SEED,
    speed: float = _SPEED,
    host: str = _HOST,
    hal_port: int = typer.Option(0, help="HAL UDP port (0: any free one)"),
    refbox_port: int = typer.Option(28097, help="RefBox TCP port (0: any free one)"),
    wait: float = typer.Option(60.0, help="wall s to wait for robots and stations"),
    camera: str = _CAMERA,
    realism: str = _REALISM,
    foxglove_port: int | None = typer.Option(
        None, help="show the match live in the Foxglove app on --host:PORT"
    ),
) -> None:
    """The simulator: physics, referee, cameras; serves each robot's HAL and the RefBox."""
    from omnisoccer.runtime.keys import HAL_KEY_ENV, key_from_env
    from omnisoccer.runtime.process import serve
    from omnisoccer.runtime.simulator_service import SimulatorService, SimulatorSettings

    def make(events):
        settings = SimulatorSettings(
            field=preset,
            home=home,
            away=away,
            robots_per_team=robots,
            minutes=minutes,
            seed=seed,
            speed=speed,
            host=host,
            hal_port=hal_port,
            refbox_port=refbox_port,
            wait_s=wait,
            camera_source=camera,
            realism=realism,
            foxglove_port=foxglove_port,
        )
        return SimulatorService(settings, key_from_env(HAL_KEY_ENV), events).run

    raise typer.Exit(serve("simulator", make))


def station(
    team: int = typer.Option(..., help="0 home, 1 away"),
    preset: str = _FIELD,
    home: str = _HOME,
    away: str = _AWAY,
    robots: int | None = _N,
    speed: float = _SPEED,
    host: str = _HOST,
    port: int = typer.Option(0, help="UDP port for the robots (0: any free one)"),
    refbox_host: str = typer.Option(LOOPBACK, help="RefBox address"),
    refbox_port: int = typer.Option(28097, help="RefBox TCP port"),
    seed: int = _SEED,
    loss: float = _LOSS,
    delay_ms: float = _DELAY,
    jitter_ms: float | None = _JITTER,
    tactics: str = _TACTICS,
    spare: list[int] = typer.Option(
        [], help="id of a spare robot (repeatable): off the field until a SUBSTITUTION"
    ),
    lineup_file: str | None = typer.Option(
        None,
        help="JSON file the lineup is kept in: a station started again with it knows who is "
        "in repair or sent off",
    ),
) -> None:
    """One team's ground station: fusion, AI Core, Role Engine; RefBox client."""
    from omnisoccer.runtime.keys import TEAM_KEY_ENV, key_from_env
    from omnisoccer.runtime.process import serve
    from omnisoccer.runtime.station_service import StationService, StationSettings

    def make(events):
        settings = StationSettings(
            team=team,
            field=preset,
            home=home,
            away=away,
            robots_per_team=robots,
            speed=speed,
            host=host,
            port=port,
            refbox_host=refbox_host,
            refbox_port=refbox_port,
            seed=seed,
            faults=_faults(loss, delay_ms, jitter_ms),
            tactics=tactics,
            spares=tuple(spare),
            lineup_file=lineup_file,
        )
        return StationService(settings, key_from_env(TEAM_KEY_ENV), events).run

    raise typer.Exit(serve(f"station{team}", make))


def robot(
    robot_id: int = typer.Option(..., "--id", help="match-wide robot id (home 0.., away n..)"),
    preset: str = _FIELD,
    home: str = _HOME,
    away: str = _AWAY,
    robots: int | None = _N,
    seed: int = _SEED,
    host: str = _HOST,
    sim_host: str = typer.Option(LOOPBACK, help="simulator address"),
    sim_port: int = typer.Option(..., help="simulator HAL UDP port"),
    station_host: str = typer.Option(LOOPBACK, help="station address"),
    station_port: int = typer.Option(..., help="station UDP port"),
    loss: float = _LOSS,
    delay_ms: float = _DELAY,
    jitter_ms: float | None = _JITTER,
    tactics: str = _TACTICS,
    camera: str | None = typer.Option(
        None,
        help="images from an OpenCV source (device index, V4L2 path, video file, URL) through"
        " the robot's vision pipeline; sim: the simulator's rendered images (shared memory,"
        " as up wires it); model or none: the simulator's detections only",
    ),
    camera_loop: bool = typer.Option(False, help="a camera video file restarts when it ends"),
    calibration: str = typer.Option("omni3", help="camera and mirror calibration (preset, file)"),
    colours: str | None = typer.Option(None, help="colour table .npz (default: the shipped one)"),
    tuning: str = _TUNING,
    policy: str | None = typer.Option(
        None,
        help="module:callable or file.npz: a trained policy (observation -> action of the"
        " environments) plays this robot in place of its Behaviour Engine (an exported policy"
        " with a skill gate: inside its region only)",
    ),
    match_minutes: float = typer.Option(
        20.0, help="the match's length (min), for a policy's time_left"
    ),
) -> None:
    """One robot's agent, on the simulator's HAL and its team's station."""
    from omnisoccer.runtime.keys import HAL_KEY_ENV, TEAM_KEY_ENV, key_from_env
    from omnisoccer.runtime.process import serve
    from omnisoccer.runtime.robot_service import RobotService, RobotSettings

    def make(events):
        settings = RobotSettings(
            robot=robot_id,
            field=preset,
            home=home,
            away=away,
            robots_per_team=robots,
            seed=seed,
            host=host,
            sim_host=sim_host,
            sim_port=sim_port,
            station_host=station_host,
            station_port=station_port,
            faults=_faults(loss, delay_ms, jitter_ms),
            tactics=tactics,
            camera=camera,
            camera_loop=camera_loop,
            calibration=calibration,
            colours=colours,
            tuning=tuning,
            policy=policy,
            match_s=60.0 * match_minutes,
        )
        keys = key_from_env(TEAM_KEY_ENV), key_from_env(HAL_KEY_ENV)
        return RobotService(settings, *keys, events).run

    raise typer.Exit(serve(f"robot{robot_id}", make))


def up(
    preset: str = _FIELD,
    home: str = _HOME,
    away: str = _AWAY,
    robots: int | None = _N,
    minutes: float = typer.Option(2.0, help="match length, both halves (simulation min)"),
    seed: int = _SEED,
    speed: float = _SPEED,
    half_minutes: float | None = typer.Option(
        None, "--half-minutes", min=0.01, help="length of a half (min), instead of --minutes"
    ),
    loss: float | None = typer.Option(
        None, help="team network: packet loss probability (0..1; default: the profile's)"
    ),
    delay_ms: float | None = typer.Option(
        None, "--delay-ms", help="team network: mean one-way delay (ms; default: the profile's)"
    ),
    jitter_ms: float | None = _JITTER,
    host: str = _HOST,
    log_dir: str | None = typer.Option(None, help="write every child's stdout/stderr here"),
    quiet: bool = typer.Option(False, help="no progress lines, only the summary"),
    drill: bool = typer.Option(
        False, help="dropout drill: kill the home attacker, kill and restart the away station"
    ),
    kill_robot_at: float = typer.Option(10.0, help="drill: robot kill time (simulation s)"),
    kill_station_at: float = typer.Option(20.0, help="drill: station kill time (simulation s)"),
    station_down: float = typer.Option(5.0, help="drill: station down time (simulation s)"),
    home_tactics: str = typer.Option("default", help="team preset (name or TOML file) of home"),
    away_tactics: str = typer.Option("default", help="team preset (name or TOML file) of away"),
    camera: str = _CAMERA,
    realism: str = _REALISM,
    policy: list[str] = typer.Option(
        [],
        help="ROBOT=module:callable or ROBOT=file.npz (repeatable): a trained policy"
        " (observation -> action of the environments) plays that robot in its process",
    ),
    foxglove: bool = typer.Option(
        False, help="show the match live in the Foxglove app (truth: field, robots, ball)"
    ),
    foxglove_port: int = typer.Option(8765, help="with --foxglove: port on --host"),
) -> None:
    """A whole match over loopback: simulator, two stations, every robot as processes. The
    team network's faults are the realism profile's unless --loss, --delay-ms or --jitter-ms
    says otherwise."""
    from pathlib import Path

    from omnisoccer.core.config import ConfigError, load_field
    from omnisoccer.core.realism import load_realism
    from omnisoccer.runtime.drill import Drill
    from omnisoccer.runtime.netfaults import TeamNetFaults
    from omnisoccer.runtime.up import UpSettings, run_up
    from omnisoccer.sim.camera.images import CameraSourceError, parse_camera_source
    from omnisoccer.strategy.brain import load_team

    try:  # refused here, as by `match`, not in the simulator
        parse_camera_source(camera, 2 * (robots or load_field(preset).robots_per_team))
    except CameraSourceError as err:
        raise typer.BadParameter(str(err), param_hint="--camera") from None
    policies = []
    if policy:  # refused here, not in a robot process
        from omnisoccer.envs.policy import PolicySpecError, load_policy, parse_policy_spec

        try:
            for spec in policy:
                robot, target = parse_policy_spec(
                    spec, 2 * (robots or load_field(preset).robots_per_team)
                )
                load_policy(target)
                policies.append((robot, target))
        except PolicySpecError as err:
            raise typer.BadParameter(str(err), param_hint="--policy") from None

    for hint, name in (("--home-tactics", home_tactics), ("--away-tactics", away_tactics)):
        try:
            load_team(name)  # a bad preset is refused here, not in a dozen children
        except ConfigError as err:
            raise typer.BadParameter(str(err), param_hint=hint) from None
    try:
        profile = load_realism(realism)
    except ConfigError as err:
        raise typer.BadParameter(str(err), param_hint="--realism") from None
    if loss is None and delay_ms is None and jitter_ms is None:
        net = profile.network
        faults = TeamNetFaults(net.loss, net.delay_ms, net.jitter_ms)
    else:
        faults = _faults(loss or 0.0, delay_ms or 0.0, jitter_ms)

    settings = UpSettings(
        field=preset,
        home=home,
        away=away,
        robots_per_team=robots,
        minutes=minutes if half_minutes is None else 2 * half_minutes,
        seed=seed,
        speed=speed,
        faults=faults,
        host=host,
        drill=Drill(kill_robot_at, kill_station_at, station_down) if drill else None,
        tactics=(home_tactics, away_tactics),
        camera_source=camera,
        realism=realism,
        policies=tuple(policies),
        foxglove_port=foxglove_port if foxglove else None,
    )
    if foxglove:
        typer.echo(f"Foxglove: open connection ws://{host}:{foxglove_port} once the match starts")
    code = run_up(settings, Path(log_dir) if log_dir else None, quiet=quiet)
    raise typer.Exit(code)


def warm_up(
    preset: str = _FIELD,
    home: str = _HOME,
    away: str = _AWAY,
    robots: int | None = _N,
    camera: str = _CAMERA,
) -> None:
    """Compile (first run) or load every process's numerical kernels once; ``up`` runs this
    before it starts the match's processes."""
    from omnisoccer.runtime.process import serve
    from omnisoccer.runtime.warm import warm_up_match

    def make(events):
        async def run(stop) -> dict:
            events.emit("warming", field=preset, home=home, away=away)
            return {"took_s": warm_up_match(preset, home, away, robots, camera)}

        return run

    raise typer.Exit(serve("warm-up", make))


app.command("simulator")(simulator)
app.command("station")(station)
app.command("robot")(robot)
app.command("up")(up)
app.command("warm-up")(warm_up)

if __name__ == "__main__":
    app()
