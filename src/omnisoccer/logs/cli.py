"""``omnisoccer replay FILE``: play a match log back in the web monitor, with seek.

Importing this module is cheap (Typer only); the monitor and MCAP are imported when the
command runs.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer


def replay(
    file: Annotated[Path, typer.Argument(help="match log (.mcap) written by MatchRecorder")],
    host: Annotated[str, typer.Option(help="address to bind (loopback by default)")] = (
        "127.0.0.1"
    ),
    port: Annotated[int, typer.Option(help="TCP port (0 picks a free one)")] = 8765,
    speed: Annotated[float, typer.Option(help="log seconds per wall second")] = 1.0,
    start: Annotated[float | None, typer.Option(help="log time to start at (s)")] = None,
    loop: Annotated[bool, typer.Option(help="start over at the end")] = False,
    duration: Annotated[
        float | None, typer.Option(help="quit after this many wall seconds")
    ] = None,
) -> None:
    """Play a match log back in the web monitor (prints the URL with its token)."""
    from omnisoccer.logs.reader import LogError, LogReader
    from omnisoccer.logs.replay import ReplayPlayer
    from omnisoccer.monitor.server import MonitorError, MonitorServer

    try:
        reader = LogReader(file)
        server = MonitorServer(host, port, field=reader.field(), title=f"replay {file.name}")
        server.set_timeline(reader.start, reader.end)
        player = ReplayPlayer(reader, server, speed=speed, start=start, loop=loop)
    except (LogError, MonitorError, ValueError) as exc:
        typer.echo(f"replay: {exc}", err=True)
        raise typer.Exit(2) from None
    try:
        server.start()
    except MonitorError as exc:
        typer.echo(f"replay: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo(
        f"replaying {file} ({reader.frame_count} frames, {reader.duration:.1f} s); Ctrl-C to quit"
    )
    player.start()
    t_end = None if duration is None else time.monotonic() + duration
    try:
        while t_end is None or time.monotonic() < t_end:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        player.stop()
        server.stop()
        reader.close()
