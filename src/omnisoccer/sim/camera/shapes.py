"""Ray intersections with the few shapes the field holds, vectorised over many rays.

Every function takes one ray origin ``origin`` (3,) and directions ``d`` (..., 3) (unit or not;
distances ``t`` are in units of ``|d|``) and returns ``t`` (...,) of the first hit in front of the
origin, ``inf`` where the ray misses. Frame: whatever frame origin and shape share (FCS here).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

INF = np.float32(np.inf)


def ray_sphere(origin: NDArray, d: NDArray, centre: NDArray, radius: float) -> NDArray:
    """First hit of rays with a sphere of ``radius`` (m) at ``centre`` (3,)."""
    oc = origin - centre
    a = np.einsum("...k,...k->...", d, d)
    b = d @ oc
    c = float(oc @ oc) - radius * radius
    disc = b * b - a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / a
    return np.where((disc >= 0) & (t > 0), t, INF)


def ray_sphere_normal_z(
    origin: NDArray, d: NDArray, centre: NDArray, t: NDArray, radius: float
) -> NDArray:
    """Vertical component of the sphere's outward normal at the hit points (for shading)."""
    z = origin[2] + t * d[..., 2]
    return np.clip((z - centre[2]) / radius, -1.0, 1.0)


def ray_vertical_cylinder(
    origin: NDArray, d: NDArray, cx: float, cy: float, radius: float, z0: float, z1: float
) -> tuple[NDArray, NDArray]:
    """First hit with a closed vertical cylinder (axis at ``cx, cy``; ``z0 <= z <= z1``, m).

    Returns:
        ``t`` (...,) and ``z`` (...,) the hit height (m), NaN where missed.
    """
    ox, oy = origin[0] - cx, origin[1] - cy
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    a = dx * dx + dy * dy
    b = dx * ox + dy * oy
    c = ox * ox + oy * oy - radius * radius
    disc = b * b - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(disc)) / a
        z = origin[2] + t * dz
        side = (disc >= 0) & (t > 0) & (z >= z0) & (z <= z1)
        t = np.where(side, t, INF)
        for zc in (z0, z1):  # caps: visible from above the top or below the bottom
            if (zc == z1 and origin[2] > z1) or (zc == z0 and origin[2] < z0):
                tc = (zc - origin[2]) / dz
                hx, hy = ox + tc * dx, oy + tc * dy
                cap = (tc > 0) & (hx * hx + hy * hy <= radius * radius) & (tc < t)
                t = np.where(cap, tc, t)
                z = np.where(cap, zc, z)
    return t, np.where(np.isfinite(t), z, np.nan)


def ray_box(origin: NDArray, d: NDArray, lo: NDArray, hi: NDArray) -> tuple[NDArray, NDArray]:
    """First hit with an axis-aligned box ``lo <= p <= hi`` (3,) from outside.

    Returns:
        ``t`` (...,) and ``axis`` (...,) int8: the axis (0 x, 1 y, 2 z) of the entry face.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t0 = (lo - origin) * inv
        t1 = (hi - origin) * inv
    tmin = np.fmin(t0, t1)
    tmax = np.fmax(t0, t1)
    t_near = tmin.max(axis=-1)
    t_far = tmax.min(axis=-1)
    axis = tmin.argmax(axis=-1).astype(np.int8)
    hit = (t_near <= t_far) & (t_near > 0)
    return np.where(hit, t_near, INF), axis
