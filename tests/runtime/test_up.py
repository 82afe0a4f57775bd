"""``omnisoccer up`` from the command line: Ctrl-C stops every process cleanly (exit code 0, no
orphans); a short match plays to the end with kicks (slow: the full 2-minute match; its goals are
chance)."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from omnisoccer.runtime.keys import HAL_KEY_ENV, TEAM_KEY_ENV

# A whole match as OS processes: `make test` runs these on their own, after the rest, so the
# processes get the CPU they are paced for (see the Makefile).
pytestmark = pytest.mark.serial


def _up(*args: str) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k not in (HAL_KEY_ENV, TEAM_KEY_ENV)}
    return subprocess.Popen(
        [sys.executable, "-m", "omnisoccer.cli", "up", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,  # its own process group, as a terminal would give it
    )


def _group_gone(pgid: int, timeout: float = 5.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def _summary(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


_POLICY = (
    ("--policy", "1=tests.envs.policies:forward") if importlib.util.find_spec("gymnasium") else ()
)


def test_ctrl_c_stops_every_process_cleanly() -> None:
    # robot 1 plays a scripted policy in its process (envs.policy), the others their stack
    p = _up("--minutes", "2", "--speed", "0.5", "--seed", "2", *_POLICY)
    lines = []
    assert p.stdout is not None
    for line in p.stdout:  # wait for the kick-off, then a few seconds of play
        lines.append(line)
        if line.startswith("kick-off"):
            break
    time.sleep(4.0)
    os.killpg(p.pid, signal.SIGINT)  # Ctrl-C: SIGINT to the whole group
    out, err = p.communicate(timeout=60)
    summary = _summary(out)
    assert p.returncode == 0, (summary, err[-2000:])
    assert summary["interrupted"] is True
    assert len(summary["exit_codes"]) == 11  # simulator, 2 stations, 8 robots
    assert all(c == 0 for c in summary["exit_codes"].values()), summary["exit_codes"]
    assert summary["killed"] == [] and summary["tracebacks"] == {}
    assert summary["policies"] == ({"1": [0, ""]} if _POLICY else {})  # it played, never failed
    # the warm-up covered the robots' kernels: nothing compiled after kick-off (a fresh
    # install stalled every robot for a minute when it did)
    assert summary["kernels_compiled_in_play"] == {}
    assert "Traceback" not in err
    assert _group_gone(p.pid), "processes of the match outlived `up`"
    # keys never on a command line or in the output
    assert TEAM_KEY_ENV not in out and HAL_KEY_ENV not in out


def _play(minutes: str, speed: str) -> dict:
    p = _up("--minutes", minutes, "--speed", speed, "--seed", "1", "--quiet")
    out, err = p.communicate(timeout=1200)
    summary = _summary(out)
    assert p.returncode == 0, err[-3000:]
    assert summary["ended"] and not summary["interrupted"]
    assert all(c == 0 for c in summary["exit_codes"].values())
    assert summary["tracebacks"] == {}
    # a rare path (a robot relocalizing twice) may still load a variant; no systematic misses
    assert all(n <= 2 for n in summary["kernels_compiled_in_play"].values())
    assert summary["worldstates_valid"] > 0 and summary["worldstates_invalid"] == 0
    assert _group_gone(p.pid)
    print(json.dumps({k: summary[k] for k in ("score", "t", "speed", "wall_s")}))
    return summary


@pytest.mark.slow
def test_up_plays_a_two_minute_match_to_the_end_with_kicks() -> None:
    summary = _play("2", "0.5")
    assert summary["t"] >= 120.0
    assert summary["kicks"] >= 2, (summary["kicks"], summary["score"])
