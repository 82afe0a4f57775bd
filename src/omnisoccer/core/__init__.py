"""Core: geometry, typed configuration with named presets, field geometry, seeding.

Geometry
    wrap_pi, rotation, rot_fcs_to_rcs, Pose
Configuration
    FieldConfig, RobotConfig, SimConfig, CameraTiming, ConfigModel, ConfigError, load_field,
    load_robot, load_toml, load_preset, preset_names
Realism profiles (``core.realism``)
    RealismProfile, load_realism, realism_presets
Field
    FieldGeometry, kickoff_formation
Seeding
    make_rng, spawn_rngs, match_rngs, MatchRngs
Kernel arguments (``core.kernel_args``)
    kernel_array: one compiled variant per kernel, decoded (read-only) arrays included
"""

from omnisoccer.core.config import (
    CameraTiming,
    ConfigError,
    ConfigModel,
    FieldConfig,
    RobotConfig,
    SimConfig,
    field_presets,
    load_field,
    load_preset,
    load_robot,
    load_toml,
    preset_names,
    robot_presets,
)
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.formation import kickoff_formation
from omnisoccer.core.geometry import Pose, rot_fcs_to_rcs, rotation, wrap_pi
from omnisoccer.core.realism import RealismProfile, load_realism, realism_presets
from omnisoccer.core.seeding import MatchRngs, make_rng, match_rngs, spawn_rngs

__all__ = [  # noqa: RUF022 - grouped by topic (STYLE.md)
    # geometry
    "Pose",
    "rot_fcs_to_rcs",
    "rotation",
    "wrap_pi",
    # configuration
    "CameraTiming",
    "ConfigError",
    "ConfigModel",
    "FieldConfig",
    "RobotConfig",
    "SimConfig",
    "field_presets",
    "kickoff_formation",
    "load_field",
    "load_preset",
    "load_robot",
    "load_toml",
    "preset_names",
    "robot_presets",
    # realism profiles
    "RealismProfile",
    "load_realism",
    "realism_presets",
    # field
    "FieldGeometry",
    # seeding
    "MatchRngs",
    "make_rng",
    "match_rngs",
    "spawn_rngs",
]
