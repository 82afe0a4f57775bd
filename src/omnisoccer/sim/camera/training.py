"""Training the colour table on rendered frames (whose every pixel's material is known).

The default table (:func:`default_colour_table`) is trained on frames of the default field and
camera under varied lighting (brightness 0.75-1.25, a colour cast up to 8 %), sensor noise and
blur, with spectators around the field; it is deterministic (seed 2003) and memoised. Where it
says "unknown", it is extended (:func:`robust_table_from_frames`) by a table trained on harder
frames (:func:`hard_options`: noise up to 12, blur up to 2 px) and made brightness-invariant
over 0.5-1.7 times the light (:meth:`ColourTable.train`'s ``brightness_factors``): what the
table knew stays as it was (except black that the extension knows is green: a robot's blurred
edge on the carpet), and it reads light it was never shown. Train and
save your own with ``omnisoccer vision train-colours``; for a real camera, label regions of real
images and call :meth:`ColourTable.train`.
"""

from __future__ import annotations

from collections.abc import Callable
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

#: Brightness factors the extension is made invariant over (see :meth:`ColourTable.train`).
BRIGHTNESS_FACTORS = (0.5, 0.6, 0.7, 0.85, 1.2, 1.4, 1.7)


def varied_options(rng: np.random.Generator) -> RenderOptions:
    """Random lighting, noise and blur, as seen across a day in a hall."""
    return RenderOptions(
        noise_sigma=float(rng.uniform(0.0, 5.0)),
        blur_sigma_px=float(rng.choice([0.0, 0.5, 0.8])),
        brightness=float(rng.uniform(0.75, 1.25)),
        colour_gain=tuple(float(g) for g in rng.uniform(0.92, 1.08, size=3)),
    )


def hard_options(rng: np.random.Generator) -> RenderOptions:
    """:func:`varied_options` with heavy sensor noise (up to 12) and blur (up to 2 px)."""
    return RenderOptions(
        noise_sigma=float(rng.uniform(0.0, 12.0)),
        blur_sigma_px=float(rng.choice([0.0, 0.5, 1.0, 1.5, 2.0])),
        brightness=float(rng.uniform(0.75, 1.25)),
        colour_gain=tuple(float(g) for g in rng.uniform(0.92, 1.08, size=3)),
    )


def training_frames(
    renderer: OmniRenderer,
    rng: np.random.Generator,
    n_frames: int = 10,
    options: Callable[[np.random.Generator], RenderOptions] = varied_options,
) -> list[Frame]:
    """``n_frames`` random scenes rendered under ``options`` (:func:`varied_options`)."""
    frames = []
    for _ in range(n_frames):
        scene = random_scene(renderer.geometry, rng, n_robots=int(rng.integers(3, 8)))
        frames.append(renderer.render(scene, options(rng), rng))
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
    robot's own body are not used.
    """
    m2c = material_to_class()
    px_all, lab_all = [], []
    for img, mat in zip(images, material_labels, strict=True):
        check_image(img, mat.shape, "table_from_frames image")
        flat = mat.ravel()
        for m in np.unique(flat):
            if m in (Material.NONE, Material.OWN_BODY):
                continue
            where = np.flatnonzero(flat == m)
            pick = rng.choice(where, size=min(samples_per_material, where.size), replace=False)
            px_all.append(img.reshape(-1, 3)[pick])
            lab_all.append(m2c[flat[pick]])
    return ColourTable.train(np.concatenate(px_all), np.concatenate(lab_all))


def robust_table_from_frames(
    images: list[NDArray[np.uint8]],
    material_labels: list[NDArray[np.uint8]],
    rng: np.random.Generator,
    samples_per_material: int = 4000,
) -> ColourTable:
    """:func:`table_from_frames`, brightness-invariant and wary of blends.

    Pixels where two materials meet are a blend of both once blurred (a robot's edge on the
    carpet is a bright green, a ball's a dark yellow): they are sampled apart, as many again
    per material, and labelled "unknown", except on the lines, which are all edge, and on the
    carpet, which meets the lines at every line. The table is made brightness-invariant over
    :data:`BRIGHTNESS_FACTORS` (white as trained; green and the unnamed colours only darker).
    """
    m2c = material_to_class()
    px_all, lab_all = [], []
    square = np.ones((3, 3), np.uint8)
    for img, mat in zip(images, material_labels, strict=True):
        check_image(img, mat.shape, "robust_table_from_frames image")
        inside = cv2.erode(mat, square) == cv2.dilate(mat, square)
        inside |= (mat == Material.LINE) | (mat == Material.CARPET)
        flat, edge = mat.ravel(), ~inside.ravel()
        for m in np.unique(flat):
            if m in (Material.NONE, Material.OWN_BODY):
                continue
            for on_edge in (False, True):
                where = np.flatnonzero((flat == m) & (edge == on_edge))
                if where.size == 0:
                    continue
                pick = rng.choice(where, size=min(samples_per_material, where.size), replace=False)
                px_all.append(img.reshape(-1, 3)[pick])
                lab_all.append(np.zeros(pick.size, np.uint8) if on_edge else m2c[flat[pick]])
    return ColourTable.train(
        np.concatenate(px_all),
        np.concatenate(lab_all),
        brightness_factors=BRIGHTNESS_FACTORS,
        fixed=(int(ColourClass.WHITE),),
        darker_only=(int(ColourClass.UNKNOWN), int(ColourClass.GREEN)),
    )


def train_colour_table(
    renderer: OmniRenderer,
    rng: np.random.Generator,
    n_frames: int = 10,
    n_hard_frames: int = 20,
) -> ColourTable:
    """A colour table trained on ``n_frames`` rendered frames of ``renderer``, extended where
    it says "unknown" by :func:`robust_table_from_frames` on ``n_hard_frames`` frames under
    :func:`hard_options` (none: no extension); what it calls black and the extension green
    is green."""
    frames = training_frames(renderer, rng, n_frames)
    base = table_from_frames([f.image for f in frames], [f.labels for f in frames], rng)
    if n_hard_frames <= 0:
        return base
    hard = training_frames(renderer, rng, n_hard_frames, hard_options)
    extra = robust_table_from_frames([f.image for f in hard], [f.labels for f in hard], rng)
    return base.extended(extra, overrule=((int(ColourClass.BLACK), int(ColourClass.GREEN)),))


@lru_cache(maxsize=2)
def default_colour_table(field: str = "persia2003", camera: str = "omni3") -> ColourTable:
    """The colour table trained on the default synthetic world (seed 2003, memoised)."""
    geometry = FieldGeometry(load_field(field))
    rng = np.random.default_rng(2003)
    renderer = OmniRenderer(load_camera(camera), geometry, make_clutter(geometry, rng))
    return train_colour_table(renderer, rng)
