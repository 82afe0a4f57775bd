"""Each robot's camera as the monitor shows it: the frame, its detections drawn over it, JPEG.

:class:`RobotCameras` reads an in-process :class:`omnisoccer.match.Match` (duck-typed) and
makes one :class:`CameraShot` per request, in the match process, only for the robots a client
watches (``GET /api/camera?robot=I``, :mod:`omnisoccer.monitor.app`):

- a robot **on images** (``--camera images`` / ``images:0,4``): the newest frame its vision
  pipeline ran on (``RobotAgent.last_image``) with the pipeline's detections of that frame
  drawn over it (:func:`omnisoccer.vision.annotate.annotate`; a frame the pipeline refused is
  shown bare, with the reason);
- a robot **on the detection model**: it has no camera image. The monitor renders one for it
  on demand (the match's synthetic camera, from the truth at this instant, with a generator of
  its own: the match's draws are untouched) and draws the model's newest detections over it,
  labelled as such: what the model hands the robot, against what the camera would see. The
  detections are from the frame captured up to one camera period plus latency (about 0.1 s)
  earlier, so on a fast robot they lag the rendered image by a few centimetres.

Nothing here changes the match: it reads truth, the agents' last frames and detections.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from omnisoccer.hal.detections import Detections

JPEG_QUALITY = 85
_TEAM = ("home", "away")


@dataclass(frozen=True)
class CameraShot:
    """One robot's camera view, ready to send.

    Attributes:
        robot: match-wide robot index.
        t: capture time of the image (s, simulation time); NaN when there is none.
        source: ``"images"`` (the robot's own frame) or ``"model"`` (rendered for the monitor,
            the detection model's detections drawn).
        image: JPEG bytes of the annotated (H, W) image, or None (see ``error``).
        detections_t: capture time of the detections drawn (s; NaN: none drawn).
        error: why there is no image, or what is special about it ("" if nothing).
    """

    robot: int
    t: float
    source: str
    image: bytes | None
    detections_t: float = math.nan
    error: str = ""

    def header(self) -> dict[str, Any]:
        """Everything but the bytes (JSON-able; NaN becomes None)."""
        return {
            "robot": self.robot,
            "t": None if math.isnan(self.t) else self.t,
            "source": self.source,
            "detections_t": None if math.isnan(self.detections_t) else self.detections_t,
            "error": self.error,
        }


def encode_jpeg(image: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    """JPEG bytes of an RGB image (H, W, 3) uint8 (OpenCV's encoder)."""
    import cv2  # on first use: the web process, which imports this package, never needs it

    ok, buf = cv2.imencode(
        ".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality]
    )
    if not ok:
        raise ValueError(f"encode_jpeg: OpenCV could not encode an image of shape {image.shape}")
    return buf.tobytes()


class RobotCameras:
    """The camera views of an in-process match's robots (see the module docs).

    Args:
        match: an :class:`omnisoccer.match.Match` (``sim``, ``agents``, ``config``,
            ``image_robots``; ``renderer`` when some robot is on images).
        seed: seed of the monitor's own generator (sensor noise of the frames it renders).
    """

    def __init__(self, match: Any, seed: int = 0) -> None:
        self.match = match
        self.rng = np.random.default_rng(seed)
        self._image_robots = frozenset(int(i) for i in getattr(match, "image_robots", ()))
        self._camera = None  # the camera model detections are drawn with (model robots)
        self._renderer = None
        self._options = None

    @property
    def n_robots(self) -> int:
        return len(self.match.agents)

    def robots(self) -> list[dict[str, Any]]:
        """The robots a client may watch: index, team, number in the team (as the page
        shows it) and camera source."""
        team_of = self.match.sim.team_of
        counts = [0, 0]
        out = []
        for i in range(self.n_robots):
            team = int(team_of[i])
            counts[team] += 1
            source = "images" if i in self._image_robots else "model"
            out.append({"robot": i, "team": _TEAM[team], "id": counts[team], "source": source})
        return out

    def shot(self, robot: int) -> CameraShot:
        """Robot ``robot``'s camera view now.

        Raises:
            IndexError: ``robot`` is not a robot of this match.
        """
        if not 0 <= robot < self.n_robots:
            raise IndexError(f"robot {robot}: not a robot of this match (0..{self.n_robots - 1})")
        if robot in self._image_robots:
            return self._own_frame(robot)
        return self._rendered(robot)

    def _own_frame(self, robot: int) -> CameraShot:
        from omnisoccer.vision.annotate import annotate

        agent = self.match.agents[robot]
        last = getattr(agent, "last_image", None)
        if last is None:
            return CameraShot(robot, math.nan, "images", None, error="no camera frame yet")
        frame, det = last
        camera = agent.vision.camera
        if det is None:  # refused by the pipeline: the frame bare, and why
            reason = agent.vision.stats.last_error or "refused by the pipeline"
            shape = getattr(getattr(frame, "image", None), "shape", None)
            if shape is None or tuple(shape) != (camera.height, camera.width, 3):
                return CameraShot(robot, float(frame.t), "images", None, error=reason)
            return CameraShot(
                robot, float(frame.t), "images", encode_jpeg(frame.image), error=reason
            )
        image = annotate(frame.image, det, camera)
        return CameraShot(robot, float(frame.t), "images", encode_jpeg(image), float(det.t))

    def _rendered(self, robot: int) -> CameraShot:
        from omnisoccer.sim.camera.scene import Scene
        from omnisoccer.vision.annotate import annotate

        m = self.match
        if self._renderer is None:
            from omnisoccer.agent.vision import load_vision_camera
            from omnisoccer.sim.camera.images import ImageCamera

            self._camera = load_vision_camera(m.config.vision)
            images = getattr(m, "images", None)
            if images is None:
                images = ImageCamera(m.config.vision, m.sim.field, np.random.default_rng(0), 1)
            self._renderer, self._options = images.renderer, images.options
        sim = m.sim
        truth = sim.truth()
        radius = np.array([c.radius for c in sim.robot_configs])
        height = np.array([c.height for c in sim.robot_configs])
        scene = Scene.all_from_truth(truth, sim.team_of, radius, height, sim.ball_radius)[robot]
        image = self._renderer.render(scene, self._options, self.rng).image
        det: Detections | None = getattr(m.agents[robot], "last_detections", None)
        note = "rendered for the monitor: this robot runs on the detection model"
        if det is None:
            return CameraShot(robot, float(truth.t), "model", encode_jpeg(image), error=note)
        drawn = annotate(image, det, self._camera)
        return CameraShot(robot, float(truth.t), "model", encode_jpeg(drawn), float(det.t), note)
