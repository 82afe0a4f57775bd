"""Core: geometry, typed configuration with named presets, field geometry, seeding.

Geometry
    wrap_pi, rotation, rot_fcs_to_rcs, Pose
Configuration
    FieldConfig, RobotConfig, SimConfig, ConfigError, load_field, load_robot, load_toml
Field
    FieldGeometry, kickoff_formation
Seeding
    make_rng, spawn_rngs
Kernel arguments (``core.kernel_args``)
    kernel_array: one compiled variant per kernel, decoded (read-only) arrays included
"""

from omnisoccer.core.config import (
    ConfigError,
    FieldConfig,
    RobotConfig,
    SimConfig,
    field_presets,
    load_field,
    load_robot,
    load_toml,
    robot_presets,
)
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.formation import kickoff_formation
from omnisoccer.core.geometry import Pose, rot_fcs_to_rcs, rotation, wrap_pi
from omnisoccer.core.seeding import make_rng, spawn_rngs

__all__ = [
    # configuration
    "ConfigError",
    "FieldConfig",
    # field
    "FieldGeometry",
    # geometry
    "Pose",
    "RobotConfig",
    "SimConfig",
    "field_presets",
    "kickoff_formation",
    "load_field",
    "load_robot",
    "load_toml",
    # seeding
    "make_rng",
    "robot_presets",
    "rot_fcs_to_rcs",
    "rotation",
    "spawn_rngs",
    "wrap_pi",
]
