"""``omnisoccer match``: play a whole match in one process and print its statistics."""

from __future__ import annotations

import json

import typer


def match(
    preset: str = typer.Option("persia2003", "--preset", help="field preset"),
    home: str = typer.Option("omni3", help="robot preset of the home team"),
    away: str = typer.Option("omni3-onehead", help="robot preset of the away team"),
    seed: int = typer.Option(0, help="seed of every random draw"),
    minutes: float = typer.Option(10.0, help="match length (two halves)"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Play a match (both teams' full stacks, fast detection model) and print the result."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
    from rich.table import Table

    from omnisoccer.match.runner import load_match

    console = Console(stderr=as_json)
    m = load_match(preset, home, away, seed=seed, half_minutes=minutes / 2)
    columns = (TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task(f"{home} v {away} on {preset}", total=1.0)
        out = m.run(progress=lambda f: bar.update(task, completed=f))
    if as_json:
        typer.echo(json.dumps(out))
        return
    s = out["score"]
    console.print(
        f"[bold]{home} {s['home']} - {s['away']} {away}[/]  ({preset}, seed {seed}, "
        f"{out['minutes']:.1f} min, {out['rtf']:.1f}x real time)"
    )
    t = Table("", home, away)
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
        f"fused {be['fused']} m, best single robot {be['best_single']} m"
    )
