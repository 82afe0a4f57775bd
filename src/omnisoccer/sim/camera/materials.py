"""Materials the synthetic camera paints, their RGB colours, and the colour class each one is.

Material ids label every rendered pixel (ground truth for training the colour table and for
scoring the pipeline). Colour classes are what the vision pipeline knows; several materials
share a class (an orange shirt *is* orange).
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from omnisoccer.vision.colour import ColourClass


class Material(IntEnum):
    """What a rendered pixel shows."""

    NONE = 0  # outside the mirror
    CARPET = 1
    LINE = 2
    OUTSIDE_FLOOR = 3
    BALL = 4
    GOAL_YELLOW = 5
    GOAL_BLUE = 6
    GOAL_WHITE = 7
    GOAL_EXTERIOR = 8
    ROBOT = 9
    MARKER_MAGENTA = 10
    MARKER_CYAN = 11
    OWN_BODY = 12
    BACKGROUND = 13
    SHIRT_ORANGE = 14
    SHIRT_RED = 15
    SHIRT_GREY = 16
    SHIRT_WHITE = 17
    SHIRT_DARK = 18
    GOAL_NET = 19
    SKIN = 20
    TROUSERS = 21


# RGB (0-255) under the reference lighting.
PALETTE = {
    Material.NONE: (0, 0, 0),
    Material.CARPET: (40, 135, 55),
    Material.LINE: (235, 238, 235),
    Material.OUTSIDE_FLOOR: (125, 118, 105),
    Material.BALL: (250, 110, 20),
    Material.GOAL_YELLOW: (235, 205, 30),
    Material.GOAL_BLUE: (25, 60, 190),
    Material.GOAL_WHITE: (240, 240, 240),
    Material.GOAL_EXTERIOR: (95, 95, 100),
    Material.ROBOT: (22, 22, 24),
    Material.MARKER_MAGENTA: (215, 40, 175),
    Material.MARKER_CYAN: (40, 200, 215),
    Material.OWN_BODY: (60, 55, 50),
    Material.BACKGROUND: (105, 100, 118),  # hall walls and seats
    Material.SHIRT_ORANGE: (245, 115, 25),
    Material.SHIRT_RED: (190, 30, 35),
    Material.SHIRT_GREY: (110, 110, 110),
    Material.SHIRT_WHITE: (225, 225, 225),
    Material.SHIRT_DARK: (55, 45, 70),
    Material.GOAL_NET: (70, 72, 70),
    Material.SKIN: (205, 160, 130),
    Material.TROUSERS: (60, 60, 90),
}

MATERIAL_CLASS = {
    Material.CARPET: ColourClass.GREEN,
    Material.LINE: ColourClass.WHITE,
    Material.BALL: ColourClass.ORANGE,
    Material.SHIRT_ORANGE: ColourClass.ORANGE,
    Material.GOAL_YELLOW: ColourClass.YELLOW,
    Material.GOAL_BLUE: ColourClass.BLUE,
    Material.GOAL_WHITE: ColourClass.WHITE,
    Material.SHIRT_WHITE: ColourClass.WHITE,
    Material.ROBOT: ColourClass.BLACK,
    Material.MARKER_MAGENTA: ColourClass.MAGENTA,
    Material.MARKER_CYAN: ColourClass.CYAN,
}

SHIRT_MATERIAL = {
    "orange": Material.SHIRT_ORANGE,
    "red": Material.SHIRT_RED,
    "grey": Material.SHIRT_GREY,
    "white": Material.SHIRT_WHITE,
    "dark": Material.SHIRT_DARK,
}


def palette_lut() -> np.ndarray:
    """(256, 1, 3) uint8 table: material id -> RGB, for ``cv2.LUT``."""
    lut = np.zeros((256, 1, 3), np.uint8)
    for m, rgb in PALETTE.items():
        lut[int(m), 0] = rgb
    return lut


def material_to_class() -> np.ndarray:
    """(256,) uint8 table: material id -> colour class (UNKNOWN where a material has none)."""
    table = np.zeros(256, np.uint8)
    for m, c in MATERIAL_CLASS.items():
        table[int(m)] = int(c)
    return table
