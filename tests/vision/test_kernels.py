"""Compiled kernels against plain numpy twins."""

from __future__ import annotations

import numpy as np
import pytest

from omnisoccer.sim.camera.kernels import angular_view, sample_line_points, visible_floor_points
from omnisoccer.vision.colour import cell_index
from omnisoccer.vision.kernels import (
    blob_stats,
    classify_samples,
    interp_scalar,
    points_in_field_rcs,
    white_runs,
)


def test_classify_samples_matches_numpy() -> None:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    table = rng.integers(0, 9, 32768, dtype=np.uint8)
    pix = rng.integers(0, 48 * 64, 500)
    got = classify_samples(image.reshape(-1), (pix * 3).astype(np.int64), table)
    want = table[cell_index(image.reshape(-1, 3)[pix])]
    assert np.array_equal(got, want)


def _runs_numpy(cls, ok, white, green, flank):
    out = []
    n, m = cls.shape
    for i in range(n):
        j = 0
        while j < m:
            if cls[i, j] == white and ok[i, j]:
                j0 = j
                while j + 1 < m and cls[i, j + 1] == white and ok[i, j + 1]:
                    j += 1
                before = any(j0 - k >= 0 and cls[i, j0 - k] == green for k in range(1, flank + 1))
                after = any(j + k < m and cls[i, j + k] == green for k in range(1, flank + 1))
                if before and after:
                    out.append((i, (j0 + j) / 2))
            j += 1
    return out


def test_white_runs_matches_a_reference() -> None:
    rng = np.random.default_rng(1)
    cls = rng.choice([0, 1, 2], size=(40, 60), p=[0.1, 0.6, 0.3]).astype(np.uint8)
    ok = rng.uniform(size=cls.shape) < 0.9
    li, mid = white_runs(cls, ok, 2, 1, 2)
    assert list(zip(li.tolist(), mid.tolist(), strict=True)) == _runs_numpy(cls, ok, 2, 1, 2)
    assert len(li) > 50


def test_blob_stats_matches_numpy() -> None:
    import cv2

    rng = np.random.default_rng(2)
    mask = (rng.uniform(size=(30, 50)) < 0.15).astype(np.uint8)
    count, lab = cv2.connectedComponents(mask, connectivity=8)
    su = rng.integers(0, 640, (30, 50))
    sv = rng.integers(0, 480, (30, 50))
    dist = rng.uniform(0.5, 9.0, (30, 50)).astype(np.float32)
    dist[rng.uniform(size=dist.shape) < 0.3] = np.nan
    shift = 7
    st = blob_stats(lab, count, shift, su, sv, dist)
    for k in range(1, count):
        li, sj = np.nonzero(lab == k)
        orig = (li + shift) % 30
        d = dist[orig, sj]
        want = [
            li.size,
            li.min() + shift,
            li.max() + shift,
            sj.min(),
            su[orig, sj].min(),
            su[orig, sj].max(),
            sv[orig, sj].min(),
            sv[orig, sj].max(),
            np.nanmin(d) if np.isfinite(d).any() else np.inf,
        ]
        np.testing.assert_allclose(st[k], want, rtol=1e-6)


def _goal_edge_numpy(image, ys, xs, table, klass, azimuth, radius, dist, az0, side, span, post_r):
    win = table[cell_index(image[ys, xs])] == klass
    az = azimuth[ys, xs][win] - az0
    az = az - 2 * np.pi * np.floor((az + np.pi) / (2 * np.pi))
    r, d = radius[ys, xs][win], dist[ys, xs][win]
    px = 1.0 / r.mean()
    edge0 = az.max() if side > 0 else az.min()
    inner = min(4 * px, span / 3)
    strip = np.abs(az - edge0) <= 4 * px
    r_lo, r_hi = r[strip].min() + 1.5, r[strip].max() - 1.5
    a, b = (edge0 - inner, edge0 + 3 * px) if side > 0 else (edge0 - 3 * px, edge0 + inner)
    sel = (az >= a) & (az <= b) & (r >= r_lo) & (r <= r_hi)
    covered = np.sum(1.0 / r[sel]) / (r_hi - r_lo)
    edge = a + covered if side > 0 else b - covered
    return edge - side * np.arcsin(post_r / np.nanmin(d[strip]))


def test_goal_edge_matches_numpy(world) -> None:
    from omnisoccer.sim.camera.scene import Scene
    from omnisoccer.vision.colour import ColourClass
    from omnisoccer.vision.kernels import goal_edge

    scene = Scene(camera_pose=[-1.0, 0.5, 0.2], ball_pos=None)
    image = world.renderer.render(scene).image
    p = world.pipeline
    # A window around the blue goal's right edge (blue goal at +x, seen near bearing -0.2).
    ys, xs = slice(0, 240), slice(200, 440)
    args = (p.colours.table, int(ColourClass.BLUE), p.azimuth, p.radius_px, p.floor_dist)
    for side in (-1, 1):
        got = goal_edge(image, 0, 240, 200, 440, *args, -0.2, side, 0.3, 0.05)
        want = _goal_edge_numpy(image, ys, xs, *args, -0.2, side, 0.3, 0.05)
        assert got == pytest.approx(want, abs=1e-6)  # rad; float32 tables summed in float64


def _visible_numpy(pts, pose, r_min, r_max, robots, radius):
    x, y, th = pose
    rel = pts - [x, y]
    d = np.hypot(rel[:, 0], rel[:, 1])
    near = (d <= r_max) & (d > r_min)
    rel, d = rel[near], d[near]
    b = np.arctan2(rel[:, 1], rel[:, 0])
    rr = robots - [x, y]
    rd = np.hypot(rr[:, 0], rr[:, 1])
    half = np.arcsin(np.clip(radius / rd, 0.0, 1.0))
    diff = np.abs(np.pi - np.mod(np.pi - (b[:, None] - np.arctan2(rr[:, 1], rr[:, 0])), 2 * np.pi))
    hidden = ((diff < half) & (d[:, None] > rd - radius)).any(axis=1)
    rel = rel[~hidden]
    c, s = np.cos(th), np.sin(th)
    return np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]], axis=1)


def test_visible_floor_points_matches_numpy() -> None:
    rng = np.random.default_rng(3)
    pts = rng.uniform(-6, 6, (3000, 2))
    for _ in range(20):
        pose = np.array([*rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi)])
        robots = rng.uniform(-5, 5, (6, 2))
        radius = np.full(6, 0.25)
        got = visible_floor_points(pts, pose, 0.3, 3.5, robots, radius)
        want = _visible_numpy(pts, pose, 0.3, 3.5, robots, radius)
        assert got.shape == want.shape and len(got) > 100
        assert np.allclose(got, want, atol=1e-12)
    # Robots hide something: fewer points than with an empty field.
    empty = visible_floor_points(pts, pose, 0.3, 3.5, np.zeros((0, 2)), np.zeros(0))
    assert len(empty) > len(got)


def _view_numpy(pose, xy, rad, first, k, mask, margin):
    def wrap(a):
        return np.pi - np.mod(np.pi - a, 2 * np.pi)

    rel = xy - pose[:2]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    bearing = wrap(np.arctan2(rel[:, 1], rel[:, 0]) - pose[2])
    half = np.arcsin(np.clip(rad / np.maximum(dist, 1e-6), 0.0, 1.0))
    r = slice(first, first + k)
    near = (dist[r] - rad[r])[None, :] < dist[:, None]
    overlap = np.abs(wrap(bearing[r][None, :] - bearing[:, None])) < (
        half[r][None, :] + half[:, None] + margin
    )
    hides = near & overlap
    hides[first + np.arange(k), np.arange(k)] = False
    return bearing, dist, half, ~hides.any(axis=1) & (dist > mask)


def test_angular_view_matches_numpy() -> None:
    rng = np.random.default_rng(5)
    hidden = 0
    for _ in range(200):
        k = int(rng.integers(0, 8))
        xy = rng.uniform(-4, 4, (5 + k, 2))
        rad = np.concatenate([np.full(4, 0.05), np.full(k, 0.26), [0.11]])
        pose = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-np.pi, np.pi)])
        got = angular_view(pose, xy, rad, 4, k, 0.3, np.radians(1.0))
        want = _view_numpy(pose, xy, rad, 4, k, 0.3, np.radians(1.0))
        for g, w in zip(got, want, strict=True):
            assert np.allclose(g, w, atol=1e-12) if g.dtype != bool else np.array_equal(g, w)
        hidden += int((~got[3]).sum())
    assert hidden > 50  # occlusion really happened


def test_sample_line_points_keeps_noises_and_caps() -> None:
    rng = np.random.default_rng(7)
    pts = np.stack([np.linspace(0.5, 3.0, 4000), np.zeros(4000)], axis=1)
    sigma_d, sigma_m = np.array([0.5, 3.0]), np.array([0.01, 0.05])
    got = sample_line_points(pts, rng, 0.6, sigma_d, sigma_m, 10_000)
    assert abs(len(got) / len(pts) - 0.6) < 0.03  # found at the keep rate
    near, far = got[got[:, 0] < 1.0], got[got[:, 0] > 2.5]
    # sigma interpolated at the range: ~0.012 m near 0.75 m, ~0.048 m near 2.75 m
    assert 0.009 < near[:, 1].std() < 0.015 and 0.040 < far[:, 1].std() < 0.056
    capped = sample_line_points(pts, np.random.default_rng(8), 1.0, sigma_d, sigma_m * 0, 500)
    # a subset in order (the 1 mm sigma floor may swap neighbours 0.6 mm apart)
    assert len(capped) == 500 and np.all(np.diff(capped[:, 0]) > -0.005)
    # spread over the whole line, not its first 500 points
    assert capped[0, 0] < 0.6 and capped[-1, 0] > 2.9 and abs(np.median(capped[:, 0]) - 1.75) < 0.2
    same = sample_line_points(pts, np.random.default_rng(7), 0.6, sigma_d, sigma_m, 10_000)
    assert np.array_equal(same, got)  # the generator's stream: seeded runs repeat


def test_points_in_field_rcs_matches_numpy() -> None:
    rng = np.random.default_rng(7)
    pts = rng.uniform(-8.0, 8.0, (400, 2))
    pts[3] = np.nan
    x, y, th = 2.5, -1.0, 2.2
    c, s = np.cos(th), np.sin(th)
    fcs = np.c_[x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]]
    want = (np.abs(fcs[:, 0]) <= 6.25) & (np.abs(fcs[:, 1]) <= 4.25)
    got = points_in_field_rcs(pts, x, y, c, s, 6.25, 4.25)
    assert np.array_equal(got, want)
    assert 50 < want.sum() < 350 and not got[3]


def test_scalar_interpolations_equal_np_interp_to_the_bit() -> None:
    """The compiled one-point interpolation (the detection model's tables and line-point
    sigmas) gives np.interp's floats (the model's draws depend on them), at the knots, beyond
    the ends, with repeated knots and NaN."""
    rng = np.random.default_rng(7)
    for trial in range(300):
        n = int(rng.integers(1, 12))
        xp = np.sort(rng.uniform(0.0, 10.0, n))
        if trial % 3 == 0 and n > 2:
            xp[1] = xp[2]
        fp = rng.normal(size=n) * 10.0 ** rng.integers(-3, 4)
        for x in np.r_[rng.uniform(-1.0, 11.0, 40), xp, np.nan, -np.inf, np.inf].tolist():
            want = float(np.interp(x, xp, fp))
            got = interp_scalar(x, xp, fp)
            assert got == want or (np.isnan(want) and np.isnan(got)), (x, xp, fp)
