"""Compiling every process's numerical kernels once, before ``omnisoccer up`` starts them.

The robot, station and simulator processes use numba kernels cached on disk. On a fresh install
the cache is empty, and a dozen processes starting at once would each compile every kernel on
two cores: long enough for the simulator to kick off before the robots are ready.
``omnisoccer up`` therefore first runs :func:`warm_up_match` in one process (the
``warm-up`` command): it runs each process's own warm-up, which fills the cache; the children
then load it in seconds. With a warm cache it takes a few seconds.
"""

from __future__ import annotations

import io
import time

from omnisoccer.core.config import load_field


def warm_up_match(
    field: str, home: str, away: str, robots_per_team: int | None = None
) -> dict[str, float]:
    """Run the simulator's, one robot of each team's and both stations' warm-ups in this
    process. Returns the wall seconds each took (``simulator``, ``robots``, ``stations``)."""
    from omnisoccer.runtime.events import EventLog
    from omnisoccer.runtime.robot_service import RobotSettings, warm_up
    from omnisoccer.runtime.simulator_service import SimulatorService, SimulatorSettings
    from omnisoccer.runtime.station_service import StationSettings, warm_up_station

    n = robots_per_team or load_field(field).robots_per_team
    match = {"field": field, "home": home, "away": away, "robots_per_team": robots_per_team}
    t0 = time.monotonic()
    quiet = EventLog("warm-up", io.StringIO())  # the services' own events are not wanted
    sim = SimulatorService(SimulatorSettings(**match), bytes(32), quiet)
    sim.warm_up()
    sim.sim.step_physics(sim.sim.steps_per_control)  # the traction kernel (a throw-away sim)
    t1 = time.monotonic()
    for robot in (0, n):  # one of each team: the two presets may differ
        warm_up(RobotSettings(robot=robot, sim_port=1, station_port=1, **match))  # never opened
    t2 = time.monotonic()
    for team in (0, 1):
        warm_up_station(StationSettings(team=team, **match))
    t3 = time.monotonic()
    took = {"simulator": t1 - t0, "robots": t2 - t1, "stations": t3 - t2}
    return {k: round(v, 2) for k, v in took.items()}
