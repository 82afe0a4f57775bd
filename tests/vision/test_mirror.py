"""Mirror and camera model: round trips, OpenCV agreement, the physical mirror, the radial table."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from omnisoccer.vision.mirror import (
    R_C_FROM_RCS,
    CameraError,
    MirrorParams,
    OmniCamera,
    load_camera,
    load_omnidir_calibration,
    save_omnidir_calibration,
)
from omnisoccer.vision.radial import RadialTable, radial_table


@pytest.fixture(scope="module")
def camera() -> OmniCamera:
    return load_camera("omni3")


def _floor_points(rng: np.random.Generator, n: int, d_min: float, d_max: float) -> np.ndarray:
    d = rng.uniform(d_min, d_max, n)
    b = rng.uniform(-np.pi, np.pi, n)
    return np.stack([d * np.cos(b), d * np.sin(b)], axis=1)


def test_floor_point_round_trip_within_1mm(camera: OmniCamera) -> None:
    pts = _floor_points(np.random.default_rng(1), 2000, 0.3, 12.0)
    back = camera.pixels_to_floor(camera.floor_to_pixels(pts))
    err = np.linalg.norm(back - pts, axis=1)
    assert err.max() < 1e-3  # 1 mm


def test_point_with_height_round_trip(camera: OmniCamera) -> None:
    pts = _floor_points(np.random.default_rng(2), 500, 1.5, 10.0)
    for z in (0.11, 0.9):  # ball centre, goal top (above the viewpoint)
        back = camera.pixels_to_floor(camera.floor_to_pixels(pts, z), height=z)
        assert np.linalg.norm(back - pts, axis=1).max() < 1e-3


def test_lifting_beyond_90_degrees_does_not_fold(camera: OmniCamera) -> None:
    # Rays 5 deg above the horizon (Z_s < 0 in frame C) come back as themselves.
    el = np.radians(5.0)
    b = np.linspace(-3, 3, 13)
    c, s = np.cos(el), np.sin(el)
    rays = np.stack([c * np.cos(b), c * np.sin(b), np.full_like(b, s)], 1)
    px = camera.points_rcs_to_pixels(rays + np.array([0, 0, camera.viewpoint_height]))
    back = camera.pixels_to_rays(px)
    np.testing.assert_allclose(back, rays, atol=1e-9)
    assert np.all(camera.pixel_radius(px) > camera.horizon_radius_px)


@pytest.mark.parametrize(
    "dist", [(0.0, 0.0, 0.0, 0.0), (-0.05, 0.01, 0.001, -0.002)], ids=["ideal", "distorted"]
)
def test_agrees_with_cv2_omnidir_project_points(camera: OmniCamera, dist: tuple) -> None:
    from dataclasses import replace

    cam = replace(camera, dist=dist, skew=0.3, fy=camera.fy * 1.01)
    rng = np.random.default_rng(3)
    pts = np.concatenate(
        [
            np.c_[_floor_points(rng, 300, 0.4, 10.0), np.zeros(300)],
            np.c_[_floor_points(rng, 100, 2.0, 10.0), np.full(100, 0.9)],
        ]
    )
    ours = cam.points_rcs_to_pixels(pts)
    rvec, _ = cv2.Rodrigues(R_C_FROM_RCS)
    tvec = -R_C_FROM_RCS @ np.array([0, 0, cam.viewpoint_height])
    K = np.array([[cam.fx, cam.skew, cam.cx], [0, cam.fy, cam.cy], [0, 0, 1.0]])
    theirs, _ = cv2.omnidir.projectPoints(
        pts.reshape(1, -1, 3), rvec, tvec, K, cam.xi, np.array(dist, dtype=float).reshape(1, 4)
    )
    np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-6)  # px
    # And the inverse undoes the distortion (iterative) to within 1 mm on the floor.
    floor = cam.pixels_to_floor(ours[:300])
    assert np.linalg.norm(floor - pts[:300, :2], axis=1).max() < 1e-3


def _trace_through_mirror(m: MirrorParams, depression: np.ndarray, focal: float) -> np.ndarray:
    """Image radius (px) of a ray aimed at F1, reflected by the hyperboloid to the camera."""
    a, b, c = m.a, m.b, m.c
    ur, uz = np.cos(depression), np.sin(depression)  # frame C: z down
    A = uz**2 - (a / b) ** 2 * ur**2
    B = -2 * c * uz
    disc = np.sqrt(B * B - 4 * A * b * b)
    lam = np.stack([(-B - disc) / (2 * A), (-B + disc) / (2 * A)])
    z, r = lam * uz, lam * ur
    on_sheet = (lam > 0) & (np.abs(z - (c - a * np.sqrt(1 + (r / b) ** 2))) < 1e-9)
    lam = np.where(on_sheet, lam, np.inf).min(axis=0)
    z, r = lam * uz, lam * ur
    return focal * r / (2 * c - z)


def test_unified_model_equals_ray_traced_hyperbolic_mirror(camera: OmniCamera) -> None:
    m = MirrorParams(0.028, 0.023, 0.022)
    focal = camera.fx / m.gamma_per_focal
    dep = np.radians(np.linspace(-6.0, 60.0, 50))
    traced = _trace_through_mirror(m, dep, focal)
    model = camera.fx * np.cos(dep) / (np.sin(dep) + camera.xi)
    np.testing.assert_allclose(model, traced, rtol=1e-9)
    assert camera.xi == pytest.approx(m.xi)
    assert np.degrees(m.rim_elevation) == pytest.approx(6.5, abs=0.1)


def test_radial_table_within_3_percent(camera: OmniCamera) -> None:
    table = radial_table(camera, n_directions=45)
    pts = _floor_points(np.random.default_rng(4), 1000, 0.5, 8.0)
    d_true = np.linalg.norm(pts, axis=1)
    d = table.pixel_distance(camera.floor_to_pixels(pts))
    assert np.max(np.abs(d / d_true - 1)) < 0.03
    beyond = camera.points_rcs_to_pixels(np.array([[10.0, 0.0, 0.75]]))  # above the horizon
    assert np.isinf(table.pixel_distance(beyond)[0])


def test_radial_table_rejects_bad_samples() -> None:
    with pytest.raises(CameraError, match="grow with distance"):
        RadialTable.from_samples([0, 1, 2, 3], [1, 2], [[10, 5]] * 4, [20] * 4, (0, 0))
    with pytest.raises(CameraError, match="do not match"):
        RadialTable.from_samples([0, 1, 2, 3], [1, 2], [[10, 15]] * 3, [20] * 4, (0, 0))


def test_omnidir_calibration_file_round_trip(camera: OmniCamera, tmp_path) -> None:
    from dataclasses import replace

    cam = replace(camera, dist=(-0.05, 0.01, 0.001, -0.002))
    path = tmp_path / "calib.yaml"
    save_omnidir_calibration(cam, path)
    loaded = load_omnidir_calibration(path, viewpoint_height=cam.viewpoint_height)
    for k in ("xi", "fx", "fy", "cx", "cy", "skew", "width", "height"):
        assert getattr(loaded, k) == pytest.approx(getattr(cam, k))
    assert loaded.dist == pytest.approx(cam.dist)
    with pytest.raises(CameraError, match="no such calibration file"):
        load_omnidir_calibration(tmp_path / "missing.yaml", viewpoint_height=0.7)


def test_bad_camera_parameters_are_named() -> None:
    with pytest.raises(CameraError, match=r"MirrorParams\.a"):
        MirrorParams(-1.0, 0.02, 0.02)
    with pytest.raises(CameraError, match=r"OmniCamera\.xi"):
        OmniCamera(xi=1.5, fx=200, fy=200, cx=320, cy=240)
    with pytest.raises(CameraError, match="no camera preset"):
        load_camera("nonexistent")
    with pytest.raises(CameraError, match=r"need \(\.\.\., 2\)"):
        load_camera().floor_to_pixels(np.zeros((3, 3)))


@settings(max_examples=60, deadline=None)
@given(
    xi=st.floats(0.0, 1.0),
    f=st.floats(80.0, 400.0),
    u=st.floats(0.0, 639.0),
    v=st.floats(0.0, 479.0),
)
def test_pixel_ray_pixel_round_trip_for_any_camera(xi: float, f: float, u: float, v: float) -> None:
    cam = OmniCamera(xi=xi, fx=f, fy=f * 1.02, cx=319.5, cy=239.5, skew=0.1)
    ray = cam.pixels_to_rays_c(np.array([u, v]))
    assert np.linalg.norm(ray) == pytest.approx(1.0)
    if ray[2] + xi > 1e-6:  # imageable (always, unless xi = 0 and the ray is sideways)
        back = cam.rays_c_to_pixels(ray)
        np.testing.assert_allclose(back, [u, v], atol=1e-6)
