"""The simulator: MuJoCo world, wheel traction and slip, sensors, kickers, referee, and the
synthetic camera (:mod:`omnisoccer.sim.camera`).

World
    build_mjcf
Physics and sensors
    Simulator, Truth, TractionState
The robots' HAL and cameras
    SimHal, SimRobotHal (every robot's ``hal.Hal`` on one in-process simulator), CameraRig
The world of a realism profile (``sim.realism``)
    AsBuilt, as_built, simulator_in, CameraDistortion

The names load on first use, so ``omnisoccer.sim.camera`` can be imported without MuJoCo.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from omnisoccer.sim.cameras import CameraRig
    from omnisoccer.sim.hal import SimHal, SimRobotHal
    from omnisoccer.sim.realism import AsBuilt, CameraDistortion, as_built, simulator_in
    from omnisoccer.sim.simulator import Simulator, Truth
    from omnisoccer.sim.traction import TractionState
    from omnisoccer.sim.world import build_mjcf

_WHERE = {
    "AsBuilt": "omnisoccer.sim.realism",
    "CameraDistortion": "omnisoccer.sim.realism",
    "CameraRig": "omnisoccer.sim.cameras",
    "as_built": "omnisoccer.sim.realism",
    "simulator_in": "omnisoccer.sim.realism",
    "SimHal": "omnisoccer.sim.hal",
    "SimRobotHal": "omnisoccer.sim.hal",
    "Simulator": "omnisoccer.sim.simulator",
    "Truth": "omnisoccer.sim.simulator",
    "TractionState": "omnisoccer.sim.traction",
    "build_mjcf": "omnisoccer.sim.world",
}

__all__ = [
    "AsBuilt",
    "CameraDistortion",
    "CameraRig",
    "SimHal",
    "SimRobotHal",
    "Simulator",
    "TractionState",
    "Truth",
    "as_built",
    "build_mjcf",
    "simulator_in",
]


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'omnisoccer.sim' has no attribute {name!r}")
