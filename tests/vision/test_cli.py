"""``omnisoccer vision render`` and ``omnisoccer vision detect``."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from omnisoccer.cli import app


def test_render_then_detect(tmp_path) -> None:
    runner = CliRunner()
    frame, ann = tmp_path / "frame.png", tmp_path / "ann.png"
    res = runner.invoke(
        app,
        [
            "vision",
            "render",
            "--preset",
            "persia2003",
            "--out",
            str(frame),
            "--seed",
            "3",
            "--pose",
            "-2,1,0.5",
        ],
    )
    assert res.exit_code == 0, res.output
    assert frame.stat().st_size > 10_000
    res = runner.invoke(
        app, ["vision", "detect", str(frame), "--annotate", str(ann), "--pose", "-2,1,0.5"]
    )
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output[: res.output.rindex("}") + 1])
    assert len(summary["balls"]) >= 1 and summary["line_points"] > 50
    assert ann.stat().st_size > 10_000


def test_detect_bad_image(tmp_path) -> None:
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    res = CliRunner().invoke(app, ["vision", "detect", str(bad)])
    assert res.exit_code != 0
    assert "cannot decode" in str(res.exception)


def test_robustness_command_prints_the_table() -> None:
    from typer.testing import CliRunner

    from omnisoccer.sim.camera.cli import vision_app

    res = CliRunner().invoke(vision_app, ["robustness", "--scenes", "1", "--settle", "1"])
    assert res.exit_code == 0, res.output
    assert "false obstacles / frame" in res.output and "dark hall 0.5" in res.output
    bad = CliRunner().invoke(vision_app, ["robustness", "--scenes", "1", "--colours", "nope.npz"])
    assert bad.exit_code != 0 and "no such colour table" in bad.output
