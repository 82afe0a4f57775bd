"""The simulator: MuJoCo world, wheel traction and slip, sensors, kickers.

World
    build_mjcf, kickoff_formation
Physics and sensors
    Simulator, Truth, TractionState
"""

from omnisoccer.sim.formation import kickoff_formation
from omnisoccer.sim.simulator import Simulator, Truth
from omnisoccer.sim.traction import TractionState
from omnisoccer.sim.world import build_mjcf

__all__ = ["Simulator", "TractionState", "Truth", "build_mjcf", "kickoff_formation"]
