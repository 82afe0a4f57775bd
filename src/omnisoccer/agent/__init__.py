"""The robot-side loop: localization, local world model, behaviour, control.

RobotAgent, AgentParams, TwistEstimator
"""

from omnisoccer.agent.agent import AgentParams, RobotAgent
from omnisoccer.agent.twist import TwistEstimator

__all__ = ["AgentParams", "RobotAgent", "TwistEstimator"]
