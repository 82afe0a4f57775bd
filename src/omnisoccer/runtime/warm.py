"""Compiling every process's numerical kernels once, before ``omnisoccer up`` starts them.

The robot, station and simulator processes use numba kernels cached on disk. On a fresh install
the cache is empty, and a dozen processes starting at once would each compile every kernel on
two cores: long enough for the simulator to kick off before the robots are ready.
``omnisoccer up`` therefore first runs :func:`warm_up_match` in one process (the
``warm-up`` command): it runs each process's own warm-up, which fills the cache; the children
then load it in seconds. With a warm cache it takes a few seconds.
"""

from __future__ import annotations

import dataclasses
import io
import time

import numpy as np

from omnisoccer.core.config import RobotConfig, load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import SensorFrame
from omnisoccer.localization.localizer import Localizer, LocalizerParams
from omnisoccer.sim.camera.synthetic import DetectionNoise, SyntheticDetector


def warm_up_match(
    field: str,
    home: str,
    away: str,
    robots_per_team: int | None = None,
    camera_source: str = "model",
) -> dict[str, float]:
    """Run the simulator's, one robot of each team's and both stations' warm-ups in this
    process; with images (``camera_source`` other than ``"model"``) the renderer's and one
    image robot's vision pipeline's too. Returns the wall seconds each took (``simulator``,
    ``robots``, ``stations``)."""
    from omnisoccer.hal.shared_frames import SIM_CAMERA
    from omnisoccer.runtime.events import EventLog
    from omnisoccer.runtime.robot_service import RobotService, RobotSettings, warm_up
    from omnisoccer.runtime.simulator_service import SimulatorService, SimulatorSettings
    from omnisoccer.runtime.station_service import StationSettings, warm_up_station

    n = robots_per_team or load_field(field).robots_per_team
    match = {"field": field, "home": home, "away": away, "robots_per_team": robots_per_team}
    t0 = time.monotonic()
    quiet = EventLog("warm-up", io.StringIO())  # the services' own events are not wanted
    sim = SimulatorService(
        SimulatorSettings(**match, camera_source=camera_source), bytes(32), quiet
    )
    sim.warm_up()  # with images: one render
    sim.sim.step_physics(sim.sim.steps_per_control)  # the physics-steps kernel (a throw-away sim)
    t1 = time.monotonic()
    for robot in (0, n):  # one of each team: the two presets may differ
        warm_up(RobotSettings(robot=robot, sim_port=1, station_port=1, **match))  # never opened
    if sim.image_robots:  # the pipeline on a rendered view (the kernels are the same for all)
        s = RobotSettings(robot=sim.image_robots[0], sim_port=1, station_port=1, camera=SIM_CAMERA)
        RobotService(dataclasses.replace(s, **match), bytes(32), bytes(32), quiet)._warm_vision()
    t2 = time.monotonic()
    for team in (0, 1):
        warm_up_station(StationSettings(team=team, **match))
    t3 = time.monotonic()
    took = {"simulator": t1 - t0, "robots": t2 - t1, "stations": t3 - t2}
    return {k: round(v, 2) for k, v in took.items()}


def warm_up_localizer(
    geometry: FieldGeometry, robot: RobotConfig, params: LocalizerParams | None = None
) -> None:
    """Load (or, in a fresh install, compile) the compiled kernels of every localization path
    with the argument types of play, on a throw-away
    :class:`~omnisoccer.localization.Localizer`.

    A robot process runs this before kick-off. Odometry and line matching run from the first
    frames, but a fix that passes the gate (the correction and the latency replay), goal
    triangulation, the covariance inflation after slip and relocalization (global hypotheses,
    carrying candidates by odometry) run only when play gets there, and a kernel compiled then
    stalls that robot for seconds. The inputs are read-only, as decoded messages are.

    Args:
        geometry: the field.
        robot: the robot preset (its encoder wheels).
        params: the settings the robot's own localizer uses (default: the defaults).
    """
    params = params or LocalizerParams()
    rng = np.random.default_rng(0)
    pose = np.array([-0.25 * geometry.half_length, 0.3 * geometry.half_width, 0.4])
    loc = Localizer(geometry, robot, rng, pose=pose, params=params)
    n = loc.odometry.wheels.n
    camera = SyntheticDetector(geometry, rng, DetectionNoise(goal_miss_prob=0.0))

    def frame(k: int) -> SensorFrame:
        ticks = np.zeros(n, dtype=np.int64)
        ticks.setflags(write=False)
        return SensorFrame(k * params.period_s, 0, ticks, ticks, np.ones(1, bool), -1)

    def seen(t: float, goals: bool) -> Detections:
        det = camera.detect(pose, t)
        det.line_points_rcs.setflags(write=False)
        return det if goals else Detections(t=t, line_points_rcs=det.line_points_rcs)

    k = 0
    for step in range(4):  # goals and lines: both fixes pass; then lost (lines, then both)
        for _ in range(8):
            k += 1
            loc.on_sensor_frame(frame(k))
        if step == 0:
            # Beside the one-call frame (localization.frame_fix): a frame older than the
            # history (the line fix on its own) and the goals alone (the filter's own update).
            loc.on_detections(seen(0.0, goals=True))
            goals = seen((k - 2) * params.period_s, goals=True).goals
            loc.on_detections(Detections(t=(k - 2) * params.period_s, goals=goals))
        if step == 2:
            loc.ekf.inflate(params.inflate_factor)
            loc.lost, loc._candidates = True, []
        loc.on_detections(seen((k - 2) * params.period_s, goals=step != 2))
