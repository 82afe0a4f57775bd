"""A per-direction radius-to-distance table: how MSL teams calibrate a real mirror.

For each of ``n`` directions (bearings, rad, RCS) the table holds the image radius (px) at which
floor points at a few ground distances (m; by default 0.5, 1, 2, 3, 4, 8 m) appear, and the
radius of the horizon (docs/references.md, "Omni-vision"). A radius is turned into a distance by
interpolating ``1/d`` (0 at the horizon) in radius with a monotone cubic (PCHIP, resampled once
onto a 0.25 px grid), then linearly between the two nearest directions.
The table can be built from the analytic camera model or from measured marks
(:meth:`RadialTable.from_samples`), so a real robot without an ``omnidir`` calibration works too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.vision.mirror import CameraError, OmniCamera

DEFAULT_DISTANCES = (0.5, 1.0, 2.0, 3.0, 4.0, 8.0)
_DENSE_CACHE: dict[int, tuple[RadialTable, NDArray, NDArray]] = {}


@dataclass(frozen=True)
class RadialTable:
    """Image radius per direction and ground distance.

    Attributes:
        bearings: (n,) directions (rad, RCS), increasing, covering the circle evenly.
        distances: (m,) ground distances (m), increasing.
        radii: (n, m) image radius (px from the centre) of the floor point at each distance.
        horizon_radii: (n,) image radius (px) of the horizon in each direction.
        cx, cy: image centre (px).
    """

    bearings: NDArray[np.float64]
    distances: NDArray[np.float64]
    radii: NDArray[np.float64]
    horizon_radii: NDArray[np.float64]
    cx: float
    cy: float

    @classmethod
    def from_samples(
        cls,
        bearings: ArrayLike,
        distances: ArrayLike,
        radii: ArrayLike,
        horizon_radii: ArrayLike,
        centre: tuple[float, float],
    ) -> RadialTable:
        """A table from measured marks; checks shapes and that radii grow with distance."""
        b = np.asarray(bearings, dtype=float)
        d = np.asarray(distances, dtype=float)
        r = np.asarray(radii, dtype=float)
        h = np.asarray(horizon_radii, dtype=float)
        if r.shape != (b.size, d.size) or h.shape != (b.size,):
            raise CameraError(
                f"RadialTable: radii {r.shape} / horizon {h.shape} do not match "
                f"{b.size} directions x {d.size} distances"
            )
        full = np.concatenate([r, h[:, None]], axis=1)
        if not np.all(np.isfinite(full)) or np.any(np.diff(full, axis=1) <= 0):
            raise CameraError("RadialTable: radii must be finite and grow with distance")
        return cls(b, d, r, h, float(centre[0]), float(centre[1]))

    def dense(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The resampled table: radius grid (px, step 0.25) and (n, grid) inverse distances."""
        key = id(self)
        hit = _DENSE_CACHE.get(key)
        if hit is not None and hit[0] is self:
            return hit[1], hit[2]
        from scipy.interpolate import PchipInterpolator

        grid = np.arange(0.0, float(self.horizon_radii.max()) + 1.0, 0.25)
        inv = np.concatenate([1.0 / self.distances, [0.0]])
        rows = []
        for xs, h in zip(self.radii, self.horizon_radii, strict=True):
            xr = np.concatenate([xs, [h]])
            f = PchipInterpolator(xr, inv, extrapolate=True)
            row = np.where(grid >= h, 0.0, f(np.minimum(grid, h)))
            rows.append(np.maximum(row, 0.0))
        dense = np.array(rows)
        _DENSE_CACHE[key] = (self, grid, dense)
        return grid, dense

    def distance(self, bearing: ArrayLike, radius: ArrayLike) -> NDArray[np.float64]:
        """Ground distance (m) of image radius ``radius`` (px) in direction ``bearing`` (rad).

        Radii at or beyond the horizon give ``inf``.
        """
        bq, rq = np.broadcast_arrays(np.asarray(bearing, float), np.asarray(radius, float))
        grid, dense = self.dense()
        n = self.bearings.size
        pos = np.mod(bq - self.bearings[0], 2 * np.pi) / (2 * np.pi / n)
        i0 = np.floor(pos).astype(int) % n
        i1 = (i0 + 1) % n
        w = pos - np.floor(pos)
        g = np.clip(rq / 0.25, 0, grid.size - 1.001)
        j = np.floor(g).astype(int)
        f = g - j

        def row(i: NDArray) -> NDArray:
            return (1 - f) * dense[i, j] + f * dense[i, j + 1]

        inv_d = (1 - w) * row(i0) + w * row(i1)
        with np.errstate(divide="ignore"):
            return np.where(inv_d > 1e-9, 1.0 / np.maximum(inv_d, 1e-12), np.inf)

    def pixel_distance(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """Ground distance (m) of the floor point seen at pixels (..., 2)."""
        p = np.asarray(pixels, dtype=float)
        du, dv = p[..., 0] - self.cx, p[..., 1] - self.cy
        bearing = np.arctan2(-du, -dv)  # image up is RCS +x, image left is RCS +y
        return self.distance(bearing, np.hypot(du, dv))


def radial_table(
    camera: OmniCamera, n_directions: int = 45, distances: ArrayLike = DEFAULT_DISTANCES
) -> RadialTable:
    """The table an ideal calibration of ``camera`` would give (radii from the model).

    Args:
        camera: the camera model.
        n_directions: number of evenly spaced bearings (teams use about 45).
        distances: ground distances (m) of the marks.
    """
    if n_directions < 4:
        raise CameraError(f"radial_table: n_directions = {n_directions}: need at least 4")
    b = np.arange(n_directions) * (2 * np.pi / n_directions)
    d = np.asarray(distances, dtype=float)
    pts = d[None, :, None] * np.stack([np.cos(b), np.sin(b)], -1)[:, None, :]
    px = camera.floor_to_pixels(pts)
    radii = camera.pixel_radius(px)
    # The horizon: a direction at zero depression (a very far floor point in the limit).
    dirs = np.stack([np.cos(b), np.sin(b), np.zeros_like(b)], -1)
    f1 = np.array([0.0, 0.0, camera.viewpoint_height])
    hz = camera.pixel_radius(camera.points_rcs_to_pixels(dirs + f1))
    return RadialTable.from_samples(b, d, radii, hz, (camera.cx, camera.cy))
