"""One report from every experiment's output folder: Markdown and HTML side by side.

Each experiment has a short section: what it measures, the paper's claim where there is one,
our figure, and its plot. The JSON files stay the source of truth; the report only formats them.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

SECTIONS = {
    "rotation": (
        "Rotations per minute (paper figure 5)",
        "Complete rotations per robot per minute in matches. The paper: one head 5, "
        "three heads 2 (about 60 % fewer).",
    ),
    "odometry": (
        "Odometry under slip (paper 6.1)",
        "Drift of drive-wheel against free-wheel encoders and of the differential "
        "against the direct method, over the distance driven.",
    ),
    "localization": (
        "Self-localization (paper 6.2)",
        "Odometry only, vision only and fused, with 20 % faulty vision fixes and a "
        "kidnapping, on the coloured-goal field and on today's line-only field.",
    ),
    "worldmodel": (
        "World model (paper 6.2.2)",
        "A single robot's ball and opponent errors against the fused model's.",
    ),
    "team": ("Team strength", "Goal difference per match between the robot types, 95 % CI."),
    "heads": (
        "Three heads against one",
        "omni3 against omni3-onehead, the same AI, over 20 ten-minute matches: omni3's goal "
        "difference (95 % CI), each type's goals and rotations per robot per minute.",
    ),
    "drill": (
        "Loose ball, empty goal: three kickers against one",
        "One robot alone from the same random starts (far from the ball, or 0.4-0.7 m from it "
        "with any heading), truth as belief: the share scored within 10 s, the median time to "
        "score, rotations per trial, and omni3's time minus one-head's where both scored.",
    ),
    "bench": ("Benchmarks", "Every benchmark's JSON (`make bench`)."),
}


def _rows(d: dict, prefix: str = "") -> list[tuple[str, str]]:
    rows = []
    for k, v in d.items():
        if isinstance(v, dict):
            rows += _rows(v, f"{prefix}{k}.")
        elif isinstance(v, list) and len(v) > 12:
            rows.append((f"{prefix}{k}", f"[{len(v)} values]"))
        else:
            rows.append((f"{prefix}{k}", json.dumps(v)))
    return rows


def build_report(folder: Path) -> tuple[Path, Path]:
    """Write ``folder/report.md`` and ``folder/report.html`` from the JSON and PNG files there."""
    md = ["# omnisoccer: the paper's experiments", ""]
    body = ["<h1>omnisoccer: the paper's experiments</h1>"]
    for name, (title, text) in SECTIONS.items():
        path = folder / f"{name}.json"
        if not path.exists():
            continue
        figures = json.loads(path.read_text())
        rows = _rows(figures)
        md += [f"## {title}", "", text, "", "| figure | value |", "|---|---|"]
        md += [f"| {k} | {v} |" for k, v in rows]
        body += [f"<h2>{html.escape(title)}</h2>", f"<p>{html.escape(text)}</p>", "<table>"]
        body += [f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in rows]
        body.append("</table>")
        png = folder / f"{name}.png"
        if png.exists():
            md += ["", f"![{title}]({png.name})"]
            body.append(f'<img src="{png.name}" alt="{html.escape(title)}" style="max-width:100%">')
        md.append("")
    md_path, html_path = folder / "report.md", folder / "report.html"
    md_path.write_text("\n".join(md) + "\n")
    style = "body{font-family:sans-serif;max-width:60em;margin:auto}td{padding:2px 8px}"
    html_path.write_text(
        f"<!doctype html><meta charset=utf-8><title>omnisoccer report</title>"
        f"<style>{style}</style>" + "\n".join(body) + "\n"
    )
    return md_path, html_path
