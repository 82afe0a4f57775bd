"""Drawing detections onto an omni image, and reading/writing RGB image files.

Colours drawn: ball red circle with its distance, goal posts as radial lines in the goal's
colour (grey when flagged as hidden by a robot), obstacles as white-outlined boxes at their
near edge, line points as small white-on-red dots, all placed with the camera model
(RCS -> pixel).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from omnisoccer.hal.detections import Detections
from omnisoccer.vision.colour import ImageError, check_image
from omnisoccer.vision.mirror import OmniCamera

DRAW_GOAL = {"yellow": (255, 230, 0), "blue": (0, 90, 255), "white": (255, 255, 255)}


def load_image(path: str | Path) -> NDArray[np.uint8]:
    """An RGB image (H, W, 3) uint8 from a file (any format OpenCV reads)."""
    p = Path(path)
    if not p.is_file():
        raise ImageError(f"{p}: no such image file")
    bgr = cv2.imread(str(p), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ImageError(f"{p}: OpenCV cannot decode this file as an image")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def save_image(path: str | Path, image: NDArray[np.uint8]) -> None:
    """Write an RGB image (H, W, 3) uint8 to ``path`` (format from the suffix)."""
    check_image(image, where=str(path))
    if not cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise ImageError(f"{path}: OpenCV could not write the image (unknown suffix?)")


def _px(camera: OmniCamera, xy: NDArray, z: float = 0.0) -> tuple[int, int] | None:
    p = camera.floor_to_pixels(np.asarray(xy, dtype=float), z)
    if not np.all(np.isfinite(p)):
        return None
    return round(float(p[0])), round(float(p[1]))


def annotate(image: NDArray[np.uint8], det: Detections, camera: OmniCamera) -> NDArray[np.uint8]:
    """A copy of ``image`` (RGB) with ``det`` drawn on it."""
    out = check_image(image, (camera.height, camera.width)).copy()
    centre = (round(camera.cx), round(camera.cy))
    for p in det.line_points_rcs:
        q = _px(camera, p)
        if q is not None:
            cv2.circle(out, q, 2, (255, 0, 0), -1, cv2.LINE_AA)
            cv2.circle(out, q, 1, (255, 255, 255), -1, cv2.LINE_AA)
    for g in det.goals:
        colour = DRAW_GOAL.get(g.colour, (255, 255, 255))
        for b, hidden in ((g.left_bearing, g.left_occluded), (g.right_bearing, g.right_occluded)):
            far = _px(camera, 30.0 * np.array([np.cos(b), np.sin(b)]))
            if far is not None:  # a post flagged as hidden by a robot is drawn grey
                cv2.line(out, centre, far, (128, 128, 128) if hidden else colour, 1, cv2.LINE_AA)
        mid = _px(camera, 6.0 * np.array([np.cos(g.left_bearing), np.sin(g.left_bearing)]))
        if mid is not None:
            cv2.putText(out, g.colour, mid, cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)
    for o in det.obstacles:
        near = (o.distance - o.width / 2) * np.array([np.cos(o.bearing), np.sin(o.bearing)])
        q = _px(camera, near)
        if q is not None:
            cv2.rectangle(out, (q[0] - 5, q[1] - 5), (q[0] + 5, q[1] + 5), (255, 255, 255), 1)
            label = f"{o.distance:.1f}m" + (f" {o.team}" if o.team else "")
            cv2.putText(
                out,
                label,
                (q[0] + 7, q[1]),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.35,
                (255, 255, 255),
                1,
                cv2.LINE_AA,
            )
    for i, b in enumerate(det.balls):
        q = _px(camera, b.position_rcs, 0.11)
        if q is not None:
            colour = (255, 0, 0) if i == 0 else (255, 160, 160)
            cv2.circle(out, q, 9, colour, 2, cv2.LINE_AA)
            cv2.putText(
                out,
                f"ball {b.distance:.2f}m",
                (q[0] + 10, q[1] - 8),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.4,
                colour,
                1,
                cv2.LINE_AA,
            )
    return out
