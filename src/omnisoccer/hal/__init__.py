"""Hardware abstraction: sensor frames in, actuator commands out.

Messages
    SensorFrame, ActuatorCommand
Backends
    HalServer, NetworkHal, HAL_SERVER_ID   (the simulator over the network)
    SerialBoard                            (a motor and kicker board on a serial line)
"""

from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.hal.network import HAL_SERVER_ID, HalServer, NetworkHal
from omnisoccer.hal.serial_board import SerialBoard

# Grouped in the docstring above; sorted here (ruff RUF022).
__all__ = [
    "HAL_SERVER_ID",
    "ActuatorCommand",
    "HalServer",
    "NetworkHal",
    "SensorFrame",
    "SerialBoard",
]
