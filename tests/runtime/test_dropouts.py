"""``omnisoccer up --drill``: a 4 v 4 match as real processes over loopback UDP with 30% loss and
100 +- 50 ms delay on the team network; mid-match the home attacker is SIGKILLed and the away
station is SIGKILLed and restarted.

Asserted (simulation time): the match plays to the end (with kicks: in the slow 2-minute
version; goals there are chance, with the keepers saving about half the kicks on target a
2-minute match ends goalless about a quarter of the time); the dead robot's role is
taken over within 1 s; every away robot plans on its local world model within 0.5 s of the
station's death and on the fused model again after its restart; every world state the
stations sent to the RefBox validates against the league's schema; no other process crashes
(exit code 0 after SIGINT at the end, no tracebacks on stderr); `up` exits with 0.
"""

from __future__ import annotations

import json

import pytest

from tests.runtime.test_up import _group_gone, _summary, _up

# A whole match as OS processes: `make test` runs these on their own, after the rest, so the
# processes get the CPU they are paced for (see the Makefile).
pytestmark = pytest.mark.serial

FAULTS = ("--loss", "0.3", "--delay-ms", "100", "--jitter-ms", "50")


def _drill(
    minutes: float,
    speed: float,
    robot_at: float,
    station_at: float,
    down: float,
    log_dir,
    min_kicks: int,
) -> dict:
    p = _up(
        "--minutes",
        str(minutes),
        "--speed",
        str(speed),
        "--seed",
        "1",
        "--quiet",
        *FAULTS,
        "--drill",
        "--kill-robot-at",
        str(robot_at),
        "--kill-station-at",
        str(station_at),
        "--station-down",
        str(down),
        "--log-dir",
        str(log_dir),
    )
    out, err = p.communicate(timeout=1800)
    s = _summary(out)
    d = s["drill"]
    keys = ("score", "t", "speed", "wall_s", "kicks", "observations", "observations_sent")
    print(json.dumps({k: s[k] for k in keys}))
    print(json.dumps(d))
    assert p.returncode == 0, err[-3000:]
    assert _group_gone(p.pid)
    # only the drill's victims died; everyone else stopped cleanly
    victim = f"robot{d['victim']}"
    assert sorted(d["killed"]) == sorted([victim, "station1"])
    assert s["exit_codes"][victim] == -9
    others = {n: c for n, c in s["exit_codes"].items() if n != victim}
    assert all(c == 0 for c in others.values()), others  # station1: its restarted instance
    assert s["tracebacks"] == {} and s["killed"] == []
    assert "Traceback" not in err
    # the match
    assert s["ended"] and s["t"] >= minutes * 60
    assert s["kicks"] >= min_kicks, (s["kicks"], s["score"])
    # role reassignment, local models, rejoin
    assert d["attacker_after"] != d["victim"]
    assert d["reassign_s"] is not None and d["reassign_s"] <= 1.0, d
    assert None not in d["to_local_s"] and max(d["to_local_s"]) <= 0.5, d
    assert None not in d["rejoin_s"], d
    # the RefBox: both stations and the restarted one; world states all valid
    assert s["worldstates_valid"] > 0 and s["worldstates_invalid"] == 0
    # the faults were real: the home station got ~70% of what its robots sent
    got, sent = s["observations"]["station0"], s["observations_sent"][0]
    assert 0.6 < got / sent < 0.8, (got, sent)
    return s


def test_up_drill_over_faulty_udp_to_the_end(tmp_path) -> None:
    # Paced at 0.35x: with the rest of the suite on the other core the processes must keep up
    # with simulation time, or the measured reaction times grow with the lag (1.2 s seen at 0.5x
    # under overload).
    _drill(0.5, 0.35, 6.0, 18.0, 4.0, tmp_path, min_kicks=0)


@pytest.mark.slow
def test_up_drill_full_two_minute_match_with_kicks(tmp_path) -> None:
    _drill(2.0, 0.5, 30.0, 60.0, 10.0, tmp_path, min_kicks=2)
