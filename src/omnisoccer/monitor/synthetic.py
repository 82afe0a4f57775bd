"""A synthetic match for the monitor's tests, benchmark and demos: robots driving on circles.

Not a simulation: every robot follows its own circle at constant speed (truth), its belief is
truth plus seeded noise, the ball follows an ellipse. It obeys the monitor's controls (pause,
resume, speed, restart, referee, seek), so a test can check that a click changes "the match".
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from omnisoccer.core.config import load_field
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.hal.detections import BallDetection, Detections
from omnisoccer.monitor.controls import Control
from omnisoccer.monitor.frames import CameraView, FieldView, MonitorFrame, RobotView

KICKERS_OMNI3 = (0.0, 2 * np.pi / 3, 4 * np.pi / 3)


class SyntheticMatch:
    """Robots moving on circles, seeded.

    Args:
        rng: source of every random draw (circle layout and belief noise).
        field: field geometry; persia2003 by default.
        robots_per_team: robots on each side.
        dt: simulated seconds per :meth:`step` at speed 1.
        camera: attach a small synthetic PNG camera image (robot home/1) every frame.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        field: FieldGeometry | None = None,
        robots_per_team: int = 4,
        dt: float = 1.0 / 30.0,
        camera: bool = False,
    ) -> None:
        if robots_per_team < 1:
            raise ValueError(
                f"SyntheticMatch.robots_per_team: expected >= 1, got {robots_per_team}"
            )
        if not dt > 0:
            raise ValueError(f"SyntheticMatch.dt: expected > 0 s, got {dt}")
        self.geometry = field or FieldGeometry(load_field("persia2003"))
        self.field_view = FieldView.from_geometry(self.geometry)
        self.dt = dt
        self.rng = rng
        self.camera = camera
        n = 2 * robots_per_team
        hx, hy = self.geometry.half_length, self.geometry.half_width
        self._team = np.array(["home"] * robots_per_team + ["away"] * robots_per_team)
        self._ids = np.tile(np.arange(1, robots_per_team + 1), 2)
        self._radius = rng.uniform(0.6, 1.5, n)
        side = np.where(self._team == "home", -1.0, 1.0)
        self._centre = np.stack(
            [side * rng.uniform(1.5, hx - 1.5, n), rng.uniform(-hy + 1.5, hy - 1.5, n)], axis=1
        )
        self._omega = rng.choice([-1.0, 1.0], n) * rng.uniform(0.4, 1.0, n)  # rad/s on circle
        self._phase = rng.uniform(-np.pi, np.pi, n)
        self._belief_noise = (0.05, 0.05, 0.03)  # m, m, rad (1 sigma)
        self._line_points = self.geometry.line_points(spacing=0.1)
        self.restart()

    # ---------------------------------------------------------------- control
    def restart(self) -> None:
        """Back to t = 0, 0:0, STOP, running at speed 1."""
        self.t = 0.0
        self.score = [0, 0]
        self.referee = "STOP"
        self.paused = False
        self.speed = 1.0
        self.restarts = getattr(self, "restarts", -1) + 1

    def apply(self, control: Control) -> None:
        """Obey one monitor control."""
        if control.kind == "pause":
            self.paused = True
        elif control.kind == "resume":
            self.paused = False
        elif control.kind == "speed":
            self.speed = float(control.value)  # type: ignore[arg-type]
        elif control.kind == "restart":
            self.restart()
        elif control.kind == "referee":
            self.referee = str(control.value)
            if self.referee.startswith("KICKOFF"):
                self.paused = False
        elif control.kind == "seek":
            self.t = float(control.value)  # type: ignore[arg-type]

    # ---------------------------------------------------------------- stepping
    def step(self) -> MonitorFrame:
        """Advance by ``dt`` (unless paused) and return the new frame."""
        if not self.paused:
            self.t += self.dt
            if int(self.t / 20.0) != int((self.t - self.dt) / 20.0):
                self.score[int(self.t / 20.0) % 2] += 1  # a "goal" every 20 s
        return self.frame()

    def poses(self, t: float) -> np.ndarray:
        """(n, 3) truth poses at time ``t`` (m, m, rad), home robots first."""
        ang = self._phase + self._omega * t
        xy = self._centre + self._radius[:, None] * np.stack([np.cos(ang), np.sin(ang)], 1)
        heading = wrap_pi(ang + np.sign(self._omega) * np.pi / 2 + 0.3 * t)
        return np.column_stack([xy, heading])

    def frame(self) -> MonitorFrame:
        """The frame at the current time."""
        t = self.t
        truth = self.poses(t)
        noise = self.rng.normal(0.0, self._belief_noise, truth.shape)
        belief = truth + noise
        targets = self.poses(t + 1.0)
        hx, hy = self.geometry.half_length, self.geometry.half_width
        r = self.geometry.ball_radius
        ball = np.array([0.6 * hx * np.cos(0.3 * t), 0.5 * hy * np.sin(0.5 * t), r])
        robots = tuple(
            RobotView(
                int(self._ids[i]),
                str(self._team[i]),
                "omni3",
                KICKERS_OMNI3,
                truth[i],
                belief[i],
                "attacker" if self._ids[i] == 1 else "defender",
                "dribble" if i % 2 else "intercept",
                targets[i],
            )
            for i in range(truth.shape[0])
        )
        away = truth[self._team == "away", :2]
        camera = None
        if self.camera:
            camera = CameraView(1, "home", self._camera_png(t), self._detections(t, truth[0], ball))
        return MonitorFrame(
            t=t,
            score=(self.score[0], self.score[1]),
            clock=t % 600.0,
            half=1 + int(t // 600.0),
            referee=self.referee,
            play_state={"home": "attack", "away": "defend"},
            field=self.geometry.config.name,
            robots=robots,
            ball_truth=ball,
            ball_fused=ball[:2] + self.rng.normal(0.0, 0.05, 2),
            ball_confidence=0.9,
            opponents_fused=away + self.rng.normal(0.0, 0.08, away.shape),
            camera=camera,
            paused=self.paused,
            speed=self.speed,
        )

    def _detections(self, t: float, pose: np.ndarray, ball: np.ndarray) -> Detections:
        """What robot home/1 would see from its true pose: the ball and lines within 3 m."""
        rel = ball[:2] - pose[:2]
        bearing = float(wrap_pi(np.arctan2(rel[1], rel[0]) - pose[2]))
        pts = self._line_points - pose[:2]
        near = pts[np.hypot(pts[:, 0], pts[:, 1]) < 3.0][::3]
        c, s = np.cos(pose[2]), np.sin(pose[2])
        rcs = np.column_stack([c * near[:, 0] + s * near[:, 1], -s * near[:, 0] + c * near[:, 1]])
        return Detections(
            t=t, balls=(BallDetection(bearing, float(np.hypot(*rel)), 0.9),), line_points_rcs=rcs
        )

    def _camera_png(self, t: float) -> bytes:
        import cv2

        img = np.full((120, 120, 3), 40, np.uint8)
        cv2.circle(img, (60, 60), 55, (30, 120, 30), -1)
        ang = 0.8 * t
        cv2.circle(
            img, (int(60 + 35 * np.cos(ang)), int(60 + 35 * np.sin(ang))), 6, (0, 140, 255), -1
        )
        ok, buf = cv2.imencode(".png", img)
        assert ok
        return buf.tobytes()


def feed(
    server: Any, match: SyntheticMatch, stop: threading.Event, hz: float = 30.0
) -> threading.Thread:
    """Run ``match`` in real time in a daemon thread: obey ``server.controls``, step, publish.

    Args:
        server: a started :class:`~omnisoccer.monitor.server.MonitorServer` (or anything with
            ``controls`` and ``publish``).
        match: the synthetic match.
        stop: set it to end the thread.
        hz: loop rate (Hz, wall time); simulated time advances ``match.dt * match.speed``
            per tick.

    Returns:
        The started thread.
    """

    def run() -> None:
        period = 1.0 / hz
        next_at = time.monotonic()
        while not stop.is_set():
            for c in server.controls.drain():
                match.apply(c)
            base_dt = match.dt
            match.dt = base_dt * match.speed
            server.publish(match.step())
            match.dt = base_dt
            next_at += period
            time.sleep(max(0.0, next_at - time.monotonic()))

    th = threading.Thread(target=run, daemon=True, name="synthetic-match")
    th.start()
    return th
