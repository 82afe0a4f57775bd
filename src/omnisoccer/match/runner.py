"""A whole match in one process, stepped in lock-step and deterministic for a seed.

Per control tick (200 Hz) the loop runs, in this order:

1. physics (``Simulator.step_control``) and the automatic referee;
2. every robot's sensor frame (encoders) is sampled (:meth:`SimHal.sample
   <omnisoccer.sim.hal.SimHal.sample>`); the referee's game state goes to every agent when a
   call changed it and before every station cycle;
3. camera frames at 30 Hz: what each robot's camera sees at that instant, delivered
   ``camera.latency_s`` later, stamped with the capture time: the fast detection model's
   detections (``camera_source="model"``, the default) or, for the robots of
   ``camera_source="images"`` / ``"images:0,4"``, the omni image the synthetic camera renders
   (:class:`~omnisoccer.sim.camera.render.OmniRenderer`), which the robot's own vision
   pipeline turns into detections; every agent takes its sensor frame, all at once
   (:meth:`SimHal.take_frames <omnisoccer.sim.hal.SimHal.take_frames>`,
   :meth:`AgentControl.on_sensor_frames <omnisoccer.agent.AgentControl.on_sensor_frames>`),
   then each agent reads its HAL (``match.hal[i].read()``: its detections or images,
   :meth:`RobotAgent.on_hal_input <omnisoccer.agent.RobotAgent.on_hal_input>`), localizes
   and sends its observations to its team's ground station;
4. ground-station cycles at 30 Hz: fusion, AI Core, Role Engine; the world model and the
   assignments go back to the team's agents;
5. each agent plans at 30 Hz (behaviour + potential field) and controls at 200 Hz (all agents'
   controllers in one kernel call per preset: :class:`~omnisoccer.agent.AgentControl`); the
   commands go out through the HAL, all at once (:meth:`SimHal.write_all
   <omnisoccer.sim.hal.SimHal.write_all>`).

When a caller has wrapped the HAL views (``match.hal.robots``), every frame and command goes
through ``match.hal[i].read()`` / ``match.hal[i].write(command)`` instead, robot by robot:
the same numbers.

Ground truth is read by the simulator, the referee and the statistics only.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from omnisoccer.agent.agent import AgentControl, AgentParams, RobotAgent
from omnisoccer.agent.tuning import load_tuning
from omnisoccer.agent.vision import VisionConfig
from omnisoccer.core.config import CameraTiming, SimConfig, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.realism import load_realism
from omnisoccer.core.seeding import match_rngs
from omnisoccer.hal.camera import CameraFrame
from omnisoccer.hal.protocol import NOTHING
from omnisoccer.match.stats import PLACEMENT_GRACE_S, MatchStats
from omnisoccer.net.messages import COL_TEAM, COL_X, COL_Y, GameState
from omnisoccer.sim.camera.images import (  # the camera source parsed here, re-exported
    CameraSourceError,  # noqa: F401
    parse_camera_source,
)
from omnisoccer.sim.cameras import CameraRig, Sensor
from omnisoccer.sim.hal import SimHal, SimRobotHal
from omnisoccer.sim.realism import (
    simulator_in,
)
from omnisoccer.sim.referee import Referee, RefereeRules
from omnisoccer.station.station import GroundStation, StationParams
from omnisoccer.strategy.brain import load_team

# A robot "sees all opponents" when its camera frame has a sighting of its own within this
# distance (m) of every one of them, and it still counts for this long (s) after that frame.
SAW_ALL_RADIUS_M = 0.5
SAW_ALL_WINDOW_S = 0.1


@dataclass(frozen=True)
class MatchConfig:
    """What to play: presets, length, seed and timing (s); ``camera``: the robots' camera rate
    and latency; ``tactics``: the home and the away team's team preset (name or TOML path,
    ``strategy.load_team``); ``camera_source``: what the cameras deliver, ``"model"`` (the fast
    detection model's detections), ``"images"`` (rendered images for every robot, run
    through each robot's vision pipeline) or ``"images:0,4"`` (images for those robots,
    :func:`parse_camera_source`); ``vision``: those robots' camera calibration and colour
    table (the renderer uses the same camera); ``realism``: the realism profile (name or TOML
    path, ``core.realism.load_realism``) of the world the robots play in: the field, robot
    bodies and camera noise it draws are the simulator's, while the robots and stations keep
    the nominal presets."""

    field: str = "persia2003"
    home: str = "omni3"
    away: str = "omni3-onehead"
    robots_per_team: int | None = None  # default: the field preset's
    half_minutes: float = 5.0
    seed: int = 0
    camera: CameraTiming = dataclasses.field(default_factory=CameraTiming)
    station_hz: float = 30.0
    rules: RefereeRules | None = None
    tactics: tuple[str, str] = ("default", "default")
    camera_source: str = "model"
    vision: VisionConfig = dataclasses.field(default_factory=VisionConfig)
    realism: str = "ideal"


class Match:
    """A match: simulator, referee, one agent per robot, one ground station per team.

    Args:
        config: what to play.
        sensor: camera model ``(scene, rng) -> Detections``; default the fast detection model.
            Robots with images (``config.camera_source``) get rendered images instead.

    Raises:
        CameraSourceError: a bad ``config.camera_source``.
        VisionConfigError: ``config.vision`` names a missing or malformed file.
    """

    def __init__(self, config: MatchConfig = MatchConfig(), sensor: Sensor | None = None) -> None:
        self.config = config
        rngs = match_rngs(config.seed)
        from omnisoccer.core.config import load_field

        nominal_field = load_field(config.field)
        n = config.robots_per_team or nominal_field.robots_per_team
        nominal = [load_robot(config.home)] * n + [load_robot(config.away)] * n
        self.realism = load_realism(config.realism)
        team_of = [0] * n + [1] * n
        self.sim, self.world = simulator_in(
            self.realism, nominal_field, nominal, team_of, SimConfig(), rngs.sim, config.seed
        )
        world = self.world
        self.image_robots = parse_camera_source(config.camera_source, self.sim.n_robots)
        self.hal = SimHal(self.sim)  # every robot's HAL: hal[i].read(), hal[i].write(command)
        rules = config.rules or RefereeRules.from_field(nominal_field, config.half_minutes * 60.0)
        self.referee = Referee(self.sim, rules)
        sim = self.sim
        # What the robots and stations believe: the nominal field and robot presets.
        field_geom = sim.field if world.field is nominal_field else FieldGeometry(nominal_field)
        poses = sim.truth().robot_poses
        self.attack = [1, -1]
        teams = [load_team(name) for name in config.tactics]
        # The robots' own tuning for this world (the profile names it; they never see it).
        tuning = load_tuning(self.realism.robot_tuning)
        default = AgentParams()
        localizer = tuning.localizer_params(default.localizer)
        belief = tuning.sensor_model(default.sensor)
        params = [
            AgentParams(
                control_dt=sim.control_dt,
                behaviours=tp.behaviours,
                localizer=localizer,
                sensor=belief,
            )
            for tp in teams
        ]
        seeing = [dataclasses.replace(p, vision=config.vision) for p in params]
        self.agents = [
            RobotAgent(
                i,
                int(sim.team_of[i]),
                nominal[i],
                field_geom,
                poses[i],
                self.attack[sim.team_of[i]],
                rngs.agents[i],
                (seeing if i in self.image_robots else params)[sim.team_of[i]],
            )
            for i in range(sim.n_robots)
        ]
        # Every robot's camera on the world as built: the fast model with the profile's noise
        # and camera errors, or the synthetic camera (one renderer; the hall's spectators
        # made once from the camera's stream) in the profile's light.
        self.cameras = CameraRig.of_world(
            sim,
            self.realism,
            world,
            config.seed,
            config.camera,
            rngs.sensor,
            config.vision,
            self.image_robots,
            sensor,
        )
        self.images, self.distortion = self.cameras.images, self.cameras.distortion
        # The agents' control ticks, one controller kernel call per preset (the same numbers).
        self.control = AgentControl(self.agents)
        # Agent i drives robot i: the control tick's arrays are the simulator's rows.
        self._robot_order = [a.robot for a in self.agents] == list(range(sim.n_robots))
        self._hal_views: tuple | None = None  # the HAL views _direct was found for
        self._direct = False  # whether they are the simulator's own (the fast path)
        self.stations = [
            GroundStation(
                t,
                field_geom,
                {i: nominal[i] for i in np.flatnonzero(sim.team_of == t)},
                self.attack[t],
                StationParams(team=teams[t]),
            )
            for t in (0, 1)
        ]
        self.stats = MatchStats(sim.n_robots, sim.team_of, [c.name for c in sim.robot_configs])
        self._next_station = 0.0
        self._game: GameState | None = None  # the last game state sent (see _game_state)
        self._game_calls = -1  # the referee's call count when it was made
        self._kicks_hit = self.sim.kicks_hit.tolist()
        # When each robot's last camera frame showed every opponent (s; for the statistics).
        self._saw_all_at = np.full(sim.n_robots, -np.inf)
        self._team_list = sim.team_of.tolist()
        self._robots_of = [np.flatnonzero(sim.team_of == t).tolist() for t in (0, 1)]
        self._opponents_of = [sim.team_of != t for t in (0, 1)]  # (N,) masks, for the truth
        layers = ("physics", "sensing", "localization", "world_model", "ai", "control", "other")
        if self.image_robots:  # rendering and the robots' pipelines apart
            layers = (*layers, "render", "vision")
        self.timing = dict.fromkeys(layers, 0.0)
        self.listeners: list[Callable[[Match], None]] = []
        # False: no statistics (``stats`` stays empty) and the truth is taken only for the
        # cameras' frames; for callers that read neither (the RL environments).
        self.scoring = True

    # ------------------------------------------------------------ stepping
    def start(self) -> None:
        self.referee.start()

    def step(self) -> None:
        """One control tick (see module docs); each layer's wall time goes to ``timing``."""
        sim, tm, clock = self.sim, self.timing, time.perf_counter
        t0 = clock()
        sim.step_control()
        self.referee.step()
        t1 = clock()
        tm["physics"] += t1 - t0
        t = sim.t
        station_due = t >= self._next_station
        game = self._game_state(station_due)
        scoring = self.scoring
        # Ground truth, taken once when a stage of this tick first needs it: the cameras' frames
        # and the station cycle's scoring. The observations' scoring and the per-tick
        # statistics read the plain floats (``Simulator.planar_floats``: the same floats),
        # taken once a tick; nothing moves the world between them (only ``step_control``).
        truth = sim.truth() if self.cameras.due(t) else None
        floats = None
        self.hal.sample()
        self.cameras.capture(t, truth, self.hal.camera_settings)
        for i, frame in self.cameras.arrived(t):
            if isinstance(frame, CameraFrame):
                self.hal.deliver_image(i, frame)
            else:
                self.hal.deliver(i, frame)
        t3 = clock()
        render_s = self.cameras.take_render_seconds()
        tm["sensing"] += t3 - t1 - render_s
        if render_s:
            tm["render"] += render_s
        wm = vis = 0.0
        # The in-process fast path: every robot's frame to every agent in one go (the same
        # numbers as each reading its own); HAL views wrapped by a caller get per-robot reads.
        views = self.hal.robots
        if views is not self._hal_views:
            self._hal_views = views
            self._direct = all(type(h) is SimRobotHal for h in views)
        direct = self._direct
        frames = self.hal.take_frames() if direct and self.control.agents == self.agents else None
        if frames is not None:
            self.control.on_sensor_frames(frames)
        # Every robot reads its HAL; on the fast path, of the robots without images (and so
        # without a vision pipeline to run) only those a read hands something: on most ticks
        # none, between the camera frames.
        readers = range(len(views)) if frames is None or self.image_robots else self.hal.waiting()
        agents = self.agents
        for i in readers:
            agent = agents[i]
            inp = views[i].read()
            if inp is NOTHING and agent.vision is None:
                continue  # nothing arrived, nothing to do
            wm0 = agent.world_model_seconds
            vis0 = agent.vision.stats.seconds if agent.vision is not None else 0.0
            seen = agent.on_hal_input(inp, now=t)
            if agent.vision is not None:
                vis += agent.vision.stats.seconds - vis0
                agent.vision.send_camera_settings(views[i])
            if seen:
                wm += agent.world_model_seconds - wm0
                station = self.stations[self._team_list[i]]
                for obs in seen:
                    if scoring:
                        if floats is None:
                            floats = sim.planar_floats()
                        self._score_observation(i, obs, t, floats[0], floats[1])
                    if obs is not None:
                        station.on_observation(obs)
        t4 = clock()
        tm["localization"] += t4 - t3 - wm - vis
        tm["world_model"] += wm
        if vis:
            tm["vision"] += vis
        if station_due:
            self._next_station += 1.0 / self.config.station_hz
            if scoring and truth is None:
                truth = sim.truth()
            self._station_cycle(t, game, truth)
            t5 = clock()
            for agent in self.agents:
                agent.plan(t)
            tm["ai"] += clock() - t5
        t6 = clock()
        if direct and self._robot_order:
            self.hal.write_all(*self.control.command_arrays())
        else:
            for hal, command in zip(views, self.control.commands(), strict=True):
                hal.write(command)
        t7 = clock()
        tm["control"] += t7 - t6
        if scoring:
            self.stats.on_tick_floats(sim.control_dt, *(floats or sim.planar_floats()))
            self._note_kicks(truth)
        for listener in self.listeners:
            listener(self)
        tm["other"] += clock() - t7

    def _game_state(self, station_due: bool) -> GameState:
        """The referee's game state, sent to every agent when a call changed it and before
        every station cycle (the stations and the behaviours read its clock then; between
        cycles a robot reads only whether play runs, which only a call changes). Per tick it
        would be a message and eight deliveries that tell nothing new."""
        calls = len(self.referee.calls)
        if station_due or calls != self._game_calls or self._game is None:
            self._game, self._game_calls = self.referee.game_state(), calls
            for agent in self.agents:
                agent.on_game_state(self._game)
        return self._game

    def _station_cycle(self, t: float, game: GameState, truth) -> None:
        """Both ground stations fuse and decide; models and assignments go to their robots."""
        for team, st in enumerate(self.stations):
            c0 = time.perf_counter()
            world = st.fuse(t)
            c1 = time.perf_counter()
            world, assignments = st.decide(world, game)
            self.timing["world_model"] += c1 - c0
            self.timing["ai"] += time.perf_counter() - c1
            for agent in self.agents:
                if agent.team == team:
                    agent.on_world_model(world)
                    agent.on_assignments(assignments)
            if not self.scoring:
                continue
            self.stats.on_roles(assignments.robot, assignments.role)
            if world.ball_confidence > 0.3:
                # The fused ball and, on the same cycle, what each robot of this team alone
                # would believe now (its own filter): the pairs the fusion is scored on.
                bx, by = truth.ball_pos[:2].tolist()
                fx, fy = world.ball_pos_fcs.tolist()
                fused_err = math.hypot(fx - bx, fy - by)
                self.stats.ball_fused_err[team].append(fused_err)
                for i, agent in enumerate(self.agents):
                    own = agent.local.own_ball(t) if agent.team == team else None
                    if own is not None:
                        ox, oy = np.asarray(own, float)[:2].tolist()
                        self.stats.ball_single_err[i].append(math.hypot(ox - bx, oy - by))
                        self.stats.ball_fused_paired_err[i].append(fused_err)
            opp = world.opponents.pos_fcs[world.opponents.confidence > 0.3]
            true_opp = truth.robot_poses[self._opponents_of[team], :2]
            self.stats.opponents_right.append(len(opp) == len(true_opp))
            watching = (self.sim.team_of == team) & (t - self._saw_all_at <= SAW_ALL_WINDOW_S)
            if watching.sum() >= 2:  # several robots see all of them: the condition
                self.stats.opponents_right_seen.append(len(opp) == len(true_opp))
            self.stats.opp_fused_err += _nearest_errors(opp, true_opp)

    def _score_observation(self, i: int, obs, t: float, xs: list[float], ys: list[float]) -> None:
        """Score robot ``i``'s observation ``obs`` (None: its frame was rejected) at ``t`` (s)
        against every robot's true ``xs``, ``ys`` (m, FCS; ``Simulator.planar_floats``): its
        pose error and, for its sightings of opponents, each one's distance to the nearest
        opponent and whether it saw them all."""
        ex, ey = self.agents[i].localizer.estimate().pose[:2].tolist()
        err = math.hypot(ex - xs[i], ey - ys[i])
        if t - self.sim.placed_at[i] < PLACEMENT_GRACE_S:
            self.stats.loc_err_placed.append(err)
        else:
            self.stats.loc_err[i].append(err)
        if obs is not None and len(obs.obstacles):
            # A handful of sightings and opponents: lists, and one NumPy hypot (the same
            # floats as the array version) for the distances.
            mark = 1 - self._team_list[i]
            seen = [(r[COL_X], r[COL_Y]) for r in obs.obstacles.tolist() if r[COL_TEAM] == mark]
            opp = [(xs[j], ys[j]) for j in self._robots_of[mark]]
            if seen and opp:
                m = len(opp)
                d = np.hypot(
                    [sx - px for sx, _ in seen for px, _ in opp],
                    [sy - py for _, sy in seen for _, py in opp],
                ).tolist()  # row k: sighting k against every opponent
                self.stats.opp_single_err[i] += [min(d[k : k + m]) for k in range(0, len(d), m)]
                # every opponent near some sighting (cheap), and each near one of its own
                near = max(min(d[j::m]) for j in range(m)) < SAW_ALL_RADIUS_M
                if near and sees_each(np.reshape(d, (-1, m)), SAW_ALL_RADIUS_M):
                    self._saw_all_at[i] = t

    def _note_kicks(self, truth) -> None:
        """Score the kicks that hit the ball this tick (``truth``: this tick's, None: not
        taken yet)."""
        hit = self.sim.kicks_hit.tolist()  # eight counters: a list compare, no array ops
        if hit == self._kicks_hit:
            return
        if truth is None:
            truth = self.sim.truth()
        for i, (now, before) in enumerate(zip(hit, self._kicks_hit, strict=True)):
            if now == before:
                continue
            goal_x = self.sim.field.goal_x(1 if self.sim.team_of[i] == 0 else 0)
            self.stats.on_kick(
                i,
                truth.ball_pos,
                truth.ball_vel,
                goal_x,
                self.sim.field.config.goal.inner_width / 2,
            )
        self._kicks_hit = hit

    # ------------------------------------------------------------ running
    def run(
        self, seconds: float | None = None, progress: Callable[[float], None] | None = None
    ) -> dict:
        """Play ``seconds`` (default: the whole match) and return :meth:`summary`."""
        if self.referee.phase == "pre_game":
            self.start()
        total = seconds if seconds is not None else 2 * self.referee.rules.half_seconds
        n = round(total / self.sim.control_dt)
        per_second = round(1.0 / self.sim.control_dt)
        for k in range(n):
            self.step()
            if self.referee.ended:
                break
            if progress is not None and (k + 1) % per_second == 0:
                progress((k + 1) / n)
        return self.summary()

    def summary(self) -> dict:
        """Score and statistics so far (``match.stats``), the real-time factor and where the
        time went (``share``: layer -> fraction)."""
        out = self.stats.summary(tuple(self.referee.stats.goals))
        spent = sum(self.timing.values())
        out["rtf"] = round(self.stats.seconds / max(spent, 1e-9), 2)
        out["share"] = {k: round(v / max(spent, 1e-9), 3) for k, v in self.timing.items()}
        out["seed"] = self.config.seed
        out["field"], out["home"], out["away"] = (
            self.config.field,
            self.config.home,
            self.config.away,
        )
        out["calls"] = dict(self.referee.stats.calls)
        if self.referee.rules.today:
            # Today's set pieces (free kicks, penalties): what the referee counted. The
            # classic rules add no key, so their matches' results stay as they were.
            out["rules"] = self.referee.stats.summary()
        out["realism"] = self.realism.name
        if self.image_robots:
            # The default (the fast model everywhere) adds no key: its result stays as it was.
            out["camera"] = self.camera_summary()
        return out

    def camera_summary(self) -> dict:
        """What the cameras delivered: the source, the robots with images, and their
        pipelines' frames, refusals and time per frame (ms); render time per frame (ms)."""
        frames = refused = 0
        vision_s = 0.0
        for i in self.image_robots:
            st = self.agents[i].vision.stats
            frames, refused, vision_s = (
                frames + st.frames,
                refused + st.refused_total,
                vision_s + st.seconds,
            )
        rendered = self.images.rendered
        return {
            "source": self.config.camera_source,
            "image_robots": list(self.image_robots),
            "frames": frames,
            "refused": refused,
            "render_ms": round(1e3 * self.timing.get("render", 0.0) / max(rendered, 1), 2),
            "pipeline_ms": round(1e3 * vision_s / max(frames, 1), 2),
        }


def _distances(points: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(k, m) distances (m) between ``points`` (k, 2) and ``truth`` (m, 2)."""
    return np.hypot(points[:, None, 0] - truth[None, :, 0], points[:, None, 1] - truth[None, :, 1])


def sees_each(d: np.ndarray, radius: float) -> bool:
    """Whether every true object (column of the (k, m) sighting-to-truth distances ``d``, m)
    has a sighting of its own (a row, used once) within ``radius`` (m).

    The nearest sighting of each is not enough: two robots in contact often show as one blob
    between them, within reach of both, and nobody can count them from that. Assigning with
    0/1 costs (a pair further than ``radius`` costs 1) finds a one-to-one match of every
    column iff the total cost is 0.
    """
    k, m = d.shape
    if m == 0:
        return True
    if k < m or d.min(axis=0).max() >= radius:  # fewer sightings, or one far from all
        return False
    far = (d >= radius).astype(float)
    rows, cols = linear_sum_assignment(far)
    return len(cols) == m and not far[rows, cols].any()


def _nearest_errors(points: np.ndarray, truth: np.ndarray) -> list[float]:
    """Distance (m) from each of ``points`` (k, 2) to the nearest of ``truth`` (m, 2)."""
    if len(points) == 0 or len(truth) == 0:
        return []
    return _distances(points, truth).min(axis=1).tolist()


def load_match(
    field: str = "persia2003",
    home: str = "omni3",
    away: str = "omni3-onehead",
    seed: int = 0,
    half_minutes: float = 5.0,
    **kw,
) -> Match:
    """The ready-made match factory, e.g. ``load_match("persia2003", "omni3", "diff2", seed=1)``."""
    return Match(
        MatchConfig(field=field, home=home, away=away, seed=seed, half_minutes=half_minutes, **kw)
    )
