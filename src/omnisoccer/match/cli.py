"""``omnisoccer match``: play a whole match in one process and print its statistics.

With ``--monitor`` the match is paced (``--speed`` x real time) and shown live in the web
monitor (loopback only; the printed URL carries the access token); ``--record FILE.mcap`` logs
it for Foxglove and ``omnisoccer replay``; ``--foxglove`` shows it live in the Foxglove app
(foxglove-sdk's WebSocket server, loopback by default, paced to ``--speed``).
``--camera images`` (or ``images:0,4``) renders those robots' omni images and runs each
robot's vision pipeline on them instead of the fast detection model (``--camera model``, the
default).
"""

from __future__ import annotations

import json
from pathlib import Path

import typer


def match(
    preset: str = typer.Option("persia2003", "--preset", "--field", help="field preset"),
    home: str = typer.Option("omni3", help="robot preset of the home team"),
    away: str = typer.Option("omni3-onehead", help="robot preset of the away team"),
    seed: int = typer.Option(0, help="seed of every random draw"),
    minutes: float = typer.Option(10.0, help="match length (two halves)"),
    half_minutes: str | None = typer.Option(
        None,
        "--half-minutes",
        help="length of a half (min), instead of --minutes; 'preset': the field preset's "
        "(15 on msl2024, today's rules)",
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
    monitor: bool = typer.Option(False, help="show the match live in the web monitor"),
    speed: float = typer.Option(1.0, help="with --monitor: simulated seconds per wall second"),
    port: int = typer.Option(8765, help="with --monitor: the monitor's port (0: any free one)"),
    host: str = typer.Option("127.0.0.1", help="with --monitor: bind address (default loopback)"),
    record: Path | None = typer.Option(None, help="log the match to this .mcap file"),
    home_tactics: str = typer.Option("default", help="team preset (name or TOML file) of home"),
    away_tactics: str = typer.Option("default", help="team preset (name or TOML file) of away"),
    camera: str = typer.Option(
        "model",
        "--camera",
        help="what the cameras deliver: model (fast detection model), images (rendered "
        "images through each robot's vision pipeline), images:0,4 (images for robots 0 and 4)",
    ),
    realism: str = typer.Option(
        "realistic",
        "--realism",
        help="realism profile of the world (realistic, ideal, harsh, or a TOML file)",
    ),
    policy: list[str] = typer.Option(
        [],
        help="ROBOT=module:callable or ROBOT=file.npz (repeatable): a trained policy "
        "(observation -> action of omnisoccer.envs) plays that robot instead of its "
        "behaviours; an exported policy with a skill gate plays only inside that gate",
    ),
    foxglove: bool = typer.Option(
        False, help="show the match live in the Foxglove app (paced to --speed)"
    ),
    foxglove_host: str = typer.Option("127.0.0.1", help="with --foxglove: bind address"),
    foxglove_port: int = typer.Option(8765, help="with --foxglove: port (0: any free one)"),
) -> None:
    """Play a match (both teams' full stacks; the fast detection model, or rendered images
    through each robot's vision pipeline) and print the result."""
    from rich.console import Console

    from omnisoccer.core.config import ConfigError, load_field
    from omnisoccer.core.realism import load_realism
    from omnisoccer.match.runner import CameraSourceError, load_match, parse_camera_source
    from omnisoccer.strategy.brain import load_team

    console = Console(stderr=as_json)
    for hint, name in (("--home-tactics", home_tactics), ("--away-tactics", away_tactics)):
        try:
            load_team(name)
        except ConfigError as err:
            raise typer.BadParameter(str(err), param_hint=hint) from None
    tactics = (home_tactics, away_tactics)
    try:
        load_realism(realism)
    except ConfigError as err:
        raise typer.BadParameter(str(err), param_hint="--realism") from None
    try:
        parse_camera_source(camera, 2 * load_field(preset).robots_per_team)
    except CameraSourceError as err:
        raise typer.BadParameter(str(err), param_hint="--camera") from None
    except ConfigError as err:
        raise typer.BadParameter(str(err), param_hint="--preset") from None

    try:
        half = _half_minutes(half_minutes, preset, minutes)
    except ValueError as err:
        raise typer.BadParameter(str(err), param_hint="--half-minutes") from None

    pilots = []
    if policy:
        from omnisoccer.envs.policy import PolicySpecError, attach_policy, load_policy_spec

        try:
            n_robots = 2 * load_field(preset).robots_per_team
            pilots = [load_policy_spec(spec, n_robots) for spec in policy]
        except PolicySpecError as err:
            raise typer.BadParameter(str(err), param_hint="--policy") from None

    def make():
        m = load_match(
            preset,
            home,
            away,
            seed=seed,
            half_minutes=half,
            tactics=tactics,
            camera_source=camera,
            realism=realism,
        )
        for pilot in pilots:
            attach_policy(m, *pilot)
        return m

    recorder = None
    if record is not None:
        from omnisoccer.logs.recorder import MatchRecorder
        from omnisoccer.monitor.frames import FieldView

        recorder = MatchRecorder(record, field=FieldView.from_geometry(make().sim.field))
    live = None
    if foxglove:
        from omnisoccer.logs.live import LiveError, LiveView
        from omnisoccer.monitor.frames import FieldView

        if monitor and foxglove_port == port and port != 0:
            raise typer.BadParameter(f"the monitor has port {port}", param_hint="--foxglove-port")
        try:
            live = LiveView(
                FieldView.from_geometry(make().sim.field), host=foxglove_host, port=foxglove_port
            )
        except LiveError as err:
            raise typer.BadParameter(str(err), param_hint="--foxglove-port") from None
        console.print(f"[bold]Foxglove:[/] open connection {live.url}")
        plain_make = make

        def make():
            m = plain_make()
            m.listeners.append(live.listener(speed=None if monitor else speed))
            return m

    try:
        m = (
            _watch(make, console, speed, host, port, recorder)
            if monitor
            else _run(make, recorder, console)
        )
    finally:
        if recorder is not None:
            recorder.close()
        if live is not None:
            live.stop()
    out = m.summary()
    if pilots:  # what each policy did: its failed plans and, for a skill, its hand-overs
        from omnisoccer.envs.policy import PolicyRunner

        out["policies"] = {
            str(a.robot): a.runner.stats() for a in m.agents if isinstance(a.runner, PolicyRunner)
        }
    if as_json:
        typer.echo(json.dumps(out))
        return
    _print(console, out)
    if record is not None:
        console.print(f"log: {record} (open in Foxglove, or: omnisoccer replay {record})")


def _half_minutes(value: str | None, preset: str, minutes: float) -> float:
    """The half length (min): ``value`` as a number, the field preset's half for
    ``"preset"``, or half of ``minutes`` when ``value`` is None.

    Raises:
        ValueError: ``value`` is neither a positive number nor ``"preset"``.
    """
    if value is None:
        return minutes / 2
    if value == "preset":
        from omnisoccer.core.config import load_field

        return load_field(preset).half_minutes
    try:
        half = float(value)
    except ValueError:
        half = float("nan")
    if not half > 0:
        raise ValueError(f"{value!r}: a positive number of minutes, or 'preset'")
    return half


def _warm_up(make, console) -> None:
    """Play one simulated second of a throw-away match, so the compiled (numba) kernels are
    loaded before the real match starts; if their cache is empty or stale (the install fills
    it: ``match.warmup``) this compiles them (about a minute on two cores), which would
    otherwise freeze the first frames without a word."""
    with console.status(
        "loading the compiled kernels (compiled at install; after a change to their "
        "sources this compiles them again: about a minute)"
    ):
        m = make()
        m.start()
        m.run(1.0)


def _run(make, recorder, console):
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    _warm_up(make, console)
    m = make()
    if recorder is not None:
        from omnisoccer.monitor.match_adapter import MatchMonitor

        m.listeners.append(MatchMonitor(server=None, recorder=recorder))
    columns = (TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn())
    with Progress(*columns, transient=True) as bar:
        task = bar.add_task(f"{m.config.home} v {m.config.away} on {m.config.field}", total=1.0)
        m.run(progress=lambda f: bar.update(task, completed=f))
    return m


def _watch(make, console, speed, host, port, recorder):
    from omnisoccer.monitor.frames import FieldView
    from omnisoccer.monitor.live import play_with_monitor
    from omnisoccer.monitor.server import MonitorServer

    _warm_up(make, console)
    first = make()
    server = MonitorServer(host, port, field=FieldView.from_geometry(first.sim.field))
    url = server.start(announce=False)
    console.print(f"[bold]monitor:[/] open {url}  (Ctrl-C ends the match)")
    try:
        return play_with_monitor(make, server, speed=speed, recorder=recorder)
    except KeyboardInterrupt:
        console.print("stopped")
        raise typer.Exit(0) from None
    finally:
        server.stop()


def _print(console, out: dict) -> None:
    from rich.table import Table

    s = out["score"]
    console.print(
        f"[bold]{out['home']} {s['home']} - {s['away']} {out['away']}[/]  "
        f"({out['field']}, {out['realism']} world, seed {out['seed']}, "
        f"{out['minutes']:.1f} min, {out['rtf']:.1f}x real time)"
    )
    t = Table("", out["home"], out["away"])
    for key, label in (
        ("possession", "possession"),
        ("shots", "shots"),
        ("kicks", "kicks"),
        ("rotations_per_minute", "rotations / min / robot"),
    ):
        t.add_row(label, str(out[key]["home"]), str(out[key]["away"]))
    console.print(t)
    be = out["ball_error_m"]
    console.print(
        f"localization RMSE {out['localization_rmse_m'] * 100:.1f} cm; ball error "
        f"fused {be['fused']} m, best single robot {be['best_single']} m; fused / own team's "
        f"best robot {[p['ratio'] for p in be['per_team']]}"
    )
    cam = out.get("camera")
    if cam is not None:
        console.print(
            f"camera {cam['source']}: images for robots {cam['image_robots']}, "
            f"{cam['frames']} frames through the pipelines ({cam['refused']} refused); "
            f"render {cam['render_ms']} ms, pipeline {cam['pipeline_ms']} ms per frame"
        )
    for robot, p in out.get("policies", {}).items():
        skill = (
            f", {p['policy_handovers']} hand-overs, {p['policy_skill_cycles']} cycles played"
            if "policy_handovers" in p
            else ""
        )
        console.print(f"policy on robot {robot}: {p['policy_errors']} failed plans{skill}")
