"""The deployment runtime: simulator, ground stations and robot agents as processes over UDP.

Services (one per process):
    SimulatorService, SimulatorSettings, StationService, StationSettings, RuntimeStation,
    RobotService, RobotSettings, build_agent
Launching:
    Launcher, UpSettings, run_up, up_async, LaunchError
Plumbing:
    EventLog, parse_event, Pacer, SimClock, TeamNetFaults, MatchKeys, generate_keys,
    key_from_env, child_env, TEAM_ADDRESSES
"""

from omnisoccer.runtime.clock import ClockError, Pacer, SimClock
from omnisoccer.runtime.events import EventLog, parse_event
from omnisoccer.runtime.keys import (
    HAL_KEY_ENV,
    TEAM_KEY_ENV,
    KeyConfigError,
    MatchKeys,
    child_env,
    generate_keys,
    key_from_env,
)
from omnisoccer.runtime.netfaults import TeamNetFaults
from omnisoccer.runtime.robot_service import RobotService, RobotSettings, build_agent
from omnisoccer.runtime.simulator_service import (
    TEAM_ADDRESSES,
    SimulatorService,
    SimulatorSettings,
)
from omnisoccer.runtime.station_service import RuntimeStation, StationService, StationSettings
from omnisoccer.runtime.up import Launcher, LaunchError, UpSettings, run_up, up_async

__all__ = [  # noqa: RUF022 - grouped by topic as STYLE.md asks
    # services
    "SimulatorService",
    "SimulatorSettings",
    "StationService",
    "StationSettings",
    "RuntimeStation",
    "RobotService",
    "RobotSettings",
    "build_agent",
    # launching
    "Launcher",
    "LaunchError",
    "UpSettings",
    "run_up",
    "up_async",
    # plumbing
    "EventLog",
    "parse_event",
    "Pacer",
    "SimClock",
    "ClockError",
    "TeamNetFaults",
    "MatchKeys",
    "KeyConfigError",
    "generate_keys",
    "key_from_env",
    "child_env",
    "HAL_KEY_ENV",
    "TEAM_KEY_ENV",
    "TEAM_ADDRESSES",
]
