"""The robot-side loop: localization, local world model, behaviour, control.

RobotAgent, AgentParams, TwistEstimator, AgentControl (several agents' control
tick at once, in one process)
"""

from omnisoccer.agent.agent import AgentControl, AgentParams, RobotAgent
from omnisoccer.agent.twist import TwistEstimator

__all__ = ["AgentControl", "AgentParams", "RobotAgent", "TwistEstimator"]
