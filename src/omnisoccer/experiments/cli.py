"""``omnisoccer experiment NAME --out DIR [--quick] [--engine pool|ray]``, ``omnisoccer sweep
SPEC.toml`` and ``omnisoccer report``."""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    from omnisoccer.experiments.engine import Engine

EXPERIMENTS = (
    "rotation",
    "odometry",
    "localization",
    "worldmodel",
    "team",
    "heads",
    "drill",
    "half",
    "skill",
)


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
    engine: str = typer.Option("pool", help="where the jobs run: pool (local processes) or ray"),
    address: str = typer.Option(
        "", help="the Ray cluster's address (default: RAY_ADDRESS, or Ray on this machine)"
    ),
) -> None:
    """Reproduce one of the paper's measurements: writes OUT/NAME.json and its PNG plots.

    Each finished job is kept in the cache for the code that ran it (a stopped run resumes;
    changed code runs everything again)."""
    from omnisoccer.core.config import ConfigError
    from omnisoccer.core.realism import load_realism
    from omnisoccer.experiments.engine import engine_running
    from omnisoccer.experiments.runner import JobsFailedError, use_cache, use_engine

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
    chosen = make_engine(engine, workers, address)
    kept = use_cache(None if no_cache else cache)
    if kept is not None:
        typer.echo(f"finished jobs are kept in {kept.dir}")
    use_engine(chosen)
    try:
        with engine_running(chosen):  # Ray, if chosen, starts once for every experiment
            for n in names:
                module = importlib.import_module(f"omnisoccer.experiments.{n}")
                try:
                    figures = module.run(out, quick=quick, workers=workers or None, realism=realism)
                except JobsFailedError as err:  # the finished jobs are in the cache
                    typer.echo(str(err), err=True)
                    raise typer.Exit(1) from None
                typer.echo(f"{n}: {json.dumps(figures)[:400]}")
                typer.echo(f"  -> {out / (n + '.json')}")
    finally:
        use_cache(None)  # the settings are this command's, not the process's
        use_engine(None)


def sweep(
    spec: Path = typer.Argument(..., help="the sweep's TOML spec"),
    out: Path = typer.Option(Path("out/experiments"), help="output folder"),
    workers: int = typer.Option(0, help="parallel processes or Ray CPUs (0: one per core)"),
    cache: Path = typer.Option(
        Path("out/cache"), help="keep each finished match here, for this code version"
    ),
    no_cache: bool = typer.Option(False, "--no-cache", help="run every match, keep nothing"),
    engine: str = typer.Option("pool", help="where the matches run: pool or ray"),
    address: str = typer.Option(
        "", help="the Ray cluster's address (default: RAY_ADDRESS, or Ray on this machine)"
    ),
) -> None:
    """Play every combination of SPEC's grid over its seeds: OUT/NAME.csv (and .parquet with
    pyarrow), a row per match, and OUT/NAME.png, each grid point's mean and 95 % interval.

    The spec is checked whole before any match is played."""
    from omnisoccer.core.config import ConfigError
    from omnisoccer.experiments.engine import engine_running
    from omnisoccer.experiments.runner import use_cache
    from omnisoccer.experiments.sweep import load_spec
    from omnisoccer.experiments.sweep_run import run_sweep

    try:
        spec_ = load_spec(spec)
    except ConfigError as err:
        raise typer.BadParameter(str(err), param_hint="SPEC") from None
    chosen = make_engine(engine, workers, address)
    kept = use_cache(None if no_cache else cache)
    if kept is not None:
        typer.echo(f"finished matches are kept in {kept.dir}")
    try:
        with engine_running(chosen):
            summary = run_sweep(spec_, out, chosen)
    finally:
        use_cache(None)
    typer.echo(f"{spec_.name}: {summary['rows']} matches -> {out / (spec_.name + '.csv')}")
    for row in summary["failed"]:
        typer.echo(f"  failed: seed {row['seed']}: {row['error']}", err=True)
    if summary["failed"]:
        raise typer.Exit(1)


def make_engine(kind: str, workers: int, address: str) -> Engine:
    """The engine of ``--engine``, ``--workers`` and ``--address``; a bad choice is a
    :class:`typer.BadParameter` naming the option."""
    from omnisoccer.experiments.engine import ENGINES, Engine

    if kind not in ENGINES:
        raise typer.BadParameter(
            f"unknown engine {kind!r}; choose from {', '.join(ENGINES)}", param_hint="--engine"
        )
    if kind == "ray":
        try:
            import ray  # noqa: F401
        except ImportError:
            raise typer.BadParameter(
                "Ray is not installed: pip install 'omnisoccer[cluster]'", param_hint="--engine"
            ) from None
    elif address:
        raise typer.BadParameter("--address needs --engine ray", param_hint="--address")
    return Engine(kind, workers or None, address or None)


def report(
    folder: Path = typer.Option(Path("out/experiments"), "--dir", help="experiments output folder"),
) -> None:
    """Gather every experiment's output in FOLDER into report.md and report.html."""
    from omnisoccer.experiments.report import build_report

    if not folder.is_dir():
        raise typer.BadParameter(f"{folder} is not a folder; run 'omnisoccer experiment all' first")
    md, page = build_report(folder)
    typer.echo(f"wrote {md} and {page}")
