"""Self-localization: odometry (differential, direct), goal triangulation, field-line matching,
global relocalization, and the fusion filter that ties them together.

Component
    Localizer, LocalizerParams, LocalizationEstimate, VisionReport
Odometry
    Odometry, EncoderWheels, OdometryState, OdometryStep, direct_step, differential_step,
    initial_state
Vision fixes
    triangulate, triangulate_goals, TriangulationFix, DistanceMap, distance_map_for,
    match_lines, LineMatch, LineMatchParams
Relocalization
    global_hypotheses, mirror_pose, RelocalizationParams
Pose filter
    PoseEkf, EkfParams, UpdateResult
Line-point noise
    line_point_sigma, line_point_weights
Errors
    LocalizationInputError
"""

from omnisoccer.localization.line_matching import (
    DistanceMap,
    LineMatch,
    LineMatchParams,
    distance_map_for,
    match_lines,
)
from omnisoccer.localization.line_noise import line_point_sigma, line_point_weights
from omnisoccer.localization.localizer import (
    LocalizationEstimate,
    Localizer,
    LocalizerParams,
    VisionReport,
)
from omnisoccer.localization.odometry import (
    EncoderWheels,
    Odometry,
    OdometryState,
    OdometryStep,
    differential_step,
    direct_step,
    initial_state,
)
from omnisoccer.localization.pose_filter import EkfParams, PoseEkf, UpdateResult
from omnisoccer.localization.relocalization import (
    RelocalizationParams,
    global_hypotheses,
    mirror_pose,
)
from omnisoccer.localization.triangulation import TriangulationFix, triangulate, triangulate_goals
from omnisoccer.localization.validation import LocalizationInputError

__all__ = [  # noqa: RUF022 - grouped by topic as STYLE.md asks, sorted within each group
    # component
    "LocalizationEstimate",
    "Localizer",
    "LocalizerParams",
    "VisionReport",
    # odometry
    "EncoderWheels",
    "Odometry",
    "OdometryState",
    "OdometryStep",
    "differential_step",
    "direct_step",
    "initial_state",
    # vision fixes
    "DistanceMap",
    "LineMatch",
    "LineMatchParams",
    "TriangulationFix",
    "distance_map_for",
    "match_lines",
    "triangulate",
    "triangulate_goals",
    # relocalization
    "RelocalizationParams",
    "global_hypotheses",
    "mirror_pose",
    # pose filter
    "EkfParams",
    "PoseEkf",
    "UpdateResult",
    # line-point noise
    "line_point_sigma",
    "line_point_weights",
    # errors
    "LocalizationInputError",
]
