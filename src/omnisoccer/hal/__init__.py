"""Hardware abstraction: sensor frames in, actuator commands out.

SensorFrame, ActuatorCommand
"""

from omnisoccer.hal.frames import ActuatorCommand, SensorFrame

__all__ = ["ActuatorCommand", "SensorFrame"]
