"""The robot-side loop: vision, localization, local world model, behaviour, control.

Agent
    RobotAgent, AgentParams, AgentControl (several agents' 200 Hz tick at once, in one
    process), TwistEstimator (n robots' own velocities), TwistRow (one robot's row of it)
Vision on the robot
    RobotVision, VisionConfig, VisionStats, VisionConfigError
"""

from omnisoccer.agent.agent import AgentControl, AgentParams, RobotAgent
from omnisoccer.agent.twist import TwistEstimator, TwistRow
from omnisoccer.agent.vision import RobotVision, VisionConfig, VisionConfigError, VisionStats

__all__ = [  # noqa: RUF022 - grouped by topic as STYLE.md asks, sorted within each group
    # agent
    "AgentControl",
    "AgentParams",
    "RobotAgent",
    "TwistEstimator",
    "TwistRow",
    # vision on the robot
    "RobotVision",
    "VisionConfig",
    "VisionConfigError",
    "VisionStats",
]
