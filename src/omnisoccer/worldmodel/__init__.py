"""World model: ball and opponent trackers, ground-station fusion, each robot's local model.

Trackers
    BallTracker, CvParams, BALL_PARAMS, cambada_sigma, ObstacleTracker, TrackParams
Sightings
    observation_from_detections, sighting_sigma, SensorModel
Fusion
    StationFusion, FusionParams, KnownRobots, STATION_BALL_PARAMS, ball_owner
Local model
    LocalWorldModel, LocalParams
Errors
    TrackerError, FusionError, SensorModelError
"""

from omnisoccer.worldmodel.fusion import (
    STATION_BALL_PARAMS,
    FusionError,
    FusionParams,
    KnownRobots,
    StationFusion,
    ball_owner,
)
from omnisoccer.worldmodel.kalman import (
    BALL_PARAMS,
    BallTracker,
    CvParams,
    TrackerError,
    cambada_sigma,
)
from omnisoccer.worldmodel.local import LocalParams, LocalWorldModel
from omnisoccer.worldmodel.sensor import SensorModel, SensorModelError
from omnisoccer.worldmodel.sightings import observation_from_detections, sighting_sigma
from omnisoccer.worldmodel.tracks import ObstacleTracker, TrackParams

__all__ = [  # noqa: RUF022 - grouped by topic (STYLE.md)
    # trackers
    "BALL_PARAMS",
    "BallTracker",
    "CvParams",
    "ObstacleTracker",
    "TrackParams",
    "cambada_sigma",
    # sightings
    "observation_from_detections",
    "sighting_sigma",
    "SensorModel",
    # fusion
    "STATION_BALL_PARAMS",
    "FusionParams",
    "KnownRobots",
    "StationFusion",
    "ball_owner",
    # local model
    "LocalParams",
    "LocalWorldModel",
    # errors
    "FusionError",
    "SensorModelError",
    "TrackerError",
]
