"""The field painted once onto a fine grid, so a rendered frame is a table lookup per pixel.

Cells are ``resolution`` metres (1 cm by default) and cover the carpet up to the safety border;
a cell is a line cell exactly when :meth:`FieldGeometry.distance_to_lines` is at most half the
line width at its centre (computed only near the lines, found first by a coarse OpenCV sketch).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.config import FieldConfig
from omnisoccer.core.field import FieldGeometry
from omnisoccer.sim.camera.materials import Material


@dataclass(frozen=True)
class FieldRaster:
    """Material per cell: ``cells[iy, ix]`` covers ``x0 + ix*res .. +res``, same for y.

    Attributes:
        cells: (ny, nx) uint8 material ids (CARPET or LINE).
        x0, y0: FCS coordinates (m) of the grid's lower-left corner.
        resolution: cell size (m).
    """

    cells: NDArray[np.uint8]
    x0: float
    y0: float
    resolution: float


def build_field_raster(geometry: FieldGeometry, resolution: float = 0.01) -> FieldRaster:
    """Paint ``geometry``'s lines on a carpet that reaches its safety border."""
    border = geometry.config.border
    hx, hy = geometry.half_length + border, geometry.half_width + border
    nx, ny = int(np.ceil(2 * hx / resolution)), int(np.ceil(2 * hy / resolution))
    x0, y0 = -hx, -hy
    sketch = np.zeros((ny, nx), np.uint8)
    shift = 4
    scale = (1 << shift) / resolution

    def to_px(x: float, y: float) -> tuple[int, int]:
        return round((x - x0) * scale), round((y - y0) * scale)

    band = max(3, int(np.ceil(3 * geometry.config.line_width / resolution)))
    for (xa, ya), (xb, yb) in geometry.segments:
        cv2.line(sketch, to_px(xa, ya), to_px(xb, yb), 1, band, cv2.LINE_8, shift)
    for arc in geometry.arcs:
        axes = (round(arc.radius * scale),) * 2
        cv2.ellipse(
            sketch,
            to_px(arc.cx, arc.cy),
            axes,
            0.0,
            np.degrees(arc.start),
            np.degrees(arc.end),
            1,
            band,
            cv2.LINE_8,
            shift,
        )
    for mx, my in geometry.marks:
        cv2.circle(sketch, to_px(mx, my), int(0.1 * scale), 1, -1, cv2.LINE_8, shift)
    iy, ix = np.nonzero(sketch)
    centres = np.stack([x0 + (ix + 0.5) * resolution, y0 + (iy + 0.5) * resolution], axis=1)
    d = np.concatenate(
        [
            geometry.distance_to_lines(c)
            for c in np.array_split(centres, max(1, len(centres) // 20000))
        ]
    )
    cells = np.full((ny, nx), Material.CARPET, np.uint8)
    on = d <= geometry.config.line_width / 2
    cells[iy[on], ix[on]] = Material.LINE
    # Centre and penalty marks: discs of one line width's radius.
    mark_r = geometry.config.line_width
    for mx, my in geometry.marks:
        near = np.hypot(centres[:, 0] - mx, centres[:, 1] - my) <= mark_r
        cells[iy[near], ix[near]] = Material.LINE
    return FieldRaster(cells, x0, y0, resolution)


def pack_line_bits(raster: FieldRaster) -> NDArray[np.uint64]:
    """The raster's line cells as bits in 8 x 8 tiles, one uint64 word per tile: cell
    (row, col) is bit ``8 (row % 8) + col % 8`` of word ``[row // 8, col // 8]`` (about 1/64 of
    the raster's bytes, so it stays in a core's cache; see ``kernels.paint_floor``).

    Raises:
        ValueError: the raster holds other materials than carpet and line.
    """
    cells = raster.cells
    if not np.isin(cells, (Material.CARPET, Material.LINE)).all():
        raise ValueError("pack_line_bits: the raster holds materials other than CARPET and LINE")
    ny, nx = cells.shape
    nty, ntx = -(-ny // 8), -(-nx // 8)
    on = np.zeros((8 * nty, 8 * ntx), bool)
    on[:ny, :nx] = cells == Material.LINE
    tiles = on.reshape(nty, 8, ntx, 8).transpose(0, 2, 1, 3).reshape(nty, ntx, 64)
    weights = np.uint64(1) << np.arange(64, dtype=np.uint64)
    return np.bitwise_or.reduce(np.where(tiles, weights, np.uint64(0)), axis=2)


def cached_field_raster(geometry: FieldGeometry, resolution: float = 0.01) -> FieldRaster:
    """:func:`build_field_raster`, memoised per field configuration (the raster is read-only)."""
    return _cached(geometry.config, resolution)


@lru_cache(maxsize=4)
def _cached(config: FieldConfig, resolution: float) -> FieldRaster:
    raster = build_field_raster(FieldGeometry(config), resolution)
    raster.cells.setflags(write=False)
    return raster
