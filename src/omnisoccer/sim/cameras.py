"""Every robot's camera in a simulation: what each one sees of the truth, and when it arrives.

At the camera rate (``CameraTiming.rate_hz``) :meth:`CameraRig.capture` takes every robot's
frame of the same instant: the fast detection model's detections, moved by the realism
profile's camera errors (``sim.realism.CameraDistortion``: the mirror's tilt and turn, the
camera pitching with the robot's acceleration, wild frames), or, for the robots with images, the
omni image the synthetic camera renders (``sim.camera.images.ImageCamera``, taken with the
settings the robot set, its camera tilted by the same law under the robot's acceleration since
the previous frame). Each frame is due ``latency_s`` after its capture (with the profile's
jitter); :meth:`CameraRig.arrived` hands out the frames whose time has come, in arrival order.

The in-process match and the simulator process both run their cameras through one rig, so the
two run modes draw the same numbers in the same order. The simulator process, which has to keep
real time, may hand the rendering to a :class:`RenderWorker` (:meth:`CameraRig.use_worker`): a
thread that renders (and publishes) each image while the physics goes on, the renderer's
compiled kernels running without the GIL. A frame is then handed out once it is both due and
rendered, with its capture time; its sensor noise comes from the worker's own stream per robot
(the match's draws stay as they are, and so do the detection model's draws of the other robots
in the simulator, one fewer per image). A robot whose previous frame is not rendered yet skips
the capture (counted), as a camera that cannot keep up drops frames: the frames it does deliver
stay fresh instead of queueing.
"""

from __future__ import annotations

import heapq
import math
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.config import CameraTiming
from omnisoccer.hal.camera import CameraFrame, CameraSettings
from omnisoccer.hal.detections import Detections
from omnisoccer.sim.camera.images import ImageCamera
from omnisoccer.sim.camera.model import DetectionModel
from omnisoccer.sim.camera.scene import Scene, SceneError
from omnisoccer.sim.realism import (
    AsBuilt,
    CameraDistortion,
    body_acceleration,
    detection_calibration,
    render_options,
)
from omnisoccer.vision.noise import NoiseCalibration

if TYPE_CHECKING:
    from omnisoccer.agent.vision import VisionConfig
    from omnisoccer.core.realism import RealismProfile
    from omnisoccer.sim.simulator import Simulator

Sensor = Callable[[Scene, np.random.Generator], Detections]


class CameraRig:
    """The cameras of every robot of a simulation (see the module docstring).

    Args:
        team_of, radius, height: (N,) each robot's team (0 home, 1 away) and size (m), for
            the scenes.
        ball_radius: the ball's radius (m).
        timing: the cameras' rate (Hz) and capture-to-delivery latency (s).
        sensor: the fast detection model (its frames of a tick in one compiled call), or
            any camera model ``(scene, rng) -> Detections`` (called per robot).
        rng: the cameras' random stream (the match's ``sensor`` stream).
        images: the synthetic camera of the robots in ``image_robots`` (None: none).
        image_robots: the robots whose camera delivers rendered images.
        distortion: the realism profile's camera errors and latency jitter (None: none).

    Attributes:
        render_s: wall time spent rendering since :meth:`take_render_seconds` (s).
    """

    def __init__(
        self,
        team_of: NDArray[np.int64],
        radius: NDArray[np.float64],
        height: NDArray[np.float64],
        ball_radius: float,
        timing: CameraTiming,
        sensor: Sensor | DetectionModel,
        rng: np.random.Generator,
        images: ImageCamera | None = None,
        image_robots: Sequence[int] = (),
        distortion: CameraDistortion | None = None,
    ) -> None:
        self.team_of, self.radius, self.height = team_of, radius, height
        self.ball_radius = ball_radius
        self.timing, self.rng = timing, rng
        self.model = sensor if isinstance(sensor, DetectionModel) else None
        self.sensor: Sensor = sensor.detect if isinstance(sensor, DetectionModel) else sensor
        self.images = images if image_robots else None
        self._image_of = [i in image_robots for i in range(len(team_of))]
        self._n_images = sum(self._image_of)
        n = len(team_of)
        self._observers = np.arange(n, dtype=np.int64)
        # Where the run of robots without images that starts at each robot ends.
        self._run_end = [n] * n
        for i in range(n - 1, -1, -1):
            if self._image_of[i]:
                self._run_end[i] = i
            elif i + 1 < n and self._image_of[i + 1]:
                self._run_end[i] = i + 1
            elif i + 1 < n:
                self._run_end[i] = self._run_end[i + 1]
        self.distortion = distortion
        self.render_s = 0.0
        self._next = 0.0
        # Frames on their way, by arrival time: (due, order, robot, frame); with a worker an
        # image is its Future until rendered.
        self._in_flight: list[tuple[float, int, int, Any]] = []
        self._late: list[tuple[float, int, int, Future]] = []  # due, not rendered yet
        self._sent = 0
        self._twists_at: tuple[float, NDArray[np.float64]] | None = None
        self.worker: RenderWorker | None = None

    def use_reference(self) -> None:
        """Take each robot's model frame by its own call from now on: the fast model's
        readable per-robot twin (``model_reference.detect_reference``), then the profile's
        ``CameraDistortion.apply``; the same numbers as the compiled call, for the tests and
        for comparing the two paths on a whole match."""
        if self.model is not None:
            from functools import partial

            from omnisoccer.sim.camera.model_reference import detect_reference

            self.sensor, self.model = partial(detect_reference, self.model), None

    def use_worker(self, worker: RenderWorker) -> None:
        """Render the image robots' frames on ``worker`` from now on (see the module docs)."""
        self.worker = worker

    @classmethod
    def of_world(
        cls,
        sim: Simulator,
        profile: RealismProfile,
        world: AsBuilt,
        seed: int,
        timing: CameraTiming,
        rng: np.random.Generator,
        vision: VisionConfig,
        image_robots: Sequence[int] = (),
        sensor: Sensor | DetectionModel | None = None,
    ) -> CameraRig:
        """The cameras of ``sim``, a simulator of ``world`` (the world ``profile`` drew for
        the match seeded ``seed``): the fast detection model with the profile's noise on the
        field as built (or ``sensor``), the synthetic camera of ``vision`` in the profile's
        light for ``image_robots`` (its spectators drawn from ``rng`` first), and the
        profile's camera errors (none under an ideal profile)."""
        if sensor is None:
            cal = detection_calibration(profile, NoiseCalibration.load(), timing.rate_hz)
            sensor = DetectionModel(sim.field, cal)
        images = None
        if image_robots:
            images = ImageCamera(vision, sim.field, rng, sim.n_robots)
            half = (sim.field.half_length, sim.field.half_width)
            images.options = render_options(profile, images.options, half, seed, world)
        distortion = None if profile.is_ideal else CameraDistortion(profile, world, seed)
        cfgs = sim.robot_configs
        return cls(
            sim.team_of,
            np.array([c.radius for c in cfgs]),
            np.array([c.height for c in cfgs]),
            sim.ball_radius,
            timing,
            sensor,
            rng,
            images,
            image_robots,
            distortion,
        )

    def due(self, t: float) -> bool:
        """Whether :meth:`capture` at ``t`` (s) takes frames."""
        return t >= self._next

    def capture(self, t: float, truth, settings: Sequence[CameraSettings] | None = None) -> bool:
        """Take every robot's frame of ``truth`` (``t``, s) if a camera frame is due; the
        image robots' with their camera ``settings`` (None: the cameras' defaults). Returns
        whether frames were taken.

        With the fast model, each run of consecutive robots without images is one compiled
        call (``DetectionModel.detect_many``), which draws what the robots' calls one by one
        would draw, in robot order; so a match's numbers do not depend on how it batches."""
        if t < self._next:
            return False
        self._next += 1.0 / self.timing.rate_hz
        latency, distortion, images = self.timing.latency_s, self.distortion, self.images
        model, image_of = self.model, self._image_of
        n = len(image_of)
        scenes: dict[int, Scene] = {}
        if model is None or self._n_images:
            wanted = range(n) if model is None else [i for i in range(n) if image_of[i]]
            made = Scene.all_from_truth(
                truth, self.team_of, self.radius, self.height, self.ball_radius, wanted
            )
            scenes = dict(zip(wanted, made, strict=True))
        tilting = images is not None and images.options.tilt_per_accel > 0
        accel = self._accelerations(truth) if distortion is not None or tilting else None
        worker = self.worker
        i = 0
        while i < n:
            if model is not None and not image_of[i]:
                j = self._run_end[i]
                frames, lat = self._detect_run(model, truth, i, j, accel)
                for q, frame in enumerate(frames):
                    heapq.heappush(self._in_flight, (t + lat[q], self._sent, i + q, frame))
                    self._sent += 1
                i = j
                continue
            scene = scenes[i]
            if worker is not None and image_of[i]:
                frame = worker.submit(
                    i, scene, None if settings is None else settings[i],
                    None if accel is None else accel[i],
                )  # fmt: skip
                if frame is None:  # the worker is still on this robot's last one: skipped
                    i += 1
                    continue
            elif images is not None and image_of[i]:
                c0 = time.perf_counter()
                frame = images.render(
                    i, scene, self.rng, None if settings is None else settings[i],
                    None if accel is None else accel[i],
                )  # fmt: skip
                self.render_s += time.perf_counter() - c0
            else:
                frame = self.sensor(scene, self.rng)
                if distortion is not None:
                    frame = distortion.apply(i, frame, accel[i])
            due = t + (latency if distortion is None else distortion.latency_s(latency))
            heapq.heappush(self._in_flight, (due, self._sent, i, frame))
            self._sent += 1
            i += 1
        return True

    def _detect_run(
        self,
        model: DetectionModel,
        truth,
        first: int,
        end: int,
        accel: NDArray[np.float64] | None,
    ) -> tuple[list[Detections], list[float]]:
        """The frames of robots ``first .. end - 1`` (none with images) in one compiled call,
        and each one's latency (s)."""
        poses = np.asarray(truth.robot_poses, dtype=float)
        ball = np.asarray(truth.ball_pos, dtype=float)
        if poses.shape != (n := len(self._image_of), 3) or ball.shape != (3,):
            raise SceneError(
                f"CameraRig.capture: robot_poses of shape {poses.shape} (want ({n}, 3)), "
                f"ball_pos {ball.shape} (want (3,))"
            )
        if not math.isfinite(poses.sum() + ball.sum()):
            raise SceneError("CameraRig.capture: the truth's poses or ball contain NaN or inf")
        frames, lat = model.detect_many(
            float(truth.t),
            poses,
            ball,
            self._observers[first:end],
            self.team_of,
            self.radius,
            self.ball_radius,
            self.rng,
            self.distortion,
            accel,
            self.timing.latency_s,
        )
        return frames, lat.tolist()

    def arrived(self, t: float) -> list[tuple[int, Any]]:
        """``(robot, frame)`` of every frame due by ``t`` (s), in arrival order: detections, a
        :class:`~omnisoccer.hal.camera.CameraFrame`, or with a worker what its ``finish``
        made of the image once it is rendered (a frame due but not rendered yet comes with a
        later call, after any earlier one of its robot)."""
        out: list[tuple[int, Any]] = []
        if self._late:
            self._late = self._take_rendered(self._late, out, t)
        while self._in_flight and self._in_flight[0][0] <= t + 1e-9:
            due, order, i, frame = heapq.heappop(self._in_flight)
            if not isinstance(frame, Future):
                out.append((i, frame))
            elif frame.done() and all(j != i for _, _, j, _ in self._late):
                out.append((i, frame.result()))  # on time (a render that raised raises here)
            else:
                self._late.append((due, order, i, frame))
        return out

    def _take_rendered(
        self, waiting: list[tuple[float, int, int, Future]], out: list, t: float
    ) -> list[tuple[float, int, int, Future]]:
        """Append the frames of ``waiting`` (due, late) rendered by now to ``out``, each
        robot's in order; returns those still rendering."""
        assert self.worker is not None
        held, blocked = [], set()
        for due, order, i, future in waiting:
            if i in blocked or not future.done():
                blocked.add(i)
                held.append((due, order, i, future))
                continue
            out.append((i, future.result()))
            self.worker.late += 1
            self.worker.lateness_s += t - due
        return held

    def close(self) -> None:
        """Stop the worker (if any), after the frame it is rendering."""
        if self.worker is not None:
            self.worker.close()

    def take_render_seconds(self) -> float:
        """The rendering time since the last call (s), and start counting again."""
        spent, self.render_s = self.render_s, 0.0
        return spent

    def _accelerations(self, truth) -> NDArray[np.float64]:
        """(N, 2) each robot's acceleration (m/s^2, its own frame) since the previous camera
        frame (zero at the first)."""
        twists, t = truth.robot_twists_fcs, truth.t
        prev, self._twists_at = self._twists_at, (t, twists.copy())
        if prev is None or t <= prev[0]:
            return np.zeros((len(twists), 2))
        return body_acceleration(twists, prev[1], truth.robot_poses[:, 2], t - prev[0])


class RenderWorker:
    """Renders the image robots' frames in one background thread (see the module docs).

    Args:
        images: the synthetic camera (its renderer is used by this thread only from now on).
        seed: seed of the sensor noise: robot ``i``'s frames draw from their own stream of it.
        finish: applied to each rendered frame in the thread (e.g. publishing it into shared
            memory); what it returns is what :meth:`CameraRig.arrived` hands out. None: the
            frame itself.
        max_pending: frames of one robot queued or rendering at most; a capture beyond it is
            skipped.

    Attributes:
        rendered: frames rendered.
        skipped: captures skipped (the robot's previous frames were not rendered yet).
        late: frames rendered after they were due (handed out late, by :class:`CameraRig`).
        render_s: wall time of the rendering (s), finish_s of ``finish``; cpu_s: the thread's
            CPU time for both (s).
        lateness_s: time the late frames waited past their due time, summed (s, simulation).
    """

    def __init__(
        self,
        images: ImageCamera,
        seed: int,
        finish: Callable[[CameraFrame], Any] | None = None,
        max_pending: int = 1,
    ) -> None:
        self.images = images
        self.finish = finish
        self.max_pending = max_pending
        self._seed = seed
        self._rngs: dict[int, np.random.Generator] = {}
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="camera-render")
        self._pending: dict[int, list[Future]] = {}
        self._lock = threading.Lock()
        self.rendered = self.skipped = self.late = 0
        self.render_s = self.finish_s = self.cpu_s = self.lateness_s = 0.0

    def _rng(self, robot: int) -> np.random.Generator:
        rng = self._rngs.get(robot)
        if rng is None:
            seq = np.random.SeedSequence(self._seed, spawn_key=(_WORKER_STREAM, robot))
            rng = self._rngs[robot] = np.random.default_rng(seq)
        return rng

    def submit(
        self,
        robot: int,
        scene: Scene,
        settings: CameraSettings | None,
        accel_rcs: NDArray[np.float64] | None = None,
    ) -> Future | None:
        """Queue robot ``robot``'s frame of ``scene`` with its camera ``settings`` (and its
        acceleration ``accel_rcs`` at capture, m/s^2 in its own frame, which tilts the
        camera; None: none); None if skipped (``max_pending`` of its frames are still
        queued or rendering)."""
        pending = [f for f in self._pending.get(robot, ()) if not f.done()]
        if len(pending) >= self.max_pending:
            self.skipped += 1
            self._pending[robot] = pending
            return None
        future = self._pool.submit(self._render, robot, scene, settings, accel_rcs)
        self._pending[robot] = [*pending, future]
        return future

    def _render(
        self,
        robot: int,
        scene: Scene,
        settings: CameraSettings | None,
        accel_rcs: NDArray[np.float64] | None,
    ) -> Any:
        c0, w0 = time.thread_time(), time.perf_counter()
        frame = self.images.render(robot, scene, self._rng(robot), settings, accel_rcs)
        w1 = time.perf_counter()
        out = frame if self.finish is None else self.finish(frame)
        w2 = time.perf_counter()
        with self._lock:
            self.rendered += 1
            self.render_s += w1 - w0
            self.finish_s += w2 - w1
            self.cpu_s += time.thread_time() - c0
        return out

    def close(self) -> None:
        """Drop the queued frames and wait for the one being rendered (idempotent)."""
        self._pool.shutdown(wait=True, cancel_futures=True)


_WORKER_STREAM = 0xCA3E  # spawn key of the worker's noise streams (apart from the match's)
