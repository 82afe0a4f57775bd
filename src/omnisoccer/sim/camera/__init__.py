"""The simulator's camera: what each robot's omni camera would see, made from ground truth.

Only the simulator, experiments and tests use it; a robot runs :mod:`omnisoccer.vision` on the
frames. Importing it does not load MuJoCo.

Scenes
    Scene, Clutter, make_clutter, random_scene, SceneError
Rendering
    OmniRenderer, RenderOptions, Frame, Material
Fast detection model
    DetectionModel, SyntheticDetector, DetectionNoise
Against truth
    truth_view, measure_calibration, run_crossval, default_colour_table, train_colour_table
"""

from omnisoccer.sim.camera.calibration import measure_calibration
from omnisoccer.sim.camera.crossval import run_crossval
from omnisoccer.sim.camera.evaluation import truth_view
from omnisoccer.sim.camera.materials import Material
from omnisoccer.sim.camera.model import DetectionModel
from omnisoccer.sim.camera.render import Frame, OmniRenderer, RenderOptions
from omnisoccer.sim.camera.scene import Clutter, Scene, SceneError, make_clutter, random_scene
from omnisoccer.sim.camera.synthetic import DetectionNoise, SyntheticDetector
from omnisoccer.sim.camera.training import default_colour_table, train_colour_table

__all__ = [  # noqa: RUF022 - grouped by topic as STYLE.md asks, sorted within each group
    # scenes
    "Clutter",
    "Scene",
    "SceneError",
    "make_clutter",
    "random_scene",
    # rendering
    "Frame",
    "Material",
    "OmniRenderer",
    "RenderOptions",
    # fast detection model
    "DetectionModel",
    "DetectionNoise",
    "SyntheticDetector",
    # against truth
    "default_colour_table",
    "measure_calibration",
    "run_crossval",
    "train_colour_table",
    "truth_view",
]
