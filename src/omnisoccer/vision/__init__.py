"""Omni-vision: mirror and camera model, synthetic omni camera, colour-table pipeline, fast
detection model.

Detections (the shared output types)
    BallDetection, GoalDetection, ObstacleDetection, Detections
Camera model
    OmniCamera, MirrorParams, hyperbolic_camera, load_camera, load_omnidir_calibration,
    save_omnidir_calibration, RadialTable, radial_table, CameraError
Scenes and rendering
    Scene, Clutter, make_clutter, random_scene, OmniRenderer, RenderOptions, Frame, Material
Pipeline
    ColourTable, ColourClass, VisionPipeline, PipelineParams, reject_outside_field,
    default_colour_table, ImageError
Detection model
    DetectionModel, NoiseCalibration, measure_calibration
Tools
    annotate, load_image, save_image, truth_view
"""

from omnisoccer.vision.annotate import annotate, load_image, save_image
from omnisoccer.vision.calibration import CalibrationError, NoiseCalibration, measure_calibration
from omnisoccer.vision.colour import ColourTable, ColourTableError, ImageError
from omnisoccer.vision.detections import (
    BallDetection,
    Detections,
    GoalDetection,
    ObstacleDetection,
)
from omnisoccer.vision.evaluation import truth_view
from omnisoccer.vision.filters import PoseError, reject_outside_field
from omnisoccer.vision.materials import ColourClass, Material
from omnisoccer.vision.mirror import (
    CameraError,
    MirrorParams,
    OmniCamera,
    hyperbolic_camera,
    load_camera,
    load_omnidir_calibration,
    save_omnidir_calibration,
)
from omnisoccer.vision.model import DetectionModel
from omnisoccer.vision.pipeline import PipelineParams, VisionPipeline
from omnisoccer.vision.radial import RadialTable, radial_table
from omnisoccer.vision.render import Frame, OmniRenderer, RenderOptions
from omnisoccer.vision.scene import Clutter, Scene, SceneError, make_clutter, random_scene
from omnisoccer.vision.training import default_colour_table

__all__ = [  # noqa: RUF022 - grouped by topic as STYLE.md asks, sorted within each group
    # detections
    "BallDetection",
    "Detections",
    "GoalDetection",
    "ObstacleDetection",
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
    # scenes and rendering
    "Clutter",
    "Frame",
    "Material",
    "OmniRenderer",
    "RenderOptions",
    "Scene",
    "SceneError",
    "make_clutter",
    "random_scene",
    # pipeline
    "ColourClass",
    "ColourTable",
    "ColourTableError",
    "ImageError",
    "PipelineParams",
    "PoseError",
    "VisionPipeline",
    "default_colour_table",
    "reject_outside_field",
    # detection model
    "CalibrationError",
    "DetectionModel",
    "NoiseCalibration",
    "measure_calibration",
    # tools
    "annotate",
    "load_image",
    "save_image",
    "truth_view",
]
