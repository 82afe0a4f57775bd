"""Dropout drills for ``omnisoccer up --drill``: kill a robot and the away station mid-match,
restart the station, and measure how the team copes.

The drill, at simulation times read off the simulator's ``progress`` events:

1. at ``kill_robot_at`` the home station's attacker is SIGKILLed (a crash, not a stop);
2. at ``kill_station_at`` the away station is SIGKILLed; ``station_down_s`` later it is
   started again on the same port.

Measured from the processes' events, in simulation time (the wall-time figure beside it):
``reassign_s``, from the robot's death until the home station's roles no longer name it and
another robot is attacker; ``to_local_s``, per away robot, from the station's death until it
plans on its local world model; ``rejoin_s``, per away robot, from the restarted station's
``ready`` (its socket is open) until it plans on the fused model again. Wall time is mapped
to simulation time by interpolating the simulator's ``progress`` events (1 s of play apart).
"""

from __future__ import annotations

import bisect
import signal
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from omnisoccer.runtime.up import Launcher


@dataclass(frozen=True)
class Drill:
    """When to kill what (simulation s)."""

    kill_robot_at: float = 10.0
    kill_station_at: float = 20.0
    station_down_s: float = 5.0


@dataclass
class DrillMarks:
    """What the drill did, in wall time (``time.time()``, s)."""

    victim: int = -1
    robot_killed: float = float("nan")
    station_killed: float = float("nan")
    station_restarted: float = float("nan")
    killed: list[str] = field(default_factory=list)


async def run_drill(launcher: Launcher, drill: Drill, marks: DrillMarks) -> None:
    """Carry the drill out on a running match (returns after the station's restart)."""

    def at(t: float):
        return lambda: launcher.sim_time() >= t

    def attacker() -> str | None:
        """The home station's attacker (its newest roles), once the kill time has come."""
        if launcher.sim_time() < drill.kill_robot_at:
            return None
        evs = [e for e in launcher.children["station0"].events if e["event"] == "roles"]
        roles = evs[-1]["roles"] if evs else {}
        return next((r for r, role in roles.items() if role == "attacker"), None)

    # The victim is whoever is attacker at the kill time; should the station name none then
    # (its roles just reset, or it has no teammates yet), the first one it names afterwards.
    marks.victim = int(await launcher.wait_for(attacker, 3600, "a home attacker"))
    name = f"robot{marks.victim}"
    launcher.kill(name)
    marks.robot_killed = time.time()
    marks.killed.append(name)
    await launcher.wait_for(at(drill.kill_station_at), 3600, "the station kill time")
    launcher.kill("station1")
    marks.station_killed = time.time()
    marks.killed.append("station1")
    code = await launcher.wait_exit("station1", 10.0)
    if code != -signal.SIGKILL:
        raise RuntimeError(f"station1 did not die of SIGKILL (exit code {code})")
    t_back = drill.kill_station_at + drill.station_down_s
    await launcher.wait_for(at(t_back), 3600, "the station restart time")
    marks.station_restarted = time.time()
    await launcher.start_station(1)


class SimTimeline:
    """Wall time -> simulation time from the simulator's ``progress`` events."""

    def __init__(self, launcher: Launcher) -> None:
        evs = [e for e in launcher.children["simulator"].events if e["event"] == "progress"]
        self.wall = [e["wall"] for e in evs]
        self.t = [e["t"] for e in evs]

    def at(self, wall: float) -> float:
        """Simulation time (s) at wall time ``wall`` (interpolated; NaN without data)."""
        w, t = self.wall, self.t
        if len(w) < 2:
            return float("nan")
        k = min(max(bisect.bisect_left(w, wall), 1), len(w) - 1)
        return t[k - 1] + (wall - w[k - 1]) * (t[k] - t[k - 1]) / (w[k] - w[k - 1])


def _first_after(evs: list[dict[str, Any]], wall: float, pred) -> dict[str, Any] | None:
    for e in evs:
        if e["wall"] > wall and pred(e):
            return e
    return None


def measure_drill(launcher: Launcher, marks: DrillMarks) -> dict[str, Any]:
    """The drill's numbers (see the module docs); ``None`` where something never happened."""
    tl = SimTimeline(launcher)
    out: dict[str, Any] = {"victim": marks.victim}

    def evs(proc: str, kind: str) -> list[dict[str, Any]]:
        child = launcher.children.get(proc)
        return [] if child is None else [e for e in child.events if e["event"] == kind]

    def span(a: float, e: dict[str, Any] | None) -> tuple[float | None, float | None]:
        if e is None:
            return None, None
        return round(tl.at(e["wall"]) - tl.at(a), 3), round(e["wall"] - a, 3)

    victim = str(marks.victim)
    took = _first_after(
        evs("station0", "roles"),
        marks.robot_killed,
        lambda e: victim not in e["roles"] and "attacker" in e["roles"].values(),
    )
    out["reassign_s"], out["reassign_wall_s"] = span(marks.robot_killed, took)
    if took is not None:
        out["attacker_after"] = next(int(r) for r, v in took["roles"].items() if v == "attacker")
    n = launcher.settings.n_per_team
    readies = [e["wall"] for e in evs("station1", "ready") if e["wall"] > marks.station_restarted]
    ready = readies[0] if readies else marks.station_restarted  # the restarted station is up
    out["restart_wall_s"] = round(ready - marks.station_restarted, 3)
    local, back = [], []
    for robot in range(n, 2 * n):
        src = evs(f"robot{robot}", "source")
        went = _first_after(src, marks.station_killed, lambda e: e["source"] == "local")
        if went is not None and went["wall"] > marks.station_restarted:
            went = None
        local.append(span(marks.station_killed, went)[0])
        came = _first_after(src, ready, lambda e: e["source"] == "fused")
        back.append(span(ready, came)[0])
    out["to_local_s"], out["rejoin_s"] = local, back
    return out
