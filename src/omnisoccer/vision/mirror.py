"""The omni camera: a camera looking up into a hyperbolic mirror, in the unified (Mei) model.

A hyperbolic mirror with the camera's pinhole at its outer focus has one single viewpoint: its
inner focus F1. Every world ray seen by the camera passes through F1, which sits on the robot's
axis ``viewpoint_height`` metres above the floor. Geyer & Daniilidis / Mei & Rives showed that
such a system is exactly the unified model (docs/references.md, "Omni-vision")::

    X_s = X / |X|                       # world point on the unit sphere, camera frame C
    m   = (X_s / (Z_s + xi), Y_s / (Z_s + xi))
    m_d = radial-tangential distortion of m (k1, k2, p1, p2; zero for the ideal mirror)
    u   = fx * m_dx + skew * m_dy + cx,   v = fy * m_dy + cy

with, for a hyperbola ``z^2/a^2 - rho^2/b^2 = 1`` (c = sqrt(a^2 + b^2), e = c/a, p = b^2/(2a)),
``xi = 2e / (1 + e^2)`` and ``gamma = f * 2p / sqrt((2c)^2 + 4p^2)`` (tests check this against
a ray traced through the mirror surface).

Frames. Camera frame C: origin at F1, z_C straight down (towards the camera), so the image
centre sees the robot itself and the horizon is the circle ``r = gamma / xi``; x_C = -y_RCS,
y_C = -x_RCS, so the image is a bird's-eye view: the robot's +x (kicker 0) points up (-v) and
its +y to the left (-u). Rays and points below are in RCS with z up and the origin on the floor
under the robot's centre, so F1 is at (0, 0, viewpoint_height).

Rays beyond 90 deg from z_C (above the horizon, Z_s < 0) are lifted with the closed-form
inverse, never with ``cv2.omnidir.undistortPoints`` (which returns x/z and folds them back).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

# RCS (z up) -> camera frame C (z down, image bird's-eye with robot +x up).
R_C_FROM_RCS = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


class CameraError(ValueError):
    """A camera model, calibration file or argument that cannot be used (says what and where)."""


@dataclass(frozen=True)
class MirrorParams:
    """A hyperbolic mirror: semi-axes ``a``, ``b`` (m) and the radius of its rim (m)."""

    a: float
    b: float
    rim_radius: float

    def __post_init__(self) -> None:
        for name in ("a", "b", "rim_radius"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise CameraError(f"MirrorParams.{name} = {v!r}: must be a positive number (m)")

    @property
    def c(self) -> float:
        """Half the distance between the foci (m)."""
        return float(np.hypot(self.a, self.b))

    @property
    def xi(self) -> float:
        """The unified model's xi = 2e / (1 + e^2), e = c / a."""
        e = self.c / self.a
        return 2.0 * e / (1.0 + e * e)

    @property
    def gamma_per_focal(self) -> float:
        """gamma / f: the generalized focal length per pixel of camera focal length."""
        p = self.b * self.b / (2.0 * self.a)
        return 2.0 * p / float(np.hypot(2.0 * self.c, 2.0 * p))

    @property
    def rim_elevation(self) -> float:
        """Elevation (rad above the horizontal through F1) of the highest ray the rim reflects."""
        z = self.c - self.a * np.sqrt(1.0 + (self.rim_radius / self.b) ** 2)  # C frame, z down
        return float(np.arctan2(-z, self.rim_radius))


@dataclass(frozen=True)
class OmniCamera:
    """A calibrated omni camera (unified model) mounted on a robot.

    Attributes:
        xi: unified-model mirror parameter (0 pinhole, 1 parabola).
        fx, fy, cx, cy, skew: generalized focal lengths, centre and skew (px).
        dist: (k1, k2, p1, p2) radial-tangential distortion of the normalized plane.
        width, height: image size (px).
        viewpoint_height: height of the single viewpoint F1 above the floor (m).
        rim_radius_px: image radius (px, from the centre) beyond which pixels see no mirror.
        body_mask_distance: rays reaching the floor closer than this (m) see the robot's own
            body instead; the pipeline does not look there.
        fps: frame rate (Hz).
    """

    xi: float
    fx: float
    fy: float
    cx: float
    cy: float
    skew: float = 0.0
    dist: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    width: int = 640
    height: int = 480
    viewpoint_height: float = 0.70
    rim_radius_px: float = 236.0
    body_mask_distance: float = 0.30
    fps: float = 30.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.xi <= 1.0):
            raise CameraError(f"OmniCamera.xi = {self.xi!r}: must lie in [0, 1]")
        for name in ("fx", "fy", "viewpoint_height", "rim_radius_px", "fps"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise CameraError(f"OmniCamera.{name} = {v!r}: must be a positive number")
        if self.width < 16 or self.height < 16:
            raise CameraError(f"OmniCamera size {self.width}x{self.height}: too small")
        if len(self.dist) != 4:
            raise CameraError(f"OmniCamera.dist = {self.dist!r}: needs (k1, k2, p1, p2)")

    # ------------------------------------------------------------ projection
    @property
    def has_distortion(self) -> bool:
        return any(d != 0.0 for d in self.dist)

    @property
    def horizon_radius_px(self) -> float:
        """Image radius (px, along u) of the horizon for an undistorted camera."""
        return self.fx / self.xi if self.xi > 0 else float("inf")

    def _distort(self, x: NDArray, y: NDArray) -> tuple[NDArray, NDArray]:
        k1, k2, p1, p2 = self.dist
        r2 = x * x + y * y
        radial = 1.0 + k1 * r2 + k2 * r2 * r2
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return xd, yd

    def _undistort(self, xd: NDArray, yd: NDArray) -> tuple[NDArray, NDArray]:
        k1, k2, p1, p2 = self.dist
        x, y = xd.copy(), yd.copy()
        for _ in range(20):  # fixed-point iteration, as OpenCV does
            r2 = x * x + y * y
            radial = 1.0 + k1 * r2 + k2 * r2 * r2
            dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            x, y = (xd - dx) / radial, (yd - dy) / radial
        return x, y

    def rays_c_to_pixels(self, rays_c: ArrayLike) -> NDArray[np.float64]:
        """Project directions (..., 3) in the camera frame C to pixels (..., 2) ``(u, v)``.

        Directions that the model cannot image (Z_s + xi <= 0) give NaN.
        """
        X = np.asarray(rays_c, dtype=float)
        n = np.linalg.norm(X, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            xs, ys, zs = X[..., 0] / n, X[..., 1] / n, X[..., 2] / n
            den = zs + self.xi
            den = np.where(den > 1e-12, den, np.nan)
            x, y = xs / den, ys / den
        if self.has_distortion:
            x, y = self._distort(x, y)
        u = self.fx * x + self.skew * y + self.cx
        v = self.fy * y + self.cy
        return np.stack([u, v], axis=-1)

    def points_rcs_to_pixels(self, points_rcs: ArrayLike) -> NDArray[np.float64]:
        """Pixels (..., 2) of 3D points (..., 3) in RCS (m, z up, origin on the floor)."""
        P = np.asarray(points_rcs, dtype=float)
        if P.shape[-1] != 3:
            raise CameraError(f"points_rcs_to_pixels: need (..., 3) points, got shape {P.shape}")
        rel = P - np.array([0.0, 0.0, self.viewpoint_height])
        return self.rays_c_to_pixels(rel @ R_C_FROM_RCS.T)

    def floor_to_pixels(self, points_rcs: ArrayLike, height: float = 0.0) -> NDArray[np.float64]:
        """Pixels (..., 2) of points (..., 2) in RCS (m) at ``height`` (m) above the floor."""
        p = np.asarray(points_rcs, dtype=float)
        if p.shape[-1] != 2:
            raise CameraError(f"floor_to_pixels: need (..., 2) points, got shape {p.shape}")
        z = np.full((*p.shape[:-1], 1), float(height))
        return self.points_rcs_to_pixels(np.concatenate([p, z], axis=-1))

    def pixels_to_rays_c(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """Unit rays (..., 3) in frame C of pixels (..., 2), by the lifting formula.

        ``X_s = (eta x, eta y, eta - xi)``, ``eta = (xi + sqrt(1 + (1 - xi^2) r^2)) / (1 + r^2)``:
        valid for rays beyond 90 deg (Z_s < 0), unlike ``cv2.omnidir.undistortPoints``.
        """
        px = np.asarray(pixels, dtype=float)
        if px.shape[-1] != 2:
            raise CameraError(f"pixels_to_rays: need (..., 2) pixels, got shape {px.shape}")
        y = (px[..., 1] - self.cy) / self.fy
        x = (px[..., 0] - self.cx - self.skew * y) / self.fx
        if self.has_distortion:
            x, y = self._undistort(x, y)
        r2 = x * x + y * y
        eta = (self.xi + np.sqrt(np.maximum(1.0 + (1.0 - self.xi**2) * r2, 0.0))) / (1.0 + r2)
        return np.stack([eta * x, eta * y, eta - self.xi], axis=-1)

    def pixels_to_rays(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """Unit rays (..., 3) in RCS (z up) from the viewpoint through pixels (..., 2)."""
        return self.pixels_to_rays_c(pixels) @ R_C_FROM_RCS  # R is its own inverse

    def pixels_to_floor(self, pixels: ArrayLike, height: float = 0.0) -> NDArray[np.float64]:
        """Where pixels' rays (..., 2) meet the plane ``z = height`` (m): RCS points (..., 2).

        NaN where the ray never reaches that plane (it points away from it).
        """
        rays = self.pixels_to_rays(pixels)
        dz = float(height) - self.viewpoint_height
        with np.errstate(invalid="ignore", divide="ignore"):
            t = dz / rays[..., 2]
            t = np.where((t > 0) & np.isfinite(t), t, np.nan)
        return rays[..., :2] * t[..., None]

    def pixel_radius(self, pixels: ArrayLike) -> NDArray[np.float64]:
        """Distance (px) of pixels (..., 2) from the image centre."""
        px = np.asarray(pixels, dtype=float)
        return np.hypot(px[..., 0] - self.cx, px[..., 1] - self.cy)


def hyperbolic_camera(
    mirror: MirrorParams,
    *,
    width: int = 640,
    height: int = 480,
    viewpoint_height: float = 0.70,
    rim_margin_px: float = 4.0,
    body_mask_distance: float = 0.30,
    fps: float = 30.0,
) -> OmniCamera:
    """The ideal camera for ``mirror``: focal length chosen so the rim fills the image height.

    Args:
        mirror: the hyperbolic mirror.
        width, height: image size (px); the image centre is the mirror axis.
        viewpoint_height: height of the mirror's inner focus above the floor (m).
        rim_margin_px: gap (px) between the rim circle and the image's top and bottom edge.
        body_mask_distance: floor distance (m) within which the robot's own body is seen.
        fps: frame rate (Hz).
    """
    xi = mirror.xi
    el = mirror.rim_elevation
    rim_m = np.cos(el) / (xi - np.sin(el))  # normalized radius of the rim ray
    if not np.isfinite(rim_m) or rim_m <= 0:
        raise CameraError(f"mirror {mirror}: its rim reflects rays the model cannot image")
    rim_px = min(width, height) / 2.0 - rim_margin_px
    gamma = rim_px / rim_m
    return OmniCamera(
        xi=xi,
        fx=gamma,
        fy=gamma,
        cx=(width - 1) / 2.0,
        cy=(height - 1) / 2.0,
        width=width,
        height=height,
        viewpoint_height=viewpoint_height,
        rim_radius_px=rim_px,
        body_mask_distance=body_mask_distance,
        fps=fps,
    )


def load_camera(name_or_path: str | Path = "omni3") -> OmniCamera:
    """A camera preset (``vision/camera-<name>.toml``) or a TOML file with the same keys."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        try:
            text, source = p.read_text(), str(p)
        except OSError as err:
            raise CameraError(f"{p}: cannot read: {err.strerror}") from None
    else:
        res = resources.files("omnisoccer.vision").joinpath(f"camera-{name_or_path}.toml")
        if not res.is_file():
            raise CameraError(f"no camera preset named {name_or_path!r} (known: omni3)")
        text, source = res.read_text(), res.name
    try:
        data = tomllib.loads(text)
        m, c = data["mirror"], data.get("camera", {})
        mirror = MirrorParams(float(m["a"]), float(m["b"]), float(m["rim_radius"]))
        return hyperbolic_camera(mirror, **{k: c[k] for k in c})
    except tomllib.TOMLDecodeError as err:
        raise CameraError(f"{source}: not valid TOML: {err}") from None
    except (KeyError, TypeError) as err:
        raise CameraError(f"{source}: missing or unknown key: {err}") from None
    except CameraError as err:
        raise CameraError(f"{source}: {err}") from None


def load_omnidir_calibration(
    path: str | Path,
    *,
    viewpoint_height: float,
    rim_radius_px: float | None = None,
    body_mask_distance: float = 0.30,
) -> OmniCamera:
    """A real camera's calibration as written by OpenCV ``cv2.omnidir.calibrate`` users.

    Reads a ``cv2.FileStorage`` file (YAML/XML/JSON) with nodes ``camera_matrix`` (or ``K``),
    ``distortion_coefficients`` (or ``D``), ``xi`` and optionally ``image_width``/``image_height``.
    The calibrated camera frame must have z along the mirror axis pointing down and x/y as in
    this module's frame C (rotate the image beforehand otherwise).

    Raises:
        CameraError: the file is missing, unreadable, or lacks a node.
    """
    import cv2

    p = Path(path)
    if not p.is_file():
        raise CameraError(f"{p}: no such calibration file")
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    if not fs.isOpened():
        raise CameraError(f"{p}: OpenCV cannot read this file")
    try:

        def node(*names: str) -> cv2.FileNode | None:
            for n in names:
                nd = fs.getNode(n)
                if not nd.empty():
                    return nd
            return None

        k_node = node("camera_matrix", "K")
        d_node = node("distortion_coefficients", "D")
        xi_node = node("xi")
        if k_node is None or xi_node is None:
            raise CameraError(f"{p}: needs nodes 'camera_matrix' (or 'K') and 'xi'")
        K = np.asarray(k_node.mat(), dtype=float).reshape(3, 3)
        xi_mat = xi_node.mat()
        xi = float(np.asarray(xi_mat).ravel()[0]) if xi_mat is not None else float(xi_node.real())
        D = np.zeros(4) if d_node is None else np.asarray(d_node.mat(), dtype=float).ravel()[:4]
        w_node, h_node = node("image_width"), node("image_height")
        width = int(w_node.real()) if w_node is not None else round(2 * K[0, 2] + 1)
        height = int(h_node.real()) if h_node is not None else round(2 * K[1, 2] + 1)
    finally:
        fs.release()
    rim = rim_radius_px if rim_radius_px is not None else min(width, height) / 2.0 - 4.0
    return OmniCamera(
        xi=xi,
        fx=float(K[0, 0]),
        fy=float(K[1, 1]),
        cx=float(K[0, 2]),
        cy=float(K[1, 2]),
        skew=float(K[0, 1]),
        dist=(float(D[0]), float(D[1]), float(D[2]), float(D[3])),
        width=width,
        height=height,
        viewpoint_height=viewpoint_height,
        rim_radius_px=rim,
        body_mask_distance=body_mask_distance,
    )


def save_omnidir_calibration(camera: OmniCamera, path: str | Path) -> None:
    """Write ``camera``'s intrinsics in the ``cv2.FileStorage`` layout read above."""
    import cv2

    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    K = np.array([[camera.fx, camera.skew, camera.cx], [0, camera.fy, camera.cy], [0, 0, 1.0]])
    fs.write("camera_matrix", K)
    fs.write("distortion_coefficients", np.array(camera.dist, dtype=float).reshape(1, 4))
    fs.write("xi", np.array([[camera.xi]]))
    fs.write("image_width", camera.width)
    fs.write("image_height", camera.height)
    fs.release()
