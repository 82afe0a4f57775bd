"""The simulator: MuJoCo world, wheel traction and slip, sensors, kickers, referee, and the
synthetic camera (:mod:`omnisoccer.sim.camera`).

World
    build_mjcf
Physics and sensors
    Simulator, Truth, TractionState
The robots' HAL
    SimHal, SimRobotHal (every robot's ``hal.Hal`` on one in-process simulator)

The names load on first use, so ``omnisoccer.sim.camera`` can be imported without MuJoCo.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from omnisoccer.sim.hal import SimHal, SimRobotHal
    from omnisoccer.sim.simulator import Simulator, Truth
    from omnisoccer.sim.traction import TractionState
    from omnisoccer.sim.world import build_mjcf

_WHERE = {
    "SimHal": "omnisoccer.sim.hal",
    "SimRobotHal": "omnisoccer.sim.hal",
    "Simulator": "omnisoccer.sim.simulator",
    "Truth": "omnisoccer.sim.simulator",
    "TractionState": "omnisoccer.sim.traction",
    "build_mjcf": "omnisoccer.sim.world",
}

__all__ = ["SimHal", "SimRobotHal", "Simulator", "TractionState", "Truth", "build_mjcf"]


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'omnisoccer.sim' has no attribute {name!r}")
