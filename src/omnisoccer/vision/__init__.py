"""Omni-vision as a robot runs it: mirror and camera model, colour table, image pipeline, the
filters that need the robot's pose, and the measured noise of what it reports.

The detection types it produces are the robot-side interface types in :mod:`omnisoccer.hal`.
The synthetic camera that renders frames from ground truth, the fast detection model and their
calibration belong to the simulator (:mod:`omnisoccer.sim.camera`).

Camera model
    OmniCamera, MirrorParams, hyperbolic_camera, load_camera, load_omnidir_calibration,
    save_omnidir_calibration, RadialTable, radial_table, CameraError
Pipeline
    ColourTable, ColourClass, VisionPipeline, PipelineParams, reject_outside_field,
    ImageError, ColourTableError, PoseError, TEAM_MARKERS
Noise
    NoiseCalibration, CalibrationError
Tools
    annotate, load_image, save_image
"""

from omnisoccer.vision.annotate import annotate, load_image, save_image
from omnisoccer.vision.colour import (
    TEAM_MARKERS,
    ColourClass,
    ColourTable,
    ColourTableError,
    ImageError,
)
from omnisoccer.vision.filters import PoseError, reject_outside_field
from omnisoccer.vision.mirror import (
    CameraError,
    MirrorParams,
    OmniCamera,
    hyperbolic_camera,
    load_camera,
    load_omnidir_calibration,
    save_omnidir_calibration,
)
from omnisoccer.vision.noise import CalibrationError, NoiseCalibration
from omnisoccer.vision.pipeline import PipelineParams, VisionPipeline
from omnisoccer.vision.radial import RadialTable, radial_table

__all__ = [  # noqa: RUF022 - grouped by topic as STYLE.md asks, sorted within each group
    # camera model
    "CameraError",
    "MirrorParams",
    "OmniCamera",
    "RadialTable",
    "hyperbolic_camera",
    "load_camera",
    "load_omnidir_calibration",
    "radial_table",
    "save_omnidir_calibration",
    # pipeline
    "TEAM_MARKERS",
    "ColourClass",
    "ColourTable",
    "ColourTableError",
    "ImageError",
    "PipelineParams",
    "PoseError",
    "VisionPipeline",
    "reject_outside_field",
    # noise
    "CalibrationError",
    "NoiseCalibration",
    # tools
    "annotate",
    "load_image",
    "save_image",
]
