"""The ``omnisoccer`` command line. Each subsystem adds its commands here."""

from __future__ import annotations

import typer

app = typer.Typer(
    help="omnisoccer: omnidirectional RoboCup MSL robots, simulated and real.",
    no_args_is_help=True,
    add_completion=False,
)


@app.command()
def presets() -> None:
    """List the field and robot presets."""
    from omnisoccer.core.config import field_presets, robot_presets

    typer.echo("fields: " + ", ".join(field_presets()))
    typer.echo("robots: " + ", ".join(robot_presets()))


if __name__ == "__main__":
    app()
