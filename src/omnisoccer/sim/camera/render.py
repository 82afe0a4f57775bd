"""The synthetic omni camera: renders a scene through the mirror, analytically, on the CPU.

No GL. Per camera, once: the ray of every pixel (lifting formula), where it meets the floor, and
which pixels see the robot's own body. Per frame: the floor pixels' floor points are moved into
the field frame by the robot's pose and read from a 1 cm field raster (carpet, lines); then each
object (goals, ball, robots, clutter) is intersected with the rays inside its image bounding box
only, against a depth buffer. Material ids go through a palette ``cv2.LUT`` (lighting is applied
to the palette), then optional ball shading, sensor noise and blur.

Output: :class:`Frame` with the RGB image (H, W, 3) uint8 and the material id of every pixel
(the ground truth for colour-table training and for scoring the pipeline).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.field import FieldGeometry
from omnisoccer.sim.camera.kernels import paint_floor, paint_people
from omnisoccer.sim.camera.materials import SHIRT_MATERIAL, Material, palette_lut
from omnisoccer.sim.camera.raster import cached_field_raster
from omnisoccer.sim.camera.scene import Clutter, Scene
from omnisoccer.sim.camera.shapes import INF, ray_box, ray_sphere, ray_vertical_cylinder
from omnisoccer.vision.colour import TEAM_MARKERS
from omnisoccer.vision.mirror import OmniCamera

GOAL_MATERIAL = {
    "yellow": Material.GOAL_YELLOW,
    "blue": Material.GOAL_BLUE,
    "white": Material.GOAL_WHITE,
}
MARKER_MATERIAL = {"magenta": Material.MARKER_MAGENTA, "cyan": Material.MARKER_CYAN}
MARKER_BAND = (0.15, 0.03)  # team marker band: from this far below the robot's top to this far (m)


@dataclass(frozen=True)
class RenderOptions:
    """Image degradations.

    Attributes:
        noise_sigma: Gaussian sensor noise, 1 sigma (RGB units of 0-255).
        blur_sigma_px: Gaussian blur (px), 0 for none.
        brightness: global gain of the lighting (1 = reference).
        colour_gain: per-channel (R, G, B) gain: a colour cast of the lighting.
        ball_shading: shade the ball by its surface normal (lit from above).
    """

    noise_sigma: float = 0.0
    blur_sigma_px: float = 0.0
    brightness: float = 1.0
    colour_gain: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ball_shading: bool = True


@dataclass(frozen=True)
class Frame:
    """A rendered frame: ``image`` (H, W, 3) uint8 RGB; ``labels`` (H, W) uint8 material ids."""

    image: NDArray[np.uint8]
    labels: NDArray[np.uint8]


class _Box(NamedTuple):
    y0: int
    y1: int
    x0: int
    x1: int


class OmniRenderer:
    """Renders :class:`Scene` s for one camera on one field (with static ``clutter``)."""

    def __init__(
        self,
        camera: OmniCamera,
        geometry: FieldGeometry,
        clutter: tuple[Clutter, ...] = (),
        raster_resolution: float = 0.01,
    ) -> None:
        self.camera = camera
        self.geometry = geometry
        self.clutter = tuple(clutter)
        self.raster = cached_field_raster(geometry, raster_resolution)
        H, W = camera.height, camera.width
        v, u = np.mgrid[0:H, 0:W].astype(float)
        px = np.stack([u, v], axis=-1)
        rays = camera.pixels_to_rays(px)
        self.rays = rays.astype(np.float32)  # (H, W, 3) RCS, z up
        valid = camera.pixel_radius(px) <= camera.rim_radius_px
        h = camera.viewpoint_height
        down = valid & (rays[..., 2] < -1e-6)
        with np.errstate(divide="ignore"):
            t_floor = np.where(down, h / -rays[..., 2], np.inf)
        floor_xy = rays[..., :2] * np.where(down, t_floor, 0.0)[..., None]
        own = down & (np.hypot(floor_xy[..., 0], floor_xy[..., 1]) < camera.body_mask_distance)
        labels = np.full((H, W), Material.NONE, np.uint8)
        labels[valid] = Material.BACKGROUND
        labels[own] = Material.OWN_BODY
        depth = np.where(down, t_floor, np.inf).astype(np.float32)
        depth[own] = 0.0
        depth[~valid] = 0.0
        self._base_labels = labels
        self._base_depth = depth
        floor = down & ~own
        self._floor_idx = np.flatnonzero(floor)
        self._floor_x = floor_xy[..., 0].ravel()[self._floor_idx].astype(np.float32)
        self._floor_y = floor_xy[..., 1].ravel()[self._floor_idx].astype(np.float32)
        self.own_mask = own
        self.valid_mask = valid
        # Polar index of the mirror's pixels: sorted by azimuth bin (RCS), so the pixels of a
        # wedge of azimuths are one contiguous slice.
        vflat = np.flatnonzero(valid & ~own)
        az = np.arctan2(rays[..., 1], rays[..., 0]).ravel()[vflat]
        bins = ((az + np.pi) * (_AZ_BINS / (2 * np.pi))).astype(np.int64) % _AZ_BINS
        order = np.argsort(bins, kind="stable")
        self._polar_idx = vflat[order]
        self._polar_start = np.searchsorted(bins[order], np.arange(_AZ_BINS + 1))
        self._noise_tile: NDArray[np.int16] | None = None
        self._noise_scaled: dict[int, NDArray[np.int16]] = {}
        people = [c for c in self.clutter if c.kind == "person"]
        self._people = (
            np.array([[c.x, c.y, c.radius, c.height] for c in people]).reshape(-1, 4),
            np.array([SHIRT_MATERIAL[c.colour] for c in people], np.uint8),
        )

    # ------------------------------------------------------------------ frame
    def render(
        self,
        scene: Scene,
        options: RenderOptions | None = None,
        rng: np.random.Generator | None = None,
    ) -> Frame:
        """Render ``scene``.

        Args:
            scene: what is where (FCS).
            options: degradations; ``None`` for a clean image.
            rng: random generator, needed when ``options.noise_sigma > 0``.

        Returns:
            The frame (image and material labels).
        """
        opts = options or RenderOptions()
        x, y, th = (float(v) for v in scene.camera_pose)
        c, s = np.cos(th), np.sin(th)
        labels = self._base_labels.copy()
        depth = self._base_depth.copy()
        # Floor: RCS floor points -> FCS -> raster cell.
        r = self.raster
        k = 1.0 / r.resolution
        paint_floor(
            labels.reshape(-1),
            self._floor_idx,
            self._floor_x,
            self._floor_y,
            r.cells,
            (x - r.x0) * k,
            c * k,
            -s * k,
            (y - r.y0) * k,
            s * k,
            c * k,
            int(Material.OUTSIDE_FLOOR),
        )

        ctx = _Ctx(self, x, y, c, s, labels, depth)
        self._draw_goals(ctx)
        for k in range(scene.robots.shape[0]):
            rx, ry, _ = scene.robots[k]
            marker = MARKER_MATERIAL[TEAM_MARKERS[int(scene.robot_teams[k])]]
            ctx.robot(rx, ry, scene.robot_radius[k], scene.robot_height[k], marker)
        ctx.people(self._people)
        for item in self.clutter:
            if item.kind != "person":
                ctx.sphere(
                    np.array([item.x, item.y, item.radius]),
                    item.radius,
                    SHIRT_MATERIAL[item.colour],
                )
        ball_box = None
        if scene.ball_pos is not None:
            ball_box = ctx.sphere(scene.ball_pos, scene.ball_radius, Material.BALL)

        lut = palette_lut()
        gain = opts.brightness * np.asarray(opts.colour_gain, dtype=float)
        if not np.allclose(gain, 1.0):
            lut = np.clip(lut * gain[None, None, :], 0, 255).astype(np.uint8)
        image = cv2.LUT(cv2.merge([labels, labels, labels]), lut)
        if opts.ball_shading and ball_box is not None and scene.ball_pos is not None:
            self._shade_ball(image, labels, ball_box, ctx, scene)
        if opts.noise_sigma > 0:
            if rng is None:
                raise ValueError("RenderOptions.noise_sigma > 0 needs an rng (numpy Generator)")
            image = self._add_noise(image, opts.noise_sigma, rng)
        if opts.blur_sigma_px > 0:
            image = cv2.GaussianBlur(image, (0, 0), opts.blur_sigma_px)
        return Frame(image, labels)

    def _draw_goals(self, ctx: _Ctx) -> None:
        g = self.geometry
        gc = g.config.goal
        pw, iw, gh = gc.post_width, gc.inner_width, gc.height
        for goal in (0, 1):
            gx = g.goal_x(goal)
            sign = 1.0 if goal == 1 else -1.0
            colour = GOAL_MATERIAL.get(g.goal_colour(goal), Material.GOAL_WHITE)
            interior = Material.GOAL_NET if colour == Material.GOAL_WHITE else colour
            half = iw / 2 + pw / 2
            xa, xb = sorted((gx, gx + sign * gc.depth))
            ctx.goal_box(np.array([xa, -half, 0.0]), np.array([xb, half, gh]), gx, interior)
            for py in (-half, half):
                ctx.cylinder(gx, py, pw / 2, 0.0, gh, colour)
            ctx.box(
                np.array([gx - pw / 2, -half - pw / 2, gh - pw]),
                np.array([gx + pw / 2, half + pw / 2, gh]),
                colour,
            )

    def _shade_ball(
        self, image: NDArray, labels: NDArray, box: _Box, ctx: _Ctx, scene: Scene
    ) -> None:
        sub_l = labels[box.y0 : box.y1, box.x0 : box.x1]
        m = sub_l == Material.BALL
        if not m.any():
            return
        d = ctx.rays_fcs(box)[m]
        o = ctx.origin
        centre = scene.ball_pos
        t = ray_sphere(o, d, centre, scene.ball_radius)
        t = np.where(np.isfinite(t), t, 0.0)
        nz = np.clip((o[2] + t * d[:, 2] - centre[2]) / scene.ball_radius, -1, 1)
        shade = 0.8 + 0.2 * nz  # lit from above: 0.6 at the bottom, 1.0 at the top
        sub = image[box.y0 : box.y1, box.x0 : box.x1]
        sub[m] = np.clip(sub[m] * shade[:, None], 0, 255).astype(np.uint8)

    def _add_noise(self, image: NDArray, sigma: float, rng: np.random.Generator) -> NDArray:
        H, W = image.shape[:2]
        if self._noise_tile is None:
            # One fixed 1-sigma noise field, read at a random offset and sign per frame:
            # cheap per frame, and the frame depends on ``rng`` alone.
            tile = np.random.default_rng(0).standard_normal((H + 64, W + 64, 3))
            self._noise_tile = (tile * 64).astype(np.int16)
        key = round(sigma * 64)
        scaled = self._noise_scaled.get(key)
        if scaled is None:
            scaled = ((self._noise_tile.astype(np.int32) * key) >> 12).astype(np.int16)
            self._noise_scaled = {key: scaled}
        oy, ox = (int(v) for v in rng.integers(0, 64, size=2))
        noise = scaled[oy : oy + H, ox : ox + W]
        op = cv2.add if rng.uniform() < 0.5 else cv2.subtract
        return op(image, noise, dtype=cv2.CV_8U)


_AZ_BINS = 720  # azimuth bins of the polar pixel index (0.5 deg)
_RING = np.stack([np.cos(np.arange(16) * np.pi / 8), np.sin(np.arange(16) * np.pi / 8)], 1)


def _cylinder_points(cx: float, cy: float, radius: float, z0: float, z1: float) -> NDArray:
    """(48, 3) points on the bottom, middle and top circles of a vertical cylinder (FCS)."""
    ring = np.array([cx, cy]) + radius * _RING
    pts = np.empty((48, 3))
    for i, z in enumerate((z0, (z0 + z1) / 2, z1)):
        pts[16 * i : 16 * i + 16, :2] = ring
        pts[16 * i : 16 * i + 16, 2] = z
    return pts


class _Ctx:
    """Per-frame drawing state: pose, buffers, and shape drawing into bounding boxes."""

    def __init__(
        self,
        r: OmniRenderer,
        x: float,
        y: float,
        c: float,
        s: float,
        labels: NDArray,
        depth: NDArray,
    ) -> None:
        self.r = r
        self.x, self.y, self.c, self.s = x, y, c, s
        self.labels, self.depth = labels, depth
        self.origin = np.array([x, y, r.camera.viewpoint_height])

    def bbox(self, pts_fcs: NDArray) -> _Box | None:
        rel = pts_fcs[:, :2] - [self.x, self.y]
        rcs = np.stack(
            [
                self.c * rel[:, 0] + self.s * rel[:, 1],
                -self.s * rel[:, 0] + self.c * rel[:, 1],
                pts_fcs[:, 2],
            ],
            1,
        )
        px = self.r.camera.points_rcs_to_pixels(rcs)
        ok = np.all(np.isfinite(px), axis=1)
        if not ok.any():
            return None
        px = px[ok]
        cam = self.r.camera
        x0 = max(int(np.floor(px[:, 0].min())) - 3, 0)
        x1 = min(int(np.ceil(px[:, 0].max())) + 4, cam.width)
        y0 = max(int(np.floor(px[:, 1].min())) - 3, 0)
        y1 = min(int(np.ceil(px[:, 1].max())) + 4, cam.height)
        if x1 <= x0 or y1 <= y0:
            return None
        return _Box(y0, y1, x0, x1)

    def rays_fcs(self, b: _Box) -> NDArray:
        d = self.r.rays[b.y0 : b.y1, b.x0 : b.x1]
        out = np.empty_like(d)
        out[..., 0] = self.c * d[..., 0] - self.s * d[..., 1]
        out[..., 1] = self.s * d[..., 0] + self.c * d[..., 1]
        out[..., 2] = d[..., 2]
        return out

    def _paint(self, b: _Box, t: NDArray, mat: NDArray | int) -> None:
        dep = self.depth[b.y0 : b.y1, b.x0 : b.x1]
        lab = self.labels[b.y0 : b.y1, b.x0 : b.x1]
        upd = t < dep
        dep[upd] = t[upd]
        lab[upd] = mat[upd] if isinstance(mat, np.ndarray) else mat

    def cylinder(self, cx: float, cy: float, radius: float, z0: float, z1: float, mat: int) -> None:
        b = self.bbox(_cylinder_points(cx, cy, radius, z0, z1))
        if b is None:
            return
        t, _ = ray_vertical_cylinder(self.origin, self.rays_fcs(b), cx, cy, radius, z0, z1)
        self._paint(b, t, mat)

    def robot(self, cx: float, cy: float, radius: float, height: float, marker: int) -> None:
        b = self.bbox(_cylinder_points(cx, cy, radius, 0.0, height))
        if b is None:
            return
        t, z = ray_vertical_cylinder(self.origin, self.rays_fcs(b), cx, cy, radius, 0.0, height)
        band = (z >= height - MARKER_BAND[0]) & (z <= height - MARKER_BAND[1]) | (z == height)
        self._paint(b, t, np.where(band, marker, Material.ROBOT).astype(np.uint8))

    def people(self, people: tuple[NDArray, NDArray]) -> None:
        """Spectators, each a cylinder of its height (legs to half of it, shirt to 85 %, head
        above), drawn over its wedge of azimuths from the polar pixel index (compiled)."""
        xyr, shirts = people
        if len(xyr) == 0:
            return
        r = self.r
        paint_people(
            self.labels.reshape(-1),
            self.depth.reshape(-1),
            r.rays.reshape(-1, 3),
            r._polar_idx,
            r._polar_start,
            xyr,
            shirts,
            np.array([self.x, self.y, np.arctan2(self.s, self.c)]),
            float(self.origin[2]),
            int(Material.TROUSERS),
            int(Material.SKIN),
            float(np.radians(0.5)),
        )

    def sphere(self, centre: NDArray, radius: float, mat: int) -> _Box | None:
        corners = centre + radius * np.array(
            [[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)]
        )
        b = self.bbox(corners)
        if b is None:
            return None
        self._paint(b, ray_sphere(self.origin, self.rays_fcs(b), centre, radius), mat)
        return b

    def box(self, lo: NDArray, hi: NDArray, mat: int) -> None:
        corners = np.array(
            [[a, b_, c] for a in (lo[0], hi[0]) for b_ in (lo[1], hi[1]) for c in (lo[2], hi[2])]
        )
        b = self.bbox(corners)
        if b is None:
            return
        t, _ = ray_box(self.origin, self.rays_fcs(b), lo, hi)
        self._paint(b, t, mat)

    def goal_box(self, lo: NDArray, hi: NDArray, mouth_x: float, interior: int) -> None:
        """The goal's volume: seen through its mouth (the face at ``mouth_x``) it shows
        ``interior``; any other face shows the goal's exterior."""
        corners = np.array(
            [[a, b_, c] for a in (lo[0], hi[0]) for b_ in (lo[1], hi[1]) for c in (lo[2], hi[2])]
        )
        b = self.bbox(corners)
        if b is None:
            return
        d = self.rays_fcs(b)
        t, axis = ray_box(self.origin, d, lo, hi)
        mouth_side = (self.origin[0] - mouth_x) * (lo[0] + hi[0] - 2 * mouth_x) < 0
        through_mouth = (axis == 0) & mouth_side
        mat = np.where(through_mouth, interior, Material.GOAL_EXTERIOR).astype(np.uint8)
        self._paint(b, np.where(np.isfinite(t), t, INF), mat)
