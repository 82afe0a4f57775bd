"""``omnisoccer experiment NAME --out DIR [--quick]`` and ``omnisoccer report``."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import typer

EXPERIMENTS = ("rotation", "odometry", "localization", "worldmodel", "team", "heads", "drill")


def experiment(
    name: str = typer.Argument(..., help="one of: " + ", ".join(EXPERIMENTS) + ", or 'all'"),
    out: Path = typer.Option(Path("out/experiments"), help="output folder"),
    quick: bool = typer.Option(False, help="a reduced run (a minute or two)"),
    workers: int = typer.Option(0, help="parallel processes (0: one per core)"),
    cache: Path = typer.Option(
        Path("out/cache"), help="keep each finished match/course here, for this code version"
    ),
    no_cache: bool = typer.Option(False, "--no-cache", help="run every job, keep nothing"),
    realism: str = typer.Option(
        "realistic", "--realism", help="realism profile of the world (ideal, realistic, harsh)"
    ),
) -> None:
    """Reproduce one of the paper's measurements: writes OUT/NAME.json and its PNG plots.

    Each finished job is kept in the cache for the code that ran it (a stopped run resumes;
    changed code runs everything again)."""
    from omnisoccer.core.config import ConfigError
    from omnisoccer.core.realism import load_realism
    from omnisoccer.experiments.runner import use_cache

    try:
        load_realism(realism)
    except ConfigError as err:
        raise typer.BadParameter(str(err), param_hint="--realism") from None

    names = EXPERIMENTS if name == "all" else (name,)
    for n in names:
        if n not in EXPERIMENTS:
            raise typer.BadParameter(
                f"unknown experiment {n!r}; choose from {', '.join(EXPERIMENTS)}"
            )
    kept = use_cache(None if no_cache else cache)
    if kept is not None:
        typer.echo(f"finished jobs are kept in {kept.dir}")
    try:
        for n in names:
            module = importlib.import_module(f"omnisoccer.experiments.{n}")
            figures = module.run(out, quick=quick, workers=workers or None, realism=realism)
            typer.echo(f"{n}: {json.dumps(figures)[:400]}")
            typer.echo(f"  -> {out / (n + '.json')}")
    finally:
        use_cache(None)  # the setting is this command's, not the process's


def report(
    folder: Path = typer.Option(Path("out/experiments"), "--dir", help="experiments output folder"),
) -> None:
    """Gather every experiment's output in FOLDER into report.md and report.html."""
    from omnisoccer.experiments.report import build_report

    if not folder.is_dir():
        raise typer.BadParameter(f"{folder} is not a folder; run 'omnisoccer experiment all' first")
    md, page = build_report(folder)
    typer.echo(f"wrote {md} and {page}")
