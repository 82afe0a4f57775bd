"""Colour lookup table: accuracy on unseen frames, save/load, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.sim.camera.materials import Material, material_to_class
from omnisoccer.sim.camera.scene import random_scene
from omnisoccer.sim.camera.training import default_colour_table, varied_options
from omnisoccer.vision.colour import (
    CELLS,
    ColourClass,
    ColourTable,
    ColourTableError,
    ImageError,
    check_image,
)


def test_default_table_classifies_unseen_frames(world) -> None:
    rng = np.random.default_rng(77)  # not the training seed
    table = default_colour_table()
    m2c = material_to_class()
    correct = total = 0
    per_class = {}
    for _ in range(4):
        scene = random_scene(world.geometry, rng)
        frame = world.renderer.render(scene, varied_options(rng), rng)
        labels = m2c[frame.labels]
        use = (frame.labels != Material.NONE) & (frame.labels != Material.OWN_BODY)
        got = table.classify(frame.image)
        correct += int((got[use] == labels[use]).sum())
        total += int(use.sum())
        for c in (ColourClass.GREEN, ColourClass.WHITE, ColourClass.ORANGE, ColourClass.BLACK):
            m = use & (labels == c)
            per_class.setdefault(c, []).append((got[m] == c).mean() if m.any() else np.nan)
    assert correct / total > 0.97
    for c, acc in per_class.items():
        assert np.nanmean(acc) > 0.9, c.name


def test_train_majority_and_fill() -> None:
    px = np.array([[250, 110, 20]] * 5 + [[40, 135, 55]] * 5 + [[40, 135, 55]], np.uint8)
    lab = np.array([3] * 5 + [1] * 5 + [2])
    t = ColourTable.train(px, lab, fill_radius=1.0)
    assert t.classify_pixels(np.array([[250, 110, 20]], np.uint8))[0] == 3
    assert t.classify_pixels(np.array([[40, 135, 55]], np.uint8))[0] == 1  # 5 of 6 > purity
    assert t.classify_pixels(np.array([[250, 118, 20]], np.uint8))[0] == 3  # one cell away
    assert t.classify_pixels(np.array([[128, 0, 255]], np.uint8))[0] == 0  # far: unknown


def test_save_load_round_trip(tmp_path) -> None:
    t = default_colour_table()
    path = tmp_path / "table.npz"
    t.save(path)
    back = ColourTable.load(path)
    assert np.array_equal(back.table, t.table) and back.names == t.names
    with pytest.raises(ColourTableError, match="no such colour table"):
        ColourTable.load(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ColourTableError, match="not a colour table"):
        ColourTable.load(tmp_path / "junk.npz")


@pytest.mark.parametrize(
    ("image", "match"),
    [
        (np.zeros((480, 640), np.uint8), "shape"),
        (np.zeros((480, 640, 4), np.uint8), "shape"),
        (np.zeros((480, 640, 3), np.float32), "dtype"),
        (np.full((480, 640, 3), np.nan), "NaN"),
        (np.zeros((0, 640, 3), np.uint8), "empty"),
        ([[1, 2, 3]], "numpy array"),
        (np.zeros((240, 320, 3), np.uint8), "does not match"),
    ],
    ids=["grey", "rgba", "float", "nan", "empty", "list", "wrong-size"],
)
def test_malformed_images_are_rejected(image, match) -> None:
    with pytest.raises(ImageError, match=match):
        check_image(image, (480, 640))


def test_bad_training_input() -> None:
    with pytest.raises(ColourTableError, match="uint8"):
        ColourTable.train(np.zeros((3, 3), float), [0, 1, 2])
    with pytest.raises(ColourTableError, match="labels"):
        ColourTable.train(np.zeros((3, 3), np.uint8), [0, 1])
    with pytest.raises(ColourTableError, match=r"0\.\.8"):
        ColourTable.train(np.zeros((2, 3), np.uint8), [0, 42])
    with pytest.raises(ColourTableError, match="uint8"):
        ColourTable(np.zeros(CELLS, np.int32))
