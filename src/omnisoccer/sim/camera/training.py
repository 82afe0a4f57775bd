"""Training the colour table on rendered frames (whose every pixel's material is known).

The default table (:func:`default_colour_table`) is trained on frames of the default field and
camera under varied lighting (brightness 0.75-1.25, a colour cast up to 8 %), sensor noise (up
to 12) and blur (up to 2 px), with spectators around the field, and made brightness-invariant
over 0.5-1.7 times the light (:meth:`ColourTable.train`'s ``brightness_factors``: white as
trained, green and the unnamed colours only darker); it is deterministic (seed 2003) and
memoised. Train and
save your own with ``omnisoccer vision train-colours``; for a real camera, label regions of real
images and call :meth:`ColourTable.train`.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.sim.camera.materials import Material, material_to_class
from omnisoccer.sim.camera.render import Frame, OmniRenderer, RenderOptions
from omnisoccer.sim.camera.scene import make_clutter, random_scene
from omnisoccer.vision.colour import ColourClass, ColourTable, check_image
from omnisoccer.vision.mirror import load_camera

#: Brightness factors the default table is made invariant over (see :meth:`ColourTable.train`).
BRIGHTNESS_FACTORS = (0.5, 0.6, 0.7, 0.85, 1.2, 1.4, 1.7)


def varied_options(rng: np.random.Generator) -> RenderOptions:
    """Random lighting, noise and blur, as seen across a day in a hall."""
    return RenderOptions(
        noise_sigma=float(rng.uniform(0.0, 12.0)),
        blur_sigma_px=float(rng.choice([0.0, 0.5, 1.0, 1.5, 2.0])),
        brightness=float(rng.uniform(0.75, 1.25)),
        colour_gain=tuple(float(g) for g in rng.uniform(0.92, 1.08, size=3)),
    )


def training_frames(
    renderer: OmniRenderer, rng: np.random.Generator, n_frames: int = 10
) -> list[Frame]:
    """``n_frames`` random scenes rendered under :func:`varied_options`."""
    frames = []
    for _ in range(n_frames):
        scene = random_scene(renderer.geometry, rng, n_robots=int(rng.integers(3, 8)))
        frames.append(renderer.render(scene, varied_options(rng), rng))
    return frames


def table_from_frames(
    images: list[NDArray[np.uint8]],
    material_labels: list[NDArray[np.uint8]],
    rng: np.random.Generator,
    samples_per_material: int = 4000,
) -> ColourTable:
    """A colour table trained on rendered frames, each pixel labelled by its material's colour
    class.

    Up to ``samples_per_material`` pixels of each material per frame (so a ball of a few
    hundred pixels counts as much as the carpet). Pixels outside the mirror and on the
    robot's own body are not used, nor pixels where two materials meet (a blurred edge is a
    blend of both: a robot's edge on the carpet must not teach the table that a bright green
    is black), except on the lines, which are all edge.
    """
    m2c = material_to_class()
    px_all, lab_all = [], []
    square = np.ones((3, 3), np.uint8)
    for img, mat in zip(images, material_labels, strict=True):
        check_image(img, mat.shape, "table_from_frames image")
        inside = (cv2.erode(mat, square) == cv2.dilate(mat, square)) | (mat == Material.LINE)
        flat = np.where(inside, mat, Material.NONE).ravel()
        for m in np.unique(flat):
            if m in (Material.NONE, Material.OWN_BODY):
                continue
            where = np.flatnonzero(flat == m)
            pick = rng.choice(where, size=min(samples_per_material, where.size), replace=False)
            px_all.append(img.reshape(-1, 3)[pick])
            lab_all.append(m2c[flat[pick]])
    return ColourTable.train(
        np.concatenate(px_all),
        np.concatenate(lab_all),
        brightness_factors=BRIGHTNESS_FACTORS,
        fixed=(int(ColourClass.WHITE),),
        darker_only=(int(ColourClass.UNKNOWN), int(ColourClass.GREEN)),
    )


def train_colour_table(
    renderer: OmniRenderer, rng: np.random.Generator, n_frames: int = 10
) -> ColourTable:
    """A colour table trained on ``n_frames`` rendered frames of ``renderer``."""
    frames = training_frames(renderer, rng, n_frames)
    return table_from_frames([f.image for f in frames], [f.labels for f in frames], rng)


@lru_cache(maxsize=2)
def default_colour_table(field: str = "persia2003", camera: str = "omni3") -> ColourTable:
    """The colour table trained on the default synthetic world (seed 2003, memoised)."""
    geometry = FieldGeometry(load_field(field))
    rng = np.random.default_rng(2003)
    renderer = OmniRenderer(load_camera(camera), geometry, make_clutter(geometry, rng))
    return train_colour_table(renderer, rng)
