"""A robot's tuning for the world it plays in: its belief about its own sensing, as data.

A tuning preset (``core/presets/tuning-<name>.toml``; ``base = "<other>"`` inherits) holds what
a team measures and sets on its robots at a venue: how noisy the goal-post bearings are, how
far line-matching fixes are off beyond their white noise (mirror, tilt, field as built), how
the gates stand (``[localizer]``), and the sensor model each sighting's covariance comes from
(``[sensor]``, ``worldmodel.SensorModel``), which the station fuses with. It is the robots' own
data; the simulator's truth (a realism profile, ``core.realism``) never reaches a robot. A
realism profile names the tuning that fits its world (``RealismProfile.robot_tuning``), as a
team tunes for the hall it plays in.

``default`` sets nothing: the robots run on their built-in defaults (tuned on the shipped
calibration's clean camera). Every value left out keeps the default.

Units: SI (m), angles in degrees at this edge only.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from pydantic import Field

from omnisoccer.core.config import ConfigModel, load_preset, preset_names
from omnisoccer.localization.localizer import LocalizerParams
from omnisoccer.worldmodel.sensor import SensorModel


class LocalizerTuning(ConfigModel):
    """Localization's beliefs; ``None`` keeps the default.

    Attributes:
        goal_bearing_sigma_deg: a goal post's bearing noise, for triangulation (deg).
        max_triangulation_residual_deg: triangulations fitting the bearings worse are dropped
            (deg).
        line_point_sigma_m: a line point's white noise, 1 sigma (m).
        line_cov_inflation: factor on a line fix's covariance for the errors that do not
            average out over its points (mirror, camera tilt, the field as built).
        gate_chi2: the pose filter's Mahalanobis-squared gate for a fix.
        line_systematic_m: a near line point's error that does not average out over a fix's
            points (m, 1 sigma; scaled up for far points, ``LineMatchParams.systematic_m``).
        line_iterations: RPROP iterations of a tracking line fit with many points
            (``LineMatchParams.iterations``): fewer cost less CPU per frame and leave the fit
            farther from its optimum (``scripts/line_fit_convergence.py`` measures both).
    """

    goal_bearing_sigma_deg: float | None = Field(default=None, gt=0.0, le=20.0)
    max_triangulation_residual_deg: float | None = Field(default=None, gt=0.0, le=45.0)
    line_point_sigma_m: float | None = Field(default=None, gt=0.0, le=1.0)
    line_cov_inflation: float | None = Field(default=None, ge=1.0, le=1000.0)
    gate_chi2: float | None = Field(default=None, gt=0.0, le=1000.0)
    line_systematic_m: float | None = Field(default=None, ge=0.0, le=1.0)
    line_iterations: int | None = Field(default=None, ge=1, le=200)
    mirror_calibration: bool | None = None


class SensorTuning(ConfigModel):
    """The robot's sensor model for its sightings; ``None`` keeps the shipped one.

    Attributes:
        ball_sigma_poly_m: the ball's radial sigma ``a d^2 + b d + c`` (m) as ``[a, b, c]``.
        bearing_sigma_deg: the bearing sigma of balls and obstacles (deg).
        obstacle_sigma_poly_m: an obstacle centre's radial sigma law (default: 1.5 times the
            ball's).
    """

    ball_sigma_poly_m: tuple[float, float, float] | None = None
    bearing_sigma_deg: float | None = Field(default=None, ge=0.0, le=30.0)
    obstacle_sigma_poly_m: tuple[float, float, float] | None = None


class RobotTuning(ConfigModel):
    """A robot tuning preset (see the module docstring)."""

    name: str
    description: str = ""
    localizer: LocalizerTuning = LocalizerTuning()
    sensor: SensorTuning = SensorTuning()

    def sensor_model(self, base: SensorModel) -> SensorModel:
        """The sensor model of this tuning's law, or ``base`` when it sets none."""
        t = self.sensor
        if t.ball_sigma_poly_m is None:
            return base
        bearing = math.radians(t.bearing_sigma_deg) if t.bearing_sigma_deg is not None else 0.0
        return SensorModel.from_law(
            t.ball_sigma_poly_m, bearing, obstacle_radial=t.obstacle_sigma_poly_m
        )

    def localizer_params(self, base: LocalizerParams) -> LocalizerParams:
        """``base`` with this tuning's localizer values in place (``base`` itself if none)."""
        t = self.localizer
        top: dict = {}
        if t.goal_bearing_sigma_deg is not None:
            top["sigma_bearing"] = math.radians(t.goal_bearing_sigma_deg)
        if t.max_triangulation_residual_deg is not None:
            top["max_triangulation_residual_rad"] = math.radians(t.max_triangulation_residual_deg)
        lines: dict = {}
        if t.line_point_sigma_m is not None:
            lines["point_sigma"] = t.line_point_sigma_m
        if t.line_cov_inflation is not None:
            lines["cov_inflation"] = t.line_cov_inflation
        if t.line_systematic_m is not None:
            lines["systematic_m"] = t.line_systematic_m
        if t.line_iterations is not None:
            lines["iterations"] = t.line_iterations
        if lines:
            top["lines"] = dataclasses.replace(base.lines, **lines)
        if t.mirror_calibration is not None:
            top["calibration"] = dataclasses.replace(base.calibration, enabled=t.mirror_calibration)
        if t.gate_chi2 is not None:
            top["ekf"] = dataclasses.replace(base.ekf, gate_chi2=t.gate_chi2)
        return dataclasses.replace(base, **top) if top else base


def load_tuning(name_or_path: str | Path = "default") -> RobotTuning:
    """A robot tuning preset by name (``default``, ``realistic``) or from a TOML file.

    Raises:
        ConfigError: unknown name, bad TOML, or a bad value (file, key, value and reason).
    """
    return load_preset("tuning", RobotTuning, name_or_path)


def tuning_presets() -> list[str]:
    """Names of the shipped robot tuning presets."""
    return preset_names("tuning")
