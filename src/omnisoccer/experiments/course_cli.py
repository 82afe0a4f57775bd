"""``omnisoccer localize``: drive the scripted course and print every estimator's errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer


def localize(
    preset: str = typer.Option("persia2003", help="field preset: persia2003 (goals) or msl2024"),
    seconds: float = typer.Option(60.0, min=2.0, help="length of the scored course (s)"),
    seed: int = typer.Option(1, help="seed of every random draw"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
    plot: Annotated[Path | None, typer.Option(help="write a plot of the errors here (PNG)")] = None,
    outliers: float = typer.Option(0.2, min=0.0, max=1.0, help="share of wrong camera frames"),
    detector: str = typer.Option("geometric", help="with --camera model: geometric or vision"),
    camera: str = typer.Option(
        "model",
        "--camera",
        help="what the camera delivers: model (the --detector's detections) or images "
        "(rendered images through the robot's vision pipeline)",
    ),
    realism: str = typer.Option(
        "realistic",
        "--realism",
        help="realism profile of the world (realistic, ideal, harsh, or a TOML file)",
    ),
) -> None:
    """Drive a robot through an aggressive course (hard starts, stops, turns, a collision),
    then kidnap it; print the errors of each estimator against ground truth."""
    from omnisoccer.core.config import ConfigError, field_presets
    from omnisoccer.experiments.course import CourseParams, run_course

    if preset not in field_presets():
        raise typer.BadParameter(
            f"unknown field preset {preset!r} (known: {', '.join(field_presets())})",
            param_hint="--preset",
        )
    try:
        result = run_course(
            CourseParams(
                preset=preset,
                seconds=seconds,
                seed=seed,
                outlier_share=outliers,
                detector=detector,
                camera_source=camera,
                realism=realism,
            )
        )
    except (ConfigError, ValueError, ImportError) as err:
        raise typer.BadParameter(str(err)) from None
    if plot is not None:
        from omnisoccer.experiments.course_plot import plot_errors

        plot_errors(result, plot, title=f"{preset}, {seconds:.0f} s course, seed {seed}")
    if as_json:
        typer.echo(json.dumps(result.as_dict()))
        return
    from rich.console import Console
    from rich.table import Table

    seen = ("" if camera == "model" else f", camera {camera}") + f", {result.realism} world"
    table = Table(title=f"localization on {preset}: {seconds:.0f} s course, seed {seed}{seen}")
    for col in (
        "estimator",
        "RMSE (cm)",
        "heading RMSE (deg)",
        "max (cm)",
        "max outside collisions (cm)",
    ):
        first = col == "estimator"
        table.add_column(col, justify="left" if first else "right", no_wrap=first)
    for name, s in result.scores.items():
        table.add_row(
            name,
            f"{s.rmse_m * 100:.1f}",
            f"{s.heading_rmse_deg:.2f}",
            f"{s.max_error_m * 100:.1f}",
            f"{s.max_error_outside_collisions_m * 100:.1f}",
        )
    console = Console()
    console.print(table)
    console.print(
        f"kidnapped {result.kidnap_distance_m:.1f} m: "
        f"relocalized in {result.relocalization_s:.2f} s"
        f" | {result.outlier_frames} wrong camera frames ({outliers:.0%}): estimate moved at most "
        f"{result.outlier_shift_max_m * 100:.1f} cm | in collision {result.collisions_s:.1f} s, "
        f"drive wheels slipping {result.slip_share:.0%} of the time"
    )
