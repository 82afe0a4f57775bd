"""The robot-side loop: vision, localization, local world model, behaviour, control.

Agent
    RobotAgent, AgentParams, AgentControl (several agents' control tick at once, in one
    process), TwistEstimator
Vision on the robot
    RobotVision, VisionConfig, VisionStats, VisionConfigError
"""

from omnisoccer.agent.agent import AgentControl, AgentParams, RobotAgent
from omnisoccer.agent.twist import TwistEstimator
from omnisoccer.agent.vision import RobotVision, VisionConfig, VisionConfigError, VisionStats

__all__ = [  # noqa: RUF022 - grouped by topic as STYLE.md asks, sorted within each group
    # agent
    "AgentControl",
    "AgentParams",
    "RobotAgent",
    "TwistEstimator",
    # vision on the robot
    "RobotVision",
    "VisionConfig",
    "VisionConfigError",
    "VisionStats",
]
