"""Compiled inner loops of the pipeline (numba): per-sample work that numpy would spread over
many passes. Each has a plain-numpy twin in the tests (``tests/vision/test_kernels.py``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True, nogil=True)
def classify_samples(
    image_flat: NDArray[np.uint8], offsets: NDArray[np.int64], table: NDArray[np.uint8]
) -> NDArray[np.uint8]:
    """Colour class of the pixels at byte ``offsets`` of a flat RGB image (5-bit RGB table).

    Args:
        image_flat: the image's bytes, (H * W * 3,) uint8, RGB interleaved.
        offsets: (k,) offset of each sample's R byte.
        table: (32768,) class per ``(R >> 3) << 10 | (G >> 3) << 5 | B >> 3``.
    """
    out = np.empty(offsets.size, np.uint8)
    for k in range(offsets.size):
        o = offsets[k]
        idx = (
            ((image_flat[o] >> 3) << 10)
            | ((image_flat[o + 1] >> 3) << 5)
            | (image_flat[o + 2] >> 3)
        )
        out[k] = table[idx]
    return out


@numba.njit(cache=True, nogil=True)
def white_runs(
    cls: NDArray[np.uint8], ok: NDArray[np.bool_], white: int, green: int, flank: int
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Runs of ``white`` samples (where ``ok``) along each scan line with ``green`` within
    ``flank`` samples before and after: their line index and mid sample index (fractional)."""
    n, m = cls.shape
    lines = np.empty(n * m // 2 + 1, np.int64)
    mids = np.empty(n * m // 2 + 1, np.float64)
    count = 0
    for i in range(n):
        j = 0
        while j < m:
            if cls[i, j] != white or not ok[i, j]:
                j += 1
                continue
            j0 = j
            while j + 1 < m and cls[i, j + 1] == white and ok[i, j + 1]:
                j += 1
            j1 = j
            before = False
            for k in range(1, flank + 1):
                if j0 - k >= 0 and cls[i, j0 - k] == green:
                    before = True
            after = False
            for k in range(1, flank + 1):
                if j1 + k < m and cls[i, j1 + k] == green:
                    after = True
            if before and after:
                lines[count] = i
                mids[count] = 0.5 * (j0 + j1)
                count += 1
            j += 1
    return lines[:count], mids[:count]


@numba.njit(cache=True, nogil=True)
def blob_stats(
    labels: NDArray[np.int32],
    count: int,
    shift: int,
    scan_u: NDArray[np.int64],
    scan_v: NDArray[np.int64],
    scan_dist: NDArray[np.float32],
) -> NDArray[np.float64]:
    """Per-label statistics of a labelled scan grid whose lines were rolled by ``shift``.

    Returns:
        (count, 9): samples, first line, last line (unrolled, may exceed n), first sample,
        u min, u max, v min, v max (px), nearest floor distance (m, inf if none below the
        horizon). Row 0 is the background.
    """
    n, m = labels.shape
    st = np.zeros((count, 9))
    for k in range(count):
        st[k, 1] = 1e9
        st[k, 3] = 1e9
        st[k, 4] = 1e9
        st[k, 6] = 1e9
        st[k, 8] = np.inf
        st[k, 2] = -1e9
        st[k, 5] = -1e9
        st[k, 7] = -1e9
    for i in range(n):
        line = i + shift
        orig = line % n
        for j in range(m):
            k = labels[i, j]
            if k == 0:
                continue
            st[k, 0] += 1
            st[k, 1] = min(st[k, 1], line)
            st[k, 2] = max(st[k, 2], line)
            st[k, 3] = min(st[k, 3], j)
            u, v = scan_u[orig, j], scan_v[orig, j]
            st[k, 4] = min(st[k, 4], u)
            st[k, 5] = max(st[k, 5], u)
            st[k, 6] = min(st[k, 6], v)
            st[k, 7] = max(st[k, 7], v)
            d = scan_dist[orig, j]
            if d == d and d < st[k, 8]:  # not NaN
                st[k, 8] = d
    return st


@numba.njit(cache=True, nogil=True)
def goal_edge(
    image: NDArray[np.uint8],
    y0: int,
    y1: int,
    x0: int,
    x1: int,
    table: NDArray[np.uint8],
    klass: int,
    azimuth: NDArray[np.float32],
    radius_px: NDArray[np.float32],
    floor_dist: NDArray[np.float32],
    az0: float,
    side: int,
    span: float,
    post_radius: float,
) -> float:
    """Bearing (rad, relative to ``az0``) of the post centre at a goal's ``side`` edge (-1 right,
    +1 left), from the goal-coloured pixels of the window ``[y0:y1, x0:x1]``; NaN if it fails.

    The edge is found by area in the (r, phi) plane: over a radial band, the coloured azimuth
    span of a window reaching 3 px outside the edge is ``sum(1 / r_i) / (r_hi - r_lo)``; the post
    centre is then ``asin(post_radius / distance)`` inside it.
    """
    nmax = (y1 - y0) * (x1 - x0)
    az = np.empty(nmax)
    rr = np.empty(nmax)
    dd = np.empty(nmax)
    k = 0
    for y in range(y0, y1):
        for x in range(x0, x1):
            idx = (
                ((image[y, x, 0] >> 3) << 10) | ((image[y, x, 1] >> 3) << 5) | (image[y, x, 2] >> 3)
            )
            if table[idx] != klass:
                continue
            a = azimuth[y, x] - az0
            a = a - 2 * np.pi * np.floor((a + np.pi) / (2 * np.pi))
            az[k] = a
            rr[k] = radius_px[y, x]
            dd[k] = floor_dist[y, x]
            k += 1
    if k < 3:
        return np.nan
    r_mean = 0.0
    edge0 = -1e9 if side > 0 else 1e9
    for i in range(k):
        r_mean += rr[i]
        edge0 = max(edge0, az[i]) if side > 0 else min(edge0, az[i])
    r_mean /= k
    px = 1.0 / r_mean
    inner = min(4 * px, span / 3)
    r_lo, r_hi, d_min = 1e9, -1e9, np.inf
    for i in range(k):
        if abs(az[i] - edge0) <= 4 * px:
            r_lo = min(r_lo, rr[i])
            r_hi = max(r_hi, rr[i])
            if dd[i] == dd[i] and dd[i] < d_min:
                d_min = dd[i]
    r_lo += 1.5
    r_hi -= 1.5
    if r_hi - r_lo < 2.0 or not np.isfinite(d_min):
        return np.nan
    if side > 0:
        a, b = edge0 - inner, edge0 + 3 * px
    else:
        a, b = edge0 - 3 * px, edge0 + inner
    covered = 0.0
    for i in range(k):
        if a <= az[i] <= b and r_lo <= rr[i] <= r_hi:
            covered += 1.0 / rr[i]
    covered /= r_hi - r_lo
    edge = a + covered if side > 0 else b - covered
    return edge - side * np.arcsin(min(post_radius / d_min, 1.0))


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
def interp_scalar(x: float, xp: NDArray[np.float64], fp: NDArray[np.float64]) -> float:
    """``np.interp(x, xp, fp)`` at one ``x``, for a non-decreasing ``xp``: the same steps and
    arithmetic as NumPy's (and numba's) interpolation without its array temporaries, which
    cost more than the sum when it runs per line point."""
    n = xp.shape[0]
    if n == 1:
        return fp[0]
    if np.isnan(x):
        return x
    if x > xp[n - 1]:
        return fp[n - 1]
    if x < xp[0]:
        return fp[0]
    j = 0  # the last j with xp[j] <= x, as NumPy's search finds it
    while j + 1 < n and x >= xp[j + 1]:
        j += 1
    if j == n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    out = slope * (x - xp[j]) + fp[j]
    if np.isnan(out):  # NumPy then tries from the other end
        out = slope * (x - xp[j + 1]) + fp[j + 1]
        if np.isnan(out) and fp[j] == fp[j + 1]:
            out = fp[j]
    return out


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


@numba.njit(cache=True, nogil=True)
def points_in_field_rcs(
    points_rcs: NDArray[np.float64],
    x: float,
    y: float,
    cos_th: float,
    sin_th: float,
    half_x: float,
    half_y: float,
) -> NDArray[np.bool_]:
    """Which robot-frame points (k, 2) (m) lie in ``|X| <= half_x, |Y| <= half_y`` (m) once
    placed in the field frame by the pose ``(x, y)`` with heading ``(cos_th, sin_th)``.
    NaN points are outside."""
    n = points_rcs.shape[0]
    out = np.empty(n, np.bool_)
    for i in range(n):
        u, v = points_rcs[i, 0], points_rcs[i, 1]
        fx = x + cos_th * u - sin_th * v
        fy = y + sin_th * u + cos_th * v
        out[i] = abs(fx) <= half_x and abs(fy) <= half_y
    return out
