"""The world a realism profile (:mod:`omnisoccer.core.realism`) describes, drawn for one match.

What the robots' software believes (the nominal field and robot presets, the shipped camera
calibration) stays as it is; this module makes the world differ from it:

- :func:`as_built` draws the field as built and each robot's body (motor constants, wheel
  radii, kick spread, actuation delay) off their presets, and the carpet's grip over the
  field, once per match; :func:`simulator_in` also sets the bumps that lift wheels;
- :func:`detection_calibration` is the fast detection model's noise under the profile;
- :func:`render_options` is the renderer's light and degradations under the profile (for
  ``--camera images``): noise, blur, the hall's brightness, a gradient and spots of light,
  motion blur, flicker, white-balance drift, vignetting, and each robot's mirror as built
  (the world's tilt and turn, and an offset of a few mm);
- :class:`CameraDistortion` moves each frame's detections as a real camera would, with errors
  that do not average out: each robot's mirror tilted and turned off its calibration, the camera
  tilting under the robot's acceleration, close obstacles seen as one, and wild frames.

Mirror tilt. A floor point at distance ``d`` is seen at elevation ``alpha = atan(h / d)`` below
the horizon from a camera at height ``h``. A mirror axis tilted by ``tau`` (rad, a vector in the
robot frame) shifts the elevation of a point at bearing ``beta`` by ``tau . (cos beta, sin
beta)``; the pipeline's distance table reads ``d' = h / tan(alpha + tau_r)``, so far points move
most (``dd ~ -d^2 / h * tau_r``: 0.3 deg moves a point at 4 m by about 12 cm at ``h = 0.7 m``).
Under acceleration ``a`` (m/s^2, robot frame) the camera tilts by ``k a`` more. A mirror turned
by ``psi`` about its axis adds ``psi`` to every bearing.

Random draws come from the profile's own stream (:func:`realism_rng`), so the other streams of
a match are the same under every profile, and an ideal profile draws nothing.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.config import FieldConfig, RobotConfig, SimConfig
from omnisoccer.core.realism import ImageRealism, RealismProfile
from omnisoccer.hal.detections import BallDetection, Detections, ObstacleDetection
from omnisoccer.sim.camera.exposure import MirrorMount
from omnisoccer.sim.camera.render import RenderOptions
from omnisoccer.sim.camera.sensing import DistortionTables, distorted_line_points, radial_many
from omnisoccer.sim.traction import Carpet, WheelBumps
from omnisoccer.vision.noise import NoiseCalibration

if TYPE_CHECKING:
    from omnisoccer.sim.simulator import Simulator

#: Salt of the realism streams: ``default_rng([seed, REALISM_SALT, stream])``.
REALISM_SALT = 48611

#: Stream numbers of :func:`realism_rng`.
STREAM_WORLD, STREAM_CAMERA, STREAM_LIGHT = 0, 1, 2
#: The rendered cameras' own draws (mirror offsets, flicker phases, white-balance walks).
STREAM_IMAGES = 4
#: The motion's streams (numbered from 10): the carpet's grip, the bumps under the robots.
STREAM_CARPET, STREAM_BUMPS = 10, 11


def realism_rng(seed: int, stream: int) -> np.random.Generator:
    """The realism stream ``stream`` of a match seeded with ``seed``."""
    return np.random.default_rng([int(seed), REALISM_SALT, int(stream)])


@dataclass(frozen=True)
class AsBuilt:
    """The world as built for one match.

    Attributes:
        field: the field as built (its dimensions off the nominal ones).
        robots: each robot's body as built.
        delay_ticks: each robot's actuation delay, in control ticks.
        mirror_tilt: (N, 2) each robot's mirror tilt (rad, robot frame x/y components).
        mirror_rotation: (N,) each robot's mirror turn about its axis (rad).
        carpet: the carpet's grip over the field (``None``: uniform, the presets' friction).
    """

    field: FieldConfig
    robots: tuple[RobotConfig, ...]
    delay_ticks: tuple[int, ...]
    mirror_tilt: NDArray[np.float64]
    mirror_rotation: NDArray[np.float64]
    carpet: Carpet | None = None


def _scaled(model, rng: np.random.Generator, sigma: float, names: Sequence[str]):
    """``model`` with each named field times ``1 + sigma * N(0, 1)`` (a pydantic model)."""
    return model.model_copy(
        update={n: getattr(model, n) * (1.0 + sigma * rng.standard_normal()) for n in names}
    )


def _field_as_built(field: FieldConfig, sigma: float, rng: np.random.Generator) -> FieldConfig:
    """Every dimension of ``field`` off by ``N(0, sigma)`` metres (the same draws each time)."""

    def off(v: float) -> float:
        return v + sigma * rng.standard_normal()

    return FieldConfig.model_validate(
        {
            **field.model_dump(),
            "length": off(field.length),
            "width": off(field.width),
            "centre_circle_radius": off(field.centre_circle_radius),
            "goal_area": {"depth": off(field.goal_area.depth), "width": off(field.goal_area.width)},
            "penalty_area": {
                "depth": off(field.penalty_area.depth),
                "width": off(field.penalty_area.width),
            },
            "penalty_mark_distance": off(field.penalty_mark_distance),
            "goal": {**field.goal.model_dump(), "inner_width": off(field.goal.inner_width)},
        }
    )


def _robot_as_built(robot: RobotConfig, profile: RealismProfile, rng) -> RobotConfig:
    m = profile.motion
    motor = _scaled(
        robot.motor, rng, m.motor_constant_spread, ("torque_constant", "back_emf_constant")
    )
    wheels = _scaled(robot.wheels, rng, m.wheel_radius_spread, ("radius",))
    free = robot.free_wheels
    if free is not None:
        free = _scaled(free, rng, m.wheel_radius_spread, ("radius",))
    kickers = robot.kickers
    if m.kick_speed_spread is not None:
        kickers = kickers.model_copy(update={"speed_noise": m.kick_speed_spread})
    return robot.model_copy(
        update={"motor": motor, "wheels": wheels, "free_wheels": free, "kickers": kickers}
    )


def as_built(
    profile: RealismProfile,
    field: FieldConfig,
    robots: Sequence[RobotConfig],
    control_dt: float,
    seed: int,
) -> AsBuilt:
    """Draw the field and the robots as built under ``profile`` for a match seeded ``seed``.

    An ideal profile returns the nominal objects themselves (no draws).
    """
    n = len(robots)
    if profile.is_ideal:
        return AsBuilt(field, tuple(robots), (0,) * n, np.zeros((n, 2)), np.zeros(n))
    rng = realism_rng(seed, STREAM_WORLD)
    s = profile.systematic
    built_field = _field_as_built(field, s.field_dimension_sigma_m, rng)
    built = tuple(_robot_as_built(r, profile, rng) for r in robots)
    lo, hi = profile.motion.actuation_delay_s
    delays = tuple(round(rng.uniform(lo, hi) / control_dt) for _ in range(n))
    tilt = rng.standard_normal((n, 2)) * math.radians(s.mirror_tilt_sigma_deg) / math.sqrt(2)
    rotation = rng.standard_normal(n) * math.radians(s.mirror_rotation_sigma_deg)
    return AsBuilt(built_field, built, delays, tilt, rotation, _carpet(profile, built_field, seed))


def _carpet(profile: RealismProfile, field: FieldConfig, seed: int) -> Carpet | None:
    """The carpet's grip (field and safety border) from its own stream; ``None`` when the
    profile keeps it uniform."""
    m = profile.motion
    if m.friction_spread == 0.0:
        return None
    half = (field.length / 2 + field.border, field.width / 2 + field.border)
    return Carpet.draw(half, m.friction_cell_m, m.friction_spread, realism_rng(seed, STREAM_CARPET))


def simulator_in(
    profile: RealismProfile,
    field: FieldConfig,
    robots: Sequence[RobotConfig],
    teams: Sequence[int],
    sim_config: SimConfig,
    sim_seed: int | np.random.Generator,
    seed: int,
) -> tuple[Simulator, AsBuilt]:
    """A simulator of the world ``profile`` draws (:func:`as_built`) for a match seeded
    ``seed``: the field and robots as built, each robot's actuation delay set; ``sim_seed`` is
    the simulator's own stream. Under an ideal profile it is the simulator of the presets."""
    from omnisoccer.sim.simulator import Simulator

    world = as_built(profile, field, robots, 1.0 / sim_config.control_hz, seed)
    sim = Simulator(world.field, list(world.robots), list(teams), sim_config, seed=sim_seed)
    if any(world.delay_ticks):
        sim.set_actuation_delay(world.delay_ticks)
    if world.carpet is not None:
        sim.set_carpet(world.carpet)
    m = profile.motion
    if m.bumps_per_minute > 0:
        sim.set_bumps(
            WheelBumps(
                sim.wheels,
                m.bumps_per_minute,
                m.bump_duration_s,
                m.bump_load_left,
                m.bump_free_wheel_share,
                realism_rng(seed, STREAM_BUMPS),
                free_stops=m.bump_free_wheel_stops,
            )
        )
    return sim, world


def detection_calibration(
    profile: RealismProfile, base: NoiseCalibration, camera_hz: float
) -> NoiseCalibration:
    """The fast model's noise under ``profile``: ``base`` (the pipeline-measured calibration)
    with the profile's laws in place of its values; ``base`` itself when the profile sets
    none. Distance laws become tables on a 0.25 m grid to the ball's range."""
    d = profile.detections
    changes: dict = {}
    rng_max = d.ball_range_max_m if d.ball_range_max_m is not None else base.ball_range_max_m
    grid = tuple(float(x) for x in np.arange(0.25, max(rng_max, 1.0) + 1e-9, 0.25))
    if d.ball_sigma_poly_m is not None:
        a, b, c = d.ball_sigma_poly_m
        sig = tuple(a * x * x + b * x + c for x in grid)
        changes |= {"ball_sigma_d": grid, "ball_sigma_m": sig}
        changes |= {"robot_sigma_d": grid, "robot_sigma_m": sig}
    if d.bearing_sigma_deg is not None:
        changes["ball_bearing_sigma"] = math.radians(d.bearing_sigma_deg)
        changes["robot_bearing_sigma"] = math.radians(d.bearing_sigma_deg)
    if d.post_sigma_deg is not None:  # a post's bearing: the same camera, coloured or white
        sigma = (math.radians(d.post_sigma_deg),)
        changes |= {"post_sigma_d": (1.0,), "post_sigma_rad": sigma}
        changes |= {"white_post_sigma_d": (1.0,), "white_post_sigma_rad": sigma}
    if d.post_miss is not None:  # white goals: the profile's miss rate is a floor under the
        # pipeline's measured misses by distance (which grow to all beyond its reach)
        changes["white_miss_p"] = tuple(max(p, d.post_miss) for p in base.white_miss_p)
    if d.ball_miss_near is not None or d.ball_miss_far is not None:
        near = d.ball_miss_near if d.ball_miss_near is not None else 0.0
        far = d.ball_miss_far if d.ball_miss_far is not None else near
        changes |= {"ball_miss_d": (1.0, float(rng_max)), "ball_miss_p": (near, far)}
    if d.ball_range_max_m is not None:
        changes["ball_range_max_m"] = d.ball_range_max_m
    if d.false_balls_per_s is not None:
        changes["ball_false_in_field"] = d.false_balls_per_s / camera_hz
    if d.false_balls_outside_per_frame is not None:
        # The same spread in distance, scaled to the profile's rate.
        scale = d.false_balls_outside_per_frame / max(base.ball_false_outside, 1e-12)
        changes["ball_false_outside"] = d.false_balls_outside_per_frame
        changes["ball_false_out_density"] = tuple(scale * x for x in base.ball_false_out_density)
    if d.line_keep is not None:  # of the points the clean pipeline finds, at every range
        changes["line_keep_p"] = tuple(d.line_keep * p for p in base.line_keep_p)
    for key, value in (
        ("robot_miss", d.obstacle_miss),
        ("post_miss", d.post_miss),
        ("line_range_max_m", d.line_range_max_m),
    ):
        if value is not None:
            changes[key] = value
    if not changes:
        return base
    return dataclasses.replace(base, **changes, source=f"{base.source} + realism {profile.name}")


def render_options(
    profile: RealismProfile,
    base: RenderOptions,
    half_size: tuple[float, float],
    seed: int,
    world: AsBuilt | None = None,
) -> RenderOptions:
    """The renderer's options under ``profile``: ``base`` (the match's) with the profile's
    noise, blur and brightness, and light across the field drawn once for the match (a
    gradient of ``light_gradient_per_m`` in a random direction, ``light_spots`` spots or dark
    patches anywhere on the field of half size ``half_size`` (m)); the exposure's effects
    (motion blur, flicker, white-balance drift, vignetting) with a seed of the cameras' own
    draws; and, given the ``world`` as built, each robot's mirror as built (its tilt and turn,
    and an offset of ``mirror_offset_sigma_m``), and the camera's tilt per m/s^2 of the
    robot's acceleration (``systematic.tilt_per_accel_deg``). ``base`` itself when the profile
    sets nothing for images, the world's mirrors sit as calibrated and the camera does not
    tilt."""
    im = profile.images
    mirrors_off = world is not None and (world.mirror_tilt.any() or world.mirror_rotation.any())
    if im == ImageRealism() and not mirrors_off and profile.systematic.tilt_per_accel_deg == 0:
        return base
    rng = realism_rng(seed, STREAM_LIGHT)
    changes: dict = {}
    for key, value in (
        ("noise_sigma", im.noise_sigma),
        ("blur_sigma_px", im.blur_sigma_px),
        ("brightness", im.brightness),
    ):
        if value is not None:
            changes[key] = value
    if im.light_gradient_per_m > 0:
        a = rng.uniform(-math.pi, math.pi)
        changes["light_gradient"] = (
            im.light_gradient_per_m * math.cos(a),
            im.light_gradient_per_m * math.sin(a),
        )
    if im.light_spots:
        hx, hy = half_size
        changes["light_spots"] = tuple(
            (
                float(rng.uniform(-hx, hx)),
                float(rng.uniform(-hy, hy)),
                im.light_spot_sigma_m,
                float(im.light_spot_amplitude * rng.uniform(-1.0, 1.0)),
            )
            for _ in range(im.light_spots)
        )
    own = realism_rng(seed, STREAM_IMAGES)
    changes["image_seed"] = int(own.integers(0, 2**62))
    changes |= {
        "motion_blur": im.motion_blur,
        "flicker_amplitude": im.flicker_amplitude,
        "flicker_hz": im.flicker_hz,
        "white_balance_walk_per_min": im.white_balance_walk_per_min,
        "white_balance_bound": im.white_balance_bound,
        "vignetting": im.vignetting,
    }
    if profile.systematic.tilt_per_accel_deg > 0:
        changes["tilt_per_accel"] = math.radians(profile.systematic.tilt_per_accel_deg)
    if world is not None:
        n = len(world.mirror_rotation)
        offsets = own.standard_normal((n, 2)) * im.mirror_offset_sigma_m
        changes["mounts"] = tuple(
            MirrorMount(
                (float(world.mirror_tilt[r, 0]), float(world.mirror_tilt[r, 1])),
                float(world.mirror_rotation[r]),
                (float(offsets[r, 0]), float(offsets[r, 1])),
            )
            for r in range(n)
        )
    return dataclasses.replace(base, **changes)


def body_acceleration(
    twists: NDArray[np.float64],
    previous: NDArray[np.float64],
    headings: NDArray[np.float64],
    dt: float,
) -> NDArray[np.float64]:
    """(N, 2) each robot's acceleration (m/s^2) in its own frame: the change of its velocity
    ``twists[:, :2]`` (FCS, m/s) since ``previous`` ``dt`` (s) ago, turned by its heading
    ``headings`` (rad), which tilts its camera (:class:`CameraDistortion`)."""
    a = (np.asarray(twists)[:, :2] - np.asarray(previous)[:, :2]) / dt
    c, s = np.cos(headings), np.sin(headings)
    return np.column_stack([c * a[:, 0] + s * a[:, 1], -s * a[:, 0] + c * a[:, 1]])


def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % (2.0 * math.pi)


class CameraDistortion:
    """Each robot's camera errors that do not average out (see the module docstring).

    Args:
        profile: the realism profile.
        world: the world as built (each robot's mirror tilt and turn).
        seed: the match seed (its camera realism stream).
    """

    def __init__(self, profile: RealismProfile, world: AsBuilt, seed: int) -> None:
        self.profile = profile
        self.tilt = world.mirror_tilt
        self.rotation = world.mirror_rotation
        s, d = profile.systematic, profile.detections
        self.height = s.camera_height_m
        self.tilt_per_accel = math.radians(s.tilt_per_accel_deg)
        self.merge_gap = d.obstacle_merge_gap_m
        self.wild_rate, self.wild_sigma = d.wild_frame_rate, math.radians(d.wild_frame_deg)
        self.latency = d.latency_s
        self.jitter = d.latency_jitter_s
        self.rng = realism_rng(seed, STREAM_CAMERA)
        self.wild_frames = 0
        self._tables: DistortionTables | None = None

    def tables(self) -> DistortionTables:
        """These errors packed for the compiled sensing call (``sim.camera.sensing``), which
        draws from :attr:`rng` what :meth:`apply` and :meth:`latency_s` draw, in their order."""
        if self._tables is None:
            scalars = [
                self.height,
                self.tilt_per_accel,
                self.merge_gap,
                self.wild_rate,
                self.wild_sigma,
                math.nan if self.latency is None else self.latency,
                self.jitter,
            ]
            self._tables = DistortionTables(
                True,
                np.ascontiguousarray(self.tilt, dtype=float),
                np.ascontiguousarray(self.rotation, dtype=float),
                np.array(scalars, float),
            )
        return self._tables

    def latency_s(self, nominal: float) -> float:
        """One frame's capture-to-use latency (s): the profile's, with its jitter."""
        base = nominal if self.latency is None else self.latency
        if self.jitter == 0.0:
            return base
        return base + self.jitter * (2.0 * self.rng.random() - 1.0)

    def _radial(self, bearing: NDArray, dist: NDArray, tilt: NDArray) -> NDArray:
        """Distances (m) read through a mirror tilted by ``tilt`` (2,) (rad): a sighting at
        ``bearing`` (rad), ``dist`` (m) is seen at the elevation ``atan2(h, dist)`` plus the
        tilt along its bearing, ``t0 cos b + t1 sin b``, which the camera reads back as the
        floor distance ``h / tan(elevation)``; NaN where the elevation falls to the minimum
        (the point leaves the floor). Scalar maths per sighting (``sensing.radial_many``, the
        batched kernel's), the same floats on every CPU."""
        return radial_many(
            np.ascontiguousarray(bearing, dtype=float),
            np.ascontiguousarray(dist, dtype=float),
            float(tilt[0]),
            float(tilt[1]),
            self.height,
        )

    def apply(self, robot: int, det: Detections, accel_rcs: NDArray[np.float64]) -> Detections:
        """Robot ``robot``'s detections ``det`` (RCS) as its real camera would give them, with
        the robot accelerating at ``accel_rcs`` (2,) (m/s^2, robot frame) at capture."""
        tilt = self.tilt[robot] + self.tilt_per_accel * np.asarray(accel_rcs, float)
        turn = float(self.rotation[robot])
        if self.wild_rate and self.rng.random() < self.wild_rate:
            turn += self.wild_sigma * self.rng.standard_normal()
            self.wild_frames += 1
        balls = []
        if det.balls:
            b = np.array([[x.bearing, x.distance] for x in det.balls])
            dist = self._radial(b[:, 0], b[:, 1], tilt)
            balls = [
                BallDetection(_wrap(x.bearing + turn), float(r), x.confidence)
                for x, r in zip(det.balls, dist.tolist(), strict=True)
                if math.isfinite(r)
            ]
        goals = tuple(
            dataclasses.replace(
                g,
                left_bearing=_wrap(g.left_bearing + turn),
                right_bearing=_wrap(g.right_bearing + turn),
            )
            for g in det.goals
        )
        obstacles = self._obstacles(det.obstacles, tilt, turn)
        pts = det.line_points_rcs
        if len(pts):  # each point's bearing and distance as above, then turned
            pts = distorted_line_points(pts, tilt[0], tilt[1], self.height, turn)
        return Detections(
            t=det.t, balls=tuple(balls), goals=goals, obstacles=obstacles, line_points_rcs=pts
        )

    def _obstacles(
        self, obstacles: Sequence[ObstacleDetection], tilt: NDArray, turn: float
    ) -> tuple[ObstacleDetection, ...]:
        """Obstacles through the tilted mirror, close ones merged into one."""
        if not obstacles:
            return ()
        b = np.array([[o.bearing, o.distance] for o in obstacles])
        dist = self._radial(b[:, 0], b[:, 1], tilt)
        seen = [
            (o, float(r)) for o, r in zip(obstacles, dist.tolist(), strict=True) if math.isfinite(r)
        ]
        seen.sort(key=lambda p: p[0].bearing)
        out: list[ObstacleDetection] = []
        for o, r in seen:
            o = dataclasses.replace(o, bearing=_wrap(o.bearing + turn), distance=r)
            if out and self.merge_gap > 0 and _gap(out[-1], o) < self.merge_gap:
                out[-1] = _merge(out[-1], o)
            else:
                out.append(o)
        return tuple(out)


def _gap(a: ObstacleDetection, b: ObstacleDetection) -> float:
    """Floor distance between two obstacles' bodies (m)."""
    pa, pb = a.position_rcs, b.position_rcs
    return float(np.hypot(*(pa - pb))) - 0.5 * (a.width + b.width)


def _merge(a: ObstacleDetection, b: ObstacleDetection) -> ObstacleDetection:
    """One obstacle where the camera sees ``a`` and ``b`` as a single blob."""
    mid = 0.5 * (a.position_rcs + b.position_rcs)
    span = float(np.hypot(*(a.position_rcs - b.position_rcs)))
    return ObstacleDetection(
        bearing=math.atan2(mid[1], mid[0]),
        distance=float(np.hypot(*mid)),
        width=span + 0.5 * (a.width + b.width),
        confidence=min(a.confidence, b.confidence),
        team=a.team if a.team == b.team else None,
    )
