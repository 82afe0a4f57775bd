"""One report from every experiment's output folder: Markdown and HTML side by side.

Each experiment has a short section: what it measures, the paper's claim where there is one,
our figure, and its plot; where an experiment ran in several realism profiles
(``NAME.json``, ``NAME-realistic.json``, each naming its ``"realism"``) their figures stand in
a column each. Every sweep in the folder (``NAME.sweep.json``, ``experiments.sweep_run``) gets
a section of its own. The JSON files stay the source of truth; the report only formats them.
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
    "half": (
        "Which half: a symmetric field",
        "On msl2024 (two white goals), a robot among four teammates whose estimate starts "
        "mirrored, right or lost: how many reach the right half within 3 s and how soon, "
        "mirrorings of a right estimate, runs ending in the wrong half.",
    ),
    "skill": (
        "A trained skill in matches",
        "omni3 against omni3, each seed with the shipped shooting skill (PPO, its gate: the "
        "finish of an attack) on every robot of one side and without it: per arm the goal "
        "difference (95 % CI), the paired difference, the skill's hand-overs per minute.",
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


#: Column order of the realism profiles; others follow by name.
PROFILE_ORDER = ("ideal", "realistic", "harsh")


def _runs(folder: Path, name: str) -> dict[str, tuple[dict, Path]]:
    """The results of experiment ``name`` in ``folder`` by realism profile: ``NAME.json`` and
    ``NAME-PROFILE.json``, each under the profile it names (a result without ``"realism"``
    predates the profiles and was measured in the ideal world)."""
    runs: dict[str, tuple[dict, Path]] = {}
    for path in [folder / f"{name}.json", *sorted(folder.glob(f"{name}-*.json"))]:
        if not path.is_file():
            continue
        figures = json.loads(path.read_text())
        profile = str(figures.pop("realism", None) or "ideal")
        runs[profile] = (figures, path.with_suffix(".png"))
    order = {p: i for i, p in enumerate(PROFILE_ORDER)}
    return dict(sorted(runs.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))


def _table(runs: dict[str, tuple[dict, Path]]) -> list[list[str]]:
    """Rows ``[figure, value per profile]`` over every figure of any profile ("" where a
    profile lacks it), in first-seen order."""
    values: dict[str, dict[str, str]] = {}
    for profile, (figures, _) in runs.items():
        for k, v in _rows(figures):
            values.setdefault(k, {})[profile] = v
    return [[k, *(row.get(p, "") for p in runs)] for k, row in values.items()]


def build_report(folder: Path) -> tuple[Path, Path]:
    """Write ``folder/report.md`` and ``folder/report.html`` from the JSON and PNG files there:
    a section per experiment, a column per realism profile measured, then every sweep
    (``NAME.sweep.json``)."""
    md = ["# omnisoccer: the paper's experiments", ""]
    body = ["<h1>omnisoccer: the paper's experiments</h1>"]
    for name, (title, text) in SECTIONS.items():
        runs = _runs(folder, name)
        if not runs:
            continue
        head = ["figure", *(f"value ({p})" for p in runs)] if len(runs) > 1 else ["figure", "value"]
        rows = _table(runs)
        if len(runs) == 1:
            text = f"{text} Realism profile: {next(iter(runs))}."
        md += [f"## {title}", "", text, ""]
        md += [f"| {' | '.join(head)} |", "|" + "---|" * len(head)]
        md += [f"| {' | '.join(r)} |" for r in rows]
        body += [f"<h2>{html.escape(title)}</h2>", f"<p>{html.escape(text)}</p>", "<table>"]
        body.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>")
        body += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows]
        body.append("</table>")
        for profile, (_, png) in runs.items():
            if png.exists():
                alt = title if len(runs) == 1 else f"{title}, {profile}"
                md += ["", f"![{alt}]({png.name})"]
                body.append(
                    f'<img src="{png.name}" alt="{html.escape(alt)}" style="max-width:100%">'
                )
        md.append("")
    for path in sorted(folder.glob("*.sweep.json")):
        sweep_md, sweep_html = _sweep_section(json.loads(path.read_text()), folder)
        md += sweep_md
        body += sweep_html
    md_path, html_path = folder / "report.md", folder / "report.html"
    md_path.write_text("\n".join(md) + "\n")
    style = (
        "body{font-family:sans-serif;max-width:60em;margin:auto}td,th{padding:2px 8px}"
        "th{text-align:left}"
    )
    html_path.write_text(
        f"<!doctype html><meta charset=utf-8><title>omnisoccer report</title>"
        f"<style>{style}</style>" + "\n".join(body) + "\n"
    )
    return md_path, html_path


def _cell(stat: dict) -> str:
    if stat["mean"] is None:
        return "-"
    if stat["ci95"] is None:
        return f"{stat['mean']:.3g} (n={stat['n']})"
    lo, hi = stat["ci95"]
    return f"{stat['mean']:.3g} [{lo:.3g}, {hi:.3g}]"


def _sweep_section(summary: dict, folder: Path) -> tuple[list[str], list[str]]:
    """A sweep's section: its grid point by measure (mean and 95 % interval) and its plot."""
    name = summary["sweep"]
    title = f"Sweep: {name}"
    fixed = ", ".join(f"{k}={v}" for k, v in summary["fixed"].items()) or "none"
    text = (
        f"{summary['description']} {summary['rows']} matches, seeds {summary['seeds']}; "
        f"fixed: {fixed}; code {summary['code']}; table {name}.csv. "
        "Each cell: the mean over seeds [95 % interval]."
    ).strip()
    if summary.get("failed"):
        text += f" {len(summary['failed'])} matches failed (see the table's error column)."
    params = list(summary["grid"])
    head = [*params, "matches", *summary["measures"]]
    rows = [
        [*(str(p["point"][k]) for k in params), str(p["matches"])]
        + [_cell(p["measures"][m]) for m in summary["measures"]]
        for p in summary["points"]
    ]
    md = [f"## {title}", "", text, "", f"| {' | '.join(head)} |", "|" + "---|" * len(head)]
    md += [f"| {' | '.join(r)} |" for r in rows]
    body = [f"<h2>{html.escape(title)}</h2>", f"<p>{html.escape(text)}</p>", "<table>"]
    body.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>")
    body += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows]
    body.append("</table>")
    if (folder / f"{name}.png").exists():
        md += ["", f"![{title}]({name}.png)"]
        body.append(f'<img src="{name}.png" alt="{html.escape(title)}" style="max-width:100%">')
    md.append("")
    return md, body
