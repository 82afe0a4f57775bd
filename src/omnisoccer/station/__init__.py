"""The ground-station loop: fusion of all robots' observations and the team AI.

GroundStation
"""

from omnisoccer.station.station import GroundStation

__all__ = ["GroundStation"]
