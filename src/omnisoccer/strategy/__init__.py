"""Strategy: AI Core (fuzzy play state), Role Engine, Behaviour Engine, potential fields.

Entry points
    TeamBrain, BehaviourRunner, TeamRunner, MotionCommand, run_batch, BrainParams, StrategyError
Tuning (team presets, ``core/presets/team-<name>.toml``)
    TeamParams, load_team, team_presets
AI Core
    AiCore, AiCoreParams, PlayStateResult, ownership
Role Engine
    RoleEngine, RoleParams, ROLES, ROLE_TABLE, field_roles, role_positions
Behaviours
    BEHAVIOURS, Intent, BehaviourArgs, BehaviourParams, goal_aim
Trajectory
    plan, plan_arrays, FieldParams, PlanOutput, EscapeState
Frames
    Situation, to_attack, from_attack
"""

from omnisoccer.strategy.behaviours import (
    BEHAVIOURS,
    BehaviourArgs,
    BehaviourParams,
    Intent,
    goal_aim,
)
from omnisoccer.strategy.brain import BrainParams, TeamBrain, TeamParams, load_team, team_presets
from omnisoccer.strategy.playstate import AiCore, AiCoreParams, PlayStateResult, ownership
from omnisoccer.strategy.potential import EscapeState, FieldParams, PlanOutput, plan, plan_arrays
from omnisoccer.strategy.roles import (
    ROLE_TABLE,
    ROLES,
    RoleEngine,
    RoleParams,
    field_roles,
    role_positions,
)
from omnisoccer.strategy.runner import (
    BehaviourRunner,
    MotionCommand,
    StrategyError,
    TeamRunner,
    run_batch,
)
from omnisoccer.strategy.situation import Situation, from_attack, to_attack

__all__ = [  # noqa: RUF022 - grouped by topic (STYLE.md)
    # entry points
    "BehaviourRunner",
    "BrainParams",
    "MotionCommand",
    "StrategyError",
    "TeamBrain",
    "TeamRunner",
    "run_batch",
    # tuning
    "TeamParams",
    "load_team",
    "team_presets",
    # AI Core
    "AiCore",
    "AiCoreParams",
    "PlayStateResult",
    "ownership",
    # Role Engine
    "ROLES",
    "ROLE_TABLE",
    "RoleEngine",
    "RoleParams",
    "field_roles",
    "role_positions",
    # behaviours
    "BEHAVIOURS",
    "BehaviourArgs",
    "BehaviourParams",
    "Intent",
    "goal_aim",
    # trajectory
    "EscapeState",
    "FieldParams",
    "PlanOutput",
    "plan",
    "plan_arrays",
    # frames
    "Situation",
    "from_attack",
    "to_attack",
]
