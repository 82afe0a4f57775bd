"""``omnisoccer robot --id N``: one robot's agent as a process.

``agent.RobotAgent`` between two links:

- the HAL (``hal.network.NetworkHal``, to the simulator): each ``read()`` goes to
  ``RobotAgent.on_hal_input``, as in the in-process match: every sensor frame drives
  localization's prediction and the controller, every camera frame's detections drive
  localization's correction and make an ``Observation`` for the station; one
  ``ActuatorCommand`` is written back per batch of frames;
- the team link (``net.RobotLink``, to the station): observations (and a heartbeat when
  nothing else was sent for 0.5 s) out; ``WorldModel``, ``Assignments`` and ``GameState`` in.

Plans at 30 Hz of simulation time (the robot's clock is its newest sensor frame). When the
station falls silent the fused model goes stale after ``stale_after_s`` (set through the agent's
``AgentParams.local``) and the agent plans on its local world model
(``worldmodel.LocalWorldModel``); it switches back as soon as fresh models arrive again. Each
switch is reported as a ``source`` event, and the station link's liveness as ``station`` events.

With a camera (``RobotSettings.camera``: any OpenCV source, a device, a V4L2 path, a video file,
a URL) the robot reads its images from a ``hal.VideoCamera`` through ``hal.CameraHal`` around
its ``NetworkHal``, stamped on the robot's clock, and runs its own vision pipeline
(``agent.RobotVision``) on them; their detections correct localization as the simulator's do.
A camera that cannot be opened, vanishes or plays a damaged file never stops the robot (it
keeps running on odometry and the simulator's detections); each change of the camera's state
is a ``camera`` event, and its counts and the pipeline's are in the stopped-event.

After every read the robot hands its auto-exposure's settings to its HAL
(``agent.RobotVision.send_camera_settings``, as the in-process match does): to the
``VideoCamera`` (set on the device in its capture thread; a setting it does not take is one
``camera`` event, ``refused``), or, on the simulator's images, to the ``NetworkHal``, which
sends them to the simulator when they change.

With ``camera="sim"`` (``hal.shared_frames.SIM_CAMERA``, which ``omnisoccer up --camera
images`` gives the robots with images) the images are the simulator's renders: each arrives in
the robot's ring of shared-memory slots, announced by a signed notice on the HAL link, and a
``hal.shared_frames.SharedFrameReader`` copies and checks it (wrong robot, stale, torn,
forged, wrong size: refused and counted in the stopped-event's ``camera``).

Before the first sensor frame (the simulator waits for every robot before kick-off) and
whenever frames stop, the robot sends a zero-voltage command every ``hello_s`` so the
simulator learns its address.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from omnisoccer.agent.agent import AgentParams, RobotAgent
from omnisoccer.agent.tuning import load_tuning
from omnisoccer.agent.vision import VisionConfig
from omnisoccer.core.config import SimConfig, load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.formation import kickoff_formation
from omnisoccer.core.kernel_args import kernel_variants, new_variants
from omnisoccer.core.seeding import match_rngs
from omnisoccer.hal.camera_hal import CameraHal
from omnisoccer.hal.codec import hal_codec
from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.hal.network import NetworkHal
from omnisoccer.hal.protocol import Hal, HalInput
from omnisoccer.hal.shared_frames import SIM_CAMERA, SharedFrameReader
from omnisoccer.hal.video import VideoCamera
from omnisoccer.net.channel import team_channel, team_codec
from omnisoccer.net.links import RobotLink
from omnisoccer.net.messages import Assignments, GameState, Heartbeat, WorldModel
from omnisoccer.net.transport import LOOPBACK, UdpEndpoint
from omnisoccer.runtime.events import EventLog
from omnisoccer.runtime.netfaults import TeamNetFaults
from omnisoccer.runtime.process import freeze_heap
from omnisoccer.runtime.warm import warm_up_localizer
from omnisoccer.strategy.brain import load_team
from omnisoccer.worldmodel.local import LocalParams


class RobotSettingsError(ValueError):
    """A robot setting is out of range."""


@dataclass(frozen=True)
class RobotSettings:
    """One robot process's settings.

    Attributes:
        robot: match-wide robot id (home 0..n-1, away n..2n-1).
        field, home, away, robots_per_team: the match (to know the robot's preset and team).
        seed: match seed; the agent's generator is the one ``Match`` would give this robot.
        host: address the robot's sockets bind.
        sim_host, sim_port: the simulator's HAL address.
        station_host, station_port: the team's station.
        plan_hz: planning rate (Hz of simulation time).
        station_timeout_s: the station counts as down after this much silence (s).
        stale_after_s: a fused model older than this is not used (s).
        hello_s: wall seconds between hellos while no sensor frames arrive.
        faults: faults on the team network (what this robot sends).
        tactics: the team preset (name or TOML path) whose behaviour tuning the robot plays.
        camera: an OpenCV source the robot takes images from (a device index, a V4L2 path, a
            video file, a URL) and runs its vision pipeline on; ``"sim"``
            (``hal.shared_frames.SIM_CAMERA``): the simulator's rendered images, through
            shared memory; None (or ``"model"``): none, the simulator's detections only.
        camera_loop: a video file restarts when it ends.
        calibration: the camera and mirror calibration (preset name or file) of the robot's
            vision; colours: its colour table (``.npz``; None: the shipped default).
        tuning: the robot's tuning for the world it plays in (``agent.tuning``: its
            localizer's beliefs and the sensor model of its sightings).
        policy: ``"module:callable"``, a trained policy (observation -> action of the
            environments, ``envs.policy``) that plays this robot in place of its Behaviour
            Engine; None: the Behaviour Engine plays.
        match_s: the match's length (s) a policy's ``time_left`` counts down over.
    """

    robot: int = 0
    field: str = "persia2003"
    home: str = "omni3"
    away: str = "omni3-onehead"
    robots_per_team: int | None = None
    seed: int = 0
    host: str = LOOPBACK
    sim_host: str = LOOPBACK
    sim_port: int = 0
    station_host: str = LOOPBACK
    station_port: int = 0
    plan_hz: float = 30.0
    station_timeout_s: float = 0.3
    stale_after_s: float = 0.35
    hello_s: float = 0.1
    faults: TeamNetFaults = dataclasses.field(default_factory=TeamNetFaults)
    tactics: str = "default"
    camera: str | None = None
    camera_loop: bool = False
    calibration: str = "omni3"
    colours: str | None = None
    tuning: str = "default"
    policy: str | None = None
    match_s: float = 1200.0

    def __post_init__(self) -> None:
        if self.camera == "model":
            object.__setattr__(self, "camera", None)
        if not 1.0 <= self.plan_hz <= 200.0:
            raise RobotSettingsError(f"RobotSettings.plan_hz = {self.plan_hz}: 1..200 Hz")
        if not 0 < self.sim_port < 65536 or not 0 < self.station_port < 65536:
            raise RobotSettingsError(
                f"RobotSettings: sim_port {self.sim_port} / station_port {self.station_port}"
                " must be UDP ports"
            )


def build_agent(s: RobotSettings) -> RobotAgent:
    """The agent ``Match`` would build for robot ``s.robot`` (same preset, pose, generator).

    Raises:
        RobotSettingsError: the robot id is not in the match.
    """
    fcfg = load_field(s.field)
    n = s.robots_per_team or fcfg.robots_per_team
    if not 0 <= s.robot < 2 * n:
        raise RobotSettingsError(f"robot id {s.robot}: the match has robots 0..{2 * n - 1}")
    team = s.robot // n
    field = FieldGeometry(fcfg)
    teams = np.repeat([0, 1], n)
    start = kickoff_formation(field, teams)[s.robot]
    rngs = match_rngs(s.seed)
    sim_cfg = SimConfig()
    control_dt = (sim_cfg.physics_hz // sim_cfg.control_hz) / sim_cfg.physics_hz
    tuning, default = load_tuning(s.tuning), AgentParams()
    params = AgentParams(
        control_dt=control_dt,
        localizer=tuning.localizer_params(default.localizer),
        local=LocalParams(stale_after_s=s.stale_after_s),
        behaviours=load_team(s.tactics).behaviours,
        vision=VisionConfig(s.calibration, s.colours) if s.camera is not None else None,
        sensor=tuning.sensor_model(default.sensor),
    )
    return RobotAgent(
        s.robot,
        team,
        load_robot(s.home if team == 0 else s.away),
        field,
        start,
        1 if team == 0 else -1,
        rngs.agents[s.robot],
        params,
    )


def warm_up(s: RobotSettings) -> int:
    """Run a throw-away agent through 0.8 s of play, then the localization paths play reaches
    only later, so the compiled (numba) kernels are loaded (or, on a fresh install, compiled)
    before kick-off. Returns the plans made.

    Sensor frames at 200 Hz, camera frames at 30 Hz from the detection model (delivered 30 ms
    late), the fused model, plans and control, through the codecs as in play. The camera sees
    ball, goals, lines and the other robots of the kick-off formation (0.5 s), then the same
    without robots (0.3 s: obstacle tracks only predicted). Fix replay, triangulation,
    inflation and relocalization: ``runtime.warm.warm_up_localizer``.

    One camera frame of made-up detections is not enough: on a fresh install the robots would
    still compile the pose replay, triangulation, relocalization and track kernels at their
    first real frames, all at once, and go silent for a minute after kick-off."""
    from omnisoccer.sim.camera.model import DetectionModel
    from omnisoccer.sim.camera.scene import Scene

    agent = build_agent(s)
    n_team = s.robots_per_team or load_field(s.field).robots_per_team
    field = agent.field
    poses = kickoff_formation(field, np.repeat([0, 1], n_team))
    others = np.delete(np.arange(len(poses)), s.robot)
    cfg = agent.config
    r_ball = field.ball_radius
    ball = np.array([0.0, 0.0, r_ball])
    here = poses[s.robot]
    phases = (  # (until t s, what the camera sees)
        (0.5, Scene(here, ball, poses[others], others // n_team, cfg.radius, cfg.height, r_ball)),
        (0.8, Scene(here, ball, ball_radius=r_ball)),
    )
    camera = DetectionModel(field).detect
    rng = np.random.default_rng(s.robot)
    n = len(cfg.wheels.angles_deg)
    n_free = len(cfg.free_wheels.angles_deg) if cfg.free_wheels else 0
    n_kick = len(cfg.kickers.angles_deg)
    # Decoded arrays are read-only, and numba compiles a kernel again for read-only arguments.
    hal, team = hal_codec(), team_codec()
    plans, next_camera = 0, 0.0
    drive, free, ready = np.zeros(n, np.int64), np.zeros(n_free, np.int64), np.ones(n_kick, bool)
    dt = 0.005  # s: the simulator's control period
    for k in range(1, round(phases[-1][0] / dt) + 1):
        t = k * dt
        frame = SensorFrame(t, s.robot, drive, free, ready, -1)
        dets: tuple[Detections, ...] = ()
        if t >= next_camera + 0.03:  # a frame captured 30 ms ago arrives now
            scene = next(sc for end, sc in phases if t <= end + 1e-9)
            det = dataclasses.replace(camera(scene, rng), t=next_camera)
            dets = (hal.decode(hal.encode(det)),)
            next_camera += 1 / 30
        agent.on_hal_input(HalInput((hal.decode(hal.encode(frame)),), dets))  # as in play
        if k % 40 == 0:
            world = dataclasses.replace(agent.local.current(t), source="fused")
            agent.on_world_model(team.decode(team.encode(world)))
        if k % 7 == 0:
            agent.plan(t)
            plans += 1
        agent.control()
    warm_up_localizer(field, cfg, agent.localizer.params)
    return plans


class RobotService:
    """The robot process. ``await service.run(stop)``.

    Args:
        settings: its settings.
        team_key: the team key (station link).
        hal_key: the HAL key (simulator link).
        events: where events go.
    """

    def __init__(
        self, settings: RobotSettings, team_key: bytes, hal_key: bytes, events: EventLog
    ) -> None:
        self.settings = settings
        self.team_key, self.hal_key = team_key, hal_key
        self.events = events
        self.agent = build_agent(settings)
        self.policy = None
        if settings.policy is not None:  # the envs extra; its policy modules hold no simulator
            from omnisoccer.envs.policy import PolicyRunner, load_policy

            a, attack = self.agent, 1 if self.agent.team == 0 else -1
            fn = load_policy(settings.policy)
            self.policy = PolicyRunner(a, fn, attack, settings.plan_hz, settings.match_s)
            a.runner = self.policy
        self.counts = {
            "frames": 0,
            "detections": 0,
            "observations": 0,
            "plans": 0,
            "commands": 0,
            "kicks": 0,
            "to_local": 0,
            "to_fused": 0,
            "bad_world": 0,
            "images": 0,
        }
        self._source = ""
        self._hb = 0
        self.camera: VideoCamera | SharedFrameReader | None = None
        self._camera_state = ""

    def _from_station(self, msg: object) -> None:
        a = self.agent
        if isinstance(msg, WorldModel):
            if msg.team != a.team:
                self.counts["bad_world"] += 1
                return
            a.on_world_model(msg)
        elif isinstance(msg, Assignments):
            a.on_assignments(msg)
        elif isinstance(msg, GameState) and msg.t >= a.game.t:
            a.on_game_state(msg)

    def step(self, hal: NetworkHal, link: RobotLink, source: Hal | None = None) -> bool:
        """Handle everything that arrived (read from ``source``, the HAL with the camera, or
        ``hal``); returns True if sensor frames came (and a command went out)."""
        a, c = self.agent, self.counts
        inp = (source or hal).read()
        if hal.t == -float("inf"):
            return False  # no sensor frame yet: no clock to stamp with
        t = hal.t
        self._camera_events(t)
        for r in link.poll(t):
            self._from_station(r.msg)
        for e in link.take_events():
            self.events.emit("station", t=round(t, 3), up=e.joined)
        seen = a.on_hal_input(inp)
        if a.vision is not None:  # the auto-exposure's settings, as in the match
            a.vision.send_camera_settings(source or hal)
        c["frames"] += len(inp.frames)
        c["detections"] += len(inp.detections)
        c["images"] += len(inp.images)
        for obs in seen:
            if obs is not None:
                link.send(obs, t)
                c["observations"] += 1
        if link.heartbeat_due(t):
            link.send(Heartbeat(sender=a.robot, team=a.team, t=t, seq=self._hb), t)
            self._hb += 1
        if t >= self._next_plan:
            period = 1.0 / self.settings.plan_hz
            self._next_plan = max(self._next_plan + period, t - period)
            a.plan(t)
            c["plans"] += 1
            source = "local" if a.local.is_stale(t) else "fused"
            if source != self._source:
                if self._source:
                    c["to_" + source] += 1
                self._source = source
                self.events.emit("source", t=round(t, 3), source=source)
        if inp.frames:
            cmd = a.control()
            hal.write(cmd)
            c["commands"] += 1
            c["kicks"] += cmd.kick >= 0
        return bool(inp.frames)

    _next_plan = -float("inf")

    def _camera_events(self, t: float) -> None:
        """A ``camera`` event for each change of the camera's state (with its last error),
        and one for each camera setting the camera does not take (``refused``)."""
        cam = self.camera
        if cam is None:
            return
        refused = getattr(cam, "refused_settings", ())
        if cam.state != self._camera_state or refused != self._camera_refused:
            self._camera_state, self._camera_refused = cam.state, refused
            self.events.emit(
                "camera", t=round(t, 3), state=cam.state, error=cam.error, refused=list(refused)
            )

    _camera_refused: tuple[str, ...] = ()

    def _warm_vision(self) -> None:
        """Run the pipeline once on a blank frame (and, on the simulator's images, on a
        rendered view of the kick-off), so its kernels are loaded before play."""
        vision, s = self.agent.vision, self.settings
        if s.camera is None or vision is None:
            return
        w, h = vision.size
        vision.pipeline.process(np.zeros((h, w, 3), np.uint8), t=0.0)
        if s.camera == SIM_CAMERA:
            from omnisoccer.sim.camera.images import ImageCamera
            from omnisoccer.sim.camera.scene import Scene

            field, cfg = self.agent.field, self.agent.config
            n = s.robots_per_team or load_field(s.field).robots_per_team
            poses = kickoff_formation(field, np.repeat([0, 1], n))
            others = np.delete(np.arange(len(poses)), s.robot)
            ball = np.array([0.0, 0.0, field.ball_radius])
            scene = Scene(
                poses[s.robot],
                ball,
                poses[others],
                others // n,
                cfg.radius,
                cfg.height,
                field.ball_radius,
            )
            rng = np.random.default_rng(s.robot)
            images = ImageCamera(vision.config, field, rng, 2 * n)
            for t in (0.0, 1 / 30):
                vision.pipeline.process(images.render(s.robot, scene, rng).image, t=t)

    def _open_camera(self, hal: NetworkHal) -> Hal:
        """The HAL the robot reads: ``hal``, with the camera's images when it has one. Called
        once the robot's clock runs (its first sensor frame): a frame grabbed before has no
        time to be stamped with, and a video file would play to its end unseen."""
        s, vision = self.settings, self.agent.vision
        if s.camera is None or vision is None:
            return hal
        if s.camera == SIM_CAMERA:
            self.camera = SharedFrameReader(
                self.hal_key, s.robot, hal.take_notices, expected_size=vision.size
            )
            return CameraHal(hal, self.camera)
        self.camera = VideoCamera(
            s.camera,
            s.robot,
            clock=lambda: hal.t,  # the robot's clock: its newest sensor frame
            expected_size=vision.size,
            loop=s.camera_loop,
        )
        return CameraHal(hal, self.camera)

    async def run(self, stop: asyncio.Event) -> dict:
        """Serve until ``stop`` is set; returns counts."""
        s = self.settings
        hal = await NetworkHal.open(self.hal_key, s.robot, (s.sim_host, s.sim_port), s.host)
        faults = s.faults.injector(s.seed, s.robot)
        ep = await UdpEndpoint.open(team_channel(self.team_key, s.robot), (s.host, 0), faults)
        link = RobotLink(ep, s.robot, (s.station_host, s.station_port), s.station_timeout_s)
        zero = ActuatorCommand(np.zeros(len(self.agent.config.wheels.angles_deg)))
        warm_up(s)
        self._warm_vision()
        source: Hal = hal  # with the camera's images from the first sensor frame on
        variants = kernel_variants()
        frozen = freeze_heap()
        self.events.emit(
            "ready",
            robot=s.robot,
            team=self.agent.team,
            frozen=frozen,
            cpu_s=round(time.process_time(), 2),  # start-up and warm-up (s of CPU)
        )
        loop = asyncio.get_running_loop()
        last_frame = -float("inf")
        last_hello = -float("inf")
        try:
            while not stop.is_set():
                await hal.wait(s.hello_s)
                now = loop.time()
                if source is hal and hal.t > -math.inf:
                    source = self._open_camera(hal)
                if self.step(hal, link, source):
                    last_frame = now
                elif now - last_frame > s.hello_s and now - last_hello > s.hello_s:
                    hal.write(zero)
                    last_hello = now
        finally:
            if self.camera is not None:
                self.camera.close()
            hal.close()
            ep.close()
        vision = self.agent.vision
        return {
            "robot": s.robot,
            **self.counts,
            "hal_rejected": dict(hal.endpoint.channel.rejected),
            "rejected": dict(ep.channel.rejected),
            "link_dropped": dict(link.dropped),
            "hal_dropped": dict(hal.dropped),
            **({"camera": self.camera.stats()} if self.camera is not None else {}),
            **({"vision": dataclasses.asdict(vision.stats)} if vision is not None else {}),
            **(self.policy.stats() if self.policy is not None else {}),
            # kernels the warm-up missed, compiled (or loaded) while playing: each one stalls
            # the robot for seconds on a fresh install
            "kernels_compiled_in_play": new_variants(variants, kernel_variants()),
        }
