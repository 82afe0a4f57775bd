"""Compiled inner loops of the synthetic camera (numba): painting rendered frames, and the
fast detection model's visibility and line-point sampling.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.sim.camera.kernels_reference``.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from omnisoccer.vision.kernels import interp_scalar


@numba.njit(cache=True, nogil=True)
def paint_floor(
    labels_flat: NDArray[np.uint8],
    pixel_idx: NDArray[np.int64],
    floor_x: NDArray[np.float32],
    floor_y: NDArray[np.float32],
    cells: NDArray[np.uint8],
    a: float,
    b: float,
    c: float,
    d: float,
    e: float,
    f: float,
    outside: int,
) -> None:
    """Write the raster cell under each floor pixel into ``labels_flat`` (in place).

    Cell coordinates are the affine map ``col = a + b x + c y``, ``row = d + e x + f y`` of the
    pixel's floor point (x, y); cells off the raster get ``outside``.
    """
    ny, nx = cells.shape
    for k in range(pixel_idx.size):
        px, py = floor_x[k], floor_y[k]
        col = a + b * px + c * py
        row = d + e * px + f * py
        if col >= 0 and row >= 0 and col < nx and row < ny:
            labels_flat[pixel_idx[k]] = cells[int(row), int(col)]
        else:
            labels_flat[pixel_idx[k]] = outside


@numba.njit(cache=True, nogil=True)
def paint_people(
    labels_flat: NDArray[np.uint8],
    depth_flat: NDArray[np.float32],
    rays_flat: NDArray[np.float32],
    polar_idx: NDArray[np.int64],
    polar_start: NDArray[np.int64],
    people: NDArray[np.float64],
    shirts: NDArray[np.uint8],
    pose: NDArray[np.float64],
    origin_z: float,
    trousers: int,
    skin: int,
    margin: float,
) -> None:
    """Spectators as vertical cylinders, painted with a depth test (in place).

    Args:
        labels_flat, depth_flat: (H * W,) material ids and ray distances (m) so far.
        rays_flat: (H * W, 3) unit rays (RCS, z up).
        polar_idx, polar_start: pixels sorted by azimuth bin and each bin's start (n_bins + 1).
        people: (P, 4) ``x, y, radius, height`` (m, FCS).
        shirts: (P,) shirt material ids.
        pose: (3,) camera robot pose (m, rad, FCS).
        origin_z: viewpoint height (m).
        trousers, skin: material ids of legs (below half height) and head (above 85 %).
        margin: extra half-width (rad) of each person's wedge of azimuths.
    """
    n_bins = polar_start.size - 1
    scale = n_bins / (2 * np.pi)
    cx, cy, th = pose[0], pose[1], pose[2]
    c, s = np.cos(th), np.sin(th)
    for k in range(people.shape[0]):
        px, py, rad, tall = people[k, 0], people[k, 1], people[k, 2], people[k, 3]
        relx, rely = px - cx, py - cy
        dist = np.hypot(relx, rely)
        bearing = np.arctan2(rely, relx) - th
        half = np.arcsin(min(rad / max(dist, 1e-6), 1.0)) + margin
        b0 = int(np.floor((bearing - half + np.pi) * scale))
        b1 = int(np.floor((bearing + half + np.pi) * scale)) + 1
        if b1 - b0 >= n_bins:
            b0, b1 = 0, n_bins
        ox, oy = cx - px, cy - py
        for bb in range(b0, b1):
            b = bb % n_bins
            for q in range(polar_start[b], polar_start[b + 1]):
                idx = polar_idx[q]
                d0, d1, dz = rays_flat[idx, 0], rays_flat[idx, 1], rays_flat[idx, 2]
                dx = c * d0 - s * d1
                dy = s * d0 + c * d1
                a = dx * dx + dy * dy
                if a <= 1e-12:
                    continue
                bq = dx * ox + dy * oy
                disc = bq * bq - a * (ox * ox + oy * oy - rad * rad)
                if disc < 0:
                    continue
                t = (-bq - np.sqrt(disc)) / a
                if t <= 0 or t >= depth_flat[idx]:
                    continue
                z = origin_z + t * dz
                if z < 0 or z > tall:
                    continue
                depth_flat[idx] = t
                zr = z / tall
                labels_flat[idx] = trousers if zr < 0.5 else (shirts[k] if zr < 0.85 else skin)


@numba.njit(cache=True, nogil=True)
def visible_floor_points(
    points_fcs: NDArray[np.float64],
    camera_pose: NDArray[np.float64],
    range_min: float,
    range_max: float,
    robots_xy: NDArray[np.float64],
    robot_radius: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Floor points (FCS, (k, 2), m) seen from ``camera_pose`` ``[x, y, theta]``, in RCS.

    A point is kept when its distance from the camera lies in ``(range_min, range_max]`` and no
    robot (centres ``robots_xy`` (r, 2), footprint radii ``robot_radius`` (r,)) stands in front
    of it: a robot hides the angular interval ``bearing +- asin(radius / distance)`` beyond its
    near edge ``distance - radius``.
    """
    x, y, th = camera_pose[0], camera_pose[1], camera_pose[2]
    c, s = np.cos(th), np.sin(th)
    nr = robots_xy.shape[0]
    rb = np.empty(nr)
    near_edge = np.empty(nr)
    half = np.empty(nr)
    for j in range(nr):
        dx, dy = robots_xy[j, 0] - x, robots_xy[j, 1] - y
        d = np.hypot(dx, dy)
        rb[j] = np.arctan2(dy, dx)
        near_edge[j] = d - robot_radius[j]
        half[j] = np.arcsin(min(max(robot_radius[j] / max(d, 1e-6), 0.0), 1.0))
    out = np.empty((points_fcs.shape[0], 2))
    k = 0
    for i in range(points_fcs.shape[0]):
        dx, dy = points_fcs[i, 0] - x, points_fcs[i, 1] - y
        if abs(dx) > range_max or abs(dy) > range_max:
            continue
        d = np.hypot(dx, dy)
        if d > range_max or d <= range_min:
            continue
        hidden = False
        if nr:
            b = np.arctan2(dy, dx)
            for j in range(nr):
                if d > near_edge[j]:
                    diff = abs(np.pi - (np.pi - (b - rb[j])) % (2 * np.pi))
                    if diff < half[j]:
                        hidden = True
                        break
        if not hidden:
            out[k, 0] = c * dx + s * dy
            out[k, 1] = -s * dx + c * dy
            k += 1
    return out[:k]


@numba.njit(cache=True, nogil=True)
def angular_view(
    camera_pose: NDArray[np.float64],
    centres: NDArray[np.float64],
    radii: NDArray[np.float64],
    first_robot: int,
    n_robots: int,
    body_mask_distance: float,
    margin: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Bearing (rad, RCS), distance (m), angular half width (rad) and visibility of round
    things (centres (m, 2) FCS, radii (m,)) seen from ``camera_pose`` ``[x, y, theta]``.

    Rows ``first_robot .. first_robot + n_robots`` are robots, which hide what lies beyond
    their near edge within their angular interval (both half widths plus ``margin``); nothing
    hides itself, and nothing within ``body_mask_distance`` (m) of the camera is visible.
    """
    x, y, th = camera_pose[0], camera_pose[1], camera_pose[2]
    n = centres.shape[0]
    bearing, dist, half = np.empty(n), np.empty(n), np.empty(n)
    visible = np.empty(n, np.bool_)
    for i in range(n):
        dx, dy = centres[i, 0] - x, centres[i, 1] - y
        d = np.hypot(dx, dy)
        b = np.arctan2(dy, dx) - th
        bearing[i] = np.pi - (np.pi - b) % (2 * np.pi)
        dist[i] = d
        half[i] = np.arcsin(min(max(radii[i] / max(d, 1e-6), 0.0), 1.0))
    for i in range(n):
        seen = dist[i] > body_mask_distance
        for j in range(first_robot, first_robot + n_robots):
            if not seen:
                break
            if j == i or dist[j] - radii[j] >= dist[i]:
                continue
            gap = abs(np.pi - (np.pi - (bearing[j] - bearing[i])) % (2 * np.pi))
            if gap < half[j] + half[i] + margin:
                seen = False
        visible[i] = seen
    return bearing, dist, half, visible


@numba.njit(cache=True, nogil=True)
def sample_line_points(
    points_rcs: NDArray[np.float64],
    rng: np.random.Generator,
    keep: float,
    sigma_d: NDArray[np.float64],
    sigma_m: NDArray[np.float64],
    max_points: int,
) -> NDArray[np.float64]:
    """What a line detector reports of true line points (RCS, (k, 2), m).

    Each point is found with probability ``keep`` and moved by normal noise on both axes whose
    sigma (m) is interpolated at its range from the table ``sigma_d`` (m) -> ``sigma_m`` (m)
    (held flat beyond the ends, at least 1 mm); at most ``max_points`` of them, a uniform
    subset in their order (selection sampling), as the detector caps its output.
    """
    n = points_rcs.shape[0]
    out = np.empty((n, 2))
    k = 0
    for i in range(n):
        if rng.random() >= keep:
            continue
        x, y = points_rcs[i, 0], points_rcs[i, 1]
        sigma = max(interp_scalar(np.hypot(x, y), sigma_d, sigma_m), 1e-3)
        out[k, 0] = x + sigma * rng.standard_normal()
        out[k, 1] = y + sigma * rng.standard_normal()
        k += 1
    if k <= max_points:
        return out[:k]
    chosen = np.empty((max_points, 2))
    m = 0
    for i in range(k):
        if rng.random() * (k - i) < max_points - m:
            chosen[m] = out[i]
            m += 1
    return chosen
