"""The ground-station loop: fusion of all robots' observations and the team AI.

GroundStation, StationParams (teammate time-out, role reset on departure), StationParamsError
"""

from omnisoccer.station.station import GroundStation, StationParams, StationParamsError

__all__ = ["GroundStation", "StationParams", "StationParamsError"]
