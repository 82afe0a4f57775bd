"""``omnisoccer up --camera images:0,4``: the simulator renders one robot per team's images into
shared memory, those robots run their vision pipeline on them, every process exits 0 and no
segment is left behind; a bad camera source is refused as ``match`` refuses it."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from omnisoccer.runtime.cli import app
from omnisoccer.runtime.keys import HAL_KEY_ENV, TEAM_KEY_ENV


def _segments() -> set[str]:
    return {n for n in os.listdir("/dev/shm") if n.startswith("omnisoccer-frames-")}


@pytest.mark.serial  # a match as processes, timed against the clock (see test_up.py)
def test_up_with_images_for_one_robot_per_team() -> None:
    before = _segments()
    env = {k: v for k, v in os.environ.items() if k not in (HAL_KEY_ENV, TEAM_KEY_ENV)}
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "omnisoccer.cli",
            "up",
            "--camera",
            "images:0,4",
            "--minutes",
            "0.1",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    summary = json.loads(p.stdout.strip().splitlines()[-1])
    assert p.returncode == 0, p.stderr[-3000:]
    assert summary["ended"] and summary["tracebacks"] == {}
    assert all(c == 0 for c in summary["exit_codes"].values()), summary["exit_codes"]
    cam = summary["camera"]
    assert cam["image_robots"] == [0, 4] and cam["rendered"] > 0
    for name in ("robot0", "robot4"):
        robot = cam["robots"][name]
        assert robot["processed"] > 0 and robot["frames"] > 0, cam
        assert robot["rejected"] == {}, cam  # nothing torn, stale or forged on one host
    # the others stay on the detection model
    assert summary["hal"]["detections_sent"] > 0 and summary["hal"]["notices_sent"] > 0
    assert summary["kernels_compiled_in_play"] == {}
    assert cam["segments_left"] == 0 and _segments() <= before  # the simulator unlinked its own


@pytest.mark.parametrize(
    ("source", "says"),
    [
        ("picture", "expected 'model',"),
        ("images:9", "robot 9 not in 0..7"),
        ("images:0,0", "robot 0 named twice"),
    ],
    ids=["unknown_word", "no_such_robot", "twice"],
)
def test_up_refuses_a_bad_camera_source_before_starting(source: str, says: str) -> None:
    res = CliRunner().invoke(app, ["up", "--camera", source])
    assert res.exit_code == 2
    assert "--camera" in res.output and says in res.output
