"""The robot: kinematics, DC motors, rigid-body dynamics, PID control with scaling, kickers.

Kinematics
    WheelGeometry, wheel_speeds_from_twist, twist_from_wheel_speeds, twist_fcs_to_rcs,
    twist_rcs_to_fcs, wheel_speeds_from_twist_fcs, twist_fcs_from_wheel_speeds,
    diff_wheel_speeds, diff_twist
Motor and body
    DcMotor, BodyModel, LinearModel, state_space, steady_twist, derivatives, simulate
Control
    PoseController, scale_voltages, ScaledVoltages, ControlOutput
Kickers
    KickerLayout, KickChoice
"""

from omnisoccer.robot.control import ControlOutput, PoseController, ScaledVoltages, scale_voltages
from omnisoccer.robot.dynamics import (
    BodyModel,
    LinearModel,
    Trajectory,
    derivatives,
    simulate,
    state_space,
    steady_twist,
)
from omnisoccer.robot.kickers import KickChoice, KickerLayout
from omnisoccer.robot.kinematics import (
    WheelGeometry,
    diff_twist,
    diff_wheel_speeds,
    twist_fcs_from_wheel_speeds,
    twist_fcs_to_rcs,
    twist_from_wheel_speeds,
    twist_rcs_to_fcs,
    wheel_speeds_from_twist,
    wheel_speeds_from_twist_fcs,
)
from omnisoccer.robot.motor import DcMotor

__all__ = [
    # motor and body
    "BodyModel",
    # control
    "ControlOutput",
    "DcMotor",
    # kickers
    "KickChoice",
    "KickerLayout",
    "LinearModel",
    "PoseController",
    "ScaledVoltages",
    "Trajectory",
    # kinematics
    "WheelGeometry",
    "derivatives",
    "diff_twist",
    "diff_wheel_speeds",
    "scale_voltages",
    "simulate",
    "state_space",
    "steady_twist",
    "twist_fcs_from_wheel_speeds",
    "twist_fcs_to_rcs",
    "twist_from_wheel_speeds",
    "twist_rcs_to_fcs",
    "wheel_speeds_from_twist",
    "wheel_speeds_from_twist_fcs",
]
