"""``omnisoccer experiment NAME --out DIR [--quick]`` and ``omnisoccer report``."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import typer

EXPERIMENTS = ("rotation", "odometry", "localization", "worldmodel", "team")


def experiment(
    name: str = typer.Argument(..., help="one of: " + ", ".join(EXPERIMENTS) + ", or 'all'"),
    out: Path = typer.Option(Path("out/experiments"), help="output folder"),
    quick: bool = typer.Option(False, help="a reduced run (a minute or two)"),
    workers: int = typer.Option(0, help="parallel processes (0: one per core)"),
) -> None:
    """Reproduce one of the paper's measurements: writes OUT/NAME.json and its PNG plots."""
    names = EXPERIMENTS if name == "all" else (name,)
    for n in names:
        if n not in EXPERIMENTS:
            raise typer.BadParameter(
                f"unknown experiment {n!r}; choose from {', '.join(EXPERIMENTS)}"
            )
        module = importlib.import_module(f"omnisoccer.experiments.{n}")
        figures = module.run(out, quick=quick, workers=workers or None)
        typer.echo(f"{n}: {json.dumps(figures)[:400]}")
        typer.echo(f"  -> {out / (n + '.json')}")


def report(
    folder: Path = typer.Option(Path("out/experiments"), "--dir", help="experiments output folder"),
) -> None:
    """Gather every experiment's output in FOLDER into report.md and report.html."""
    from omnisoccer.experiments.report import build_report

    if not folder.is_dir():
        raise typer.BadParameter(f"{folder} is not a folder; run 'omnisoccer experiment all' first")
    md, page = build_report(folder)
    typer.echo(f"wrote {md} and {page}")
