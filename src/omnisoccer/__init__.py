"""omnisoccer: omnidirectional RoboCup Middle Size League robots and their team.

Subpackages (see docs/architecture.md):
    core      geometry, configuration, presets, field geometry, seeding
    robot     kinematics, DC motors, rigid-body dynamics, PID + scaling, kickers
    sim       MuJoCo world, wheel traction, sensors, the simulator loop
    hal       the hardware interface: sensor frames in, actuator commands out
"""

__version__ = "0.1.0"
