"""Self-localization: odometry (differential, direct), goal triangulation, field-line matching,
global relocalization, and the fusion filter that ties them together.

Component
    Localizer, LocalizerParams, LocalizationEstimate, VisionReport, warm_up_kernels
Odometry
    Odometry, EncoderWheels, OdometryState, OdometryStep, direct_step, differential_step,
    initial_state
Vision fixes
    triangulate, triangulate_goals, TriangulationFix, DistanceMap, distance_map_for,
    match_lines, LineMatch, LineMatchParams
Relocalization
    global_hypotheses, mirror_pose, RelocalizationParams
Fusion
    PoseEkf, EkfParams, UpdateResult
Synthetic sensors and the course
    SyntheticDetector, DetectionNoise, CourseParams, CourseResult, run_course
Errors
    LocalizationInputError
"""

from omnisoccer.localization.course import CourseParams, CourseResult, run_course
from omnisoccer.localization.fusion import EkfParams, PoseEkf, UpdateResult
from omnisoccer.localization.line_matching import (
    DistanceMap,
    LineMatch,
    LineMatchParams,
    distance_map_for,
    match_lines,
)
from omnisoccer.localization.localizer import (
    LocalizationEstimate,
    Localizer,
    LocalizerParams,
    VisionReport,
    warm_up_kernels,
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
from omnisoccer.localization.relocalization import (
    RelocalizationParams,
    global_hypotheses,
    mirror_pose,
)
from omnisoccer.localization.synthetic import DetectionNoise, SyntheticDetector
from omnisoccer.localization.triangulation import TriangulationFix, triangulate, triangulate_goals
from omnisoccer.localization.validation import LocalizationInputError

__all__ = [  # noqa: RUF022 - grouped by topic as STYLE.md asks, sorted within each group
    # component
    "LocalizationEstimate",
    "Localizer",
    "LocalizerParams",
    "VisionReport",
    "warm_up_kernels",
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
    # fusion
    "EkfParams",
    "PoseEkf",
    "UpdateResult",
    # synthetic sensors and the course
    "CourseParams",
    "CourseResult",
    "DetectionNoise",
    "SyntheticDetector",
    "run_course",
    # errors
    "LocalizationInputError",
]
