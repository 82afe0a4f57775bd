"""The simulator: MuJoCo rigid bodies stepped with the wheel-traction model, sensors, kickers.

One object owns the physics state; everything else talks to it through the HAL messages
(:class:`~omnisoccer.hal.frames.ActuatorCommand` in, :class:`~omnisoccer.hal.frames.SensorFrame`
out) or, for tests, the referee and the monitor only, through :meth:`Simulator.truth`.

Timing: physics at ``SimConfig.physics_hz`` (600 Hz), commands held for a control period
(``control_hz``, 200 Hz), i.e. :meth:`step_control` runs three physics steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import FieldConfig, RobotConfig, SimConfig, load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.core.formation import kickoff_formation
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.core.seeding import make_rng
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame, SensorFrames
from omnisoccer.robot.kickers import KickerLayout
from omnisoccer.sim.batch_io import (
    _encoder_counts,
    _physics_steps,
    _put_commands,
    _release_commands,
    mj_step_address,
    physics_steps_reference,
)
from omnisoccer.sim.traction import (
    P_R_FREE,
    P_R_WHEEL,
    Carpet,
    TractionState,
    WheelBumps,
)
from omnisoccer.sim.world import build_mjcf

_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])  # a unit quaternion times this: its inverse


@dataclass(frozen=True)
class Truth:
    """Ground truth at time ``t`` (s): for the referee, the monitor and tests only.

    Attributes:
        robot_poses: (N, 3) ``[x, y, theta]`` (m, rad, FCS).
        robot_twists_fcs: (N, 3) ``[vx, vy, omega]`` (m/s, rad/s, FCS).
        ball_pos: (3,) ball centre (m, FCS, z up).
        ball_vel: (3,) ball velocity (m/s).
        slipping: (N,) whether any drive wheel of each robot slipped in the last step.
    """

    t: float
    robot_poses: NDArray[np.float64]
    robot_twists_fcs: NDArray[np.float64]
    ball_pos: NDArray[np.float64]
    ball_vel: NDArray[np.float64]
    slipping: NDArray[np.bool_]


class _DelayLine:
    """The robots' commands waiting out their actuation delays: a ring of ``max(delays) + 1``
    ticks, row ``i`` of slot ``(tick + delay_i) % size`` robot ``i``'s command due then.

    Two commands of one robot due at the same tick are what holding them in turn leaves: the
    later voltages, and the latest kick of the two (a command without a kick keeps an earlier
    one's).

    Args:
        delays: (N,) each robot's delay (control ticks, 0: none).
        width: the voltage arrays' columns (the most wheels of any robot).
    """

    def __init__(self, delays: Sequence[int], width: int) -> None:
        n, size = len(delays), max(delays) + 1
        self.size = size
        self.delays = list(delays)
        self.delay_ticks = np.asarray(delays, dtype=np.int64)  # (N,) for the kernels
        self.volts = np.zeros((size, n, width))
        self.due = np.zeros((size, n), dtype=bool)
        self.kicks: list[dict[int, tuple[int, float]]] = [{} for _ in range(size)]

    def clear(self) -> None:
        """Drop every waiting command."""
        self.due[:] = False
        for k in self.kicks:
            k.clear()

    def put(self, tick: int, i: int, volts: NDArray[np.float64], kick: int, speed: float) -> None:
        """Robot ``i``'s command applied at ``tick``: voltages (n_i,) (V), kicker, speed."""
        slot = (tick + self.delays[i]) % self.size
        self.volts[slot, i, : len(volts)] = volts
        self.due[slot, i] = True
        if kick >= 0:
            self.kicks[slot][i] = (int(kick), float(speed))

    def put_kick(self, tick: int, i: int, kick: int, speed: float) -> None:
        """Robot ``i``'s kick (kicker, m/s) of a command applied at ``tick`` (its voltages are
        put by :func:`~omnisoccer.sim.batch_io._put_commands`)."""
        self.kicks[(tick + self.delays[i]) % self.size][i] = (int(kick), float(speed))

    def take_kicks(self, tick: int) -> list[tuple[int, int, float]]:
        """The kicks due at ``tick`` ``(robot, kicker, speed)`` in robot order, taken off the
        ring (the voltages are taken by :func:`~omnisoccer.sim.batch_io._release_commands`)."""
        slot = self.kicks[tick % self.size]
        if not slot:
            return []
        kicks = sorted((i, *k) for i, k in slot.items())
        slot.clear()
        return kicks


class Simulator:
    """A match world: N robots of any presets, one ball, one field.

    Args:
        field: field preset.
        robots: one robot preset per robot.
        teams: team per robot, 0 (home, attacks +x) or 1 (away).
        sim: rates and ball model.
        seed: seed of every random draw (encoder noise, kick spread, timing jitter).
    """

    def __init__(
        self,
        field: FieldConfig,
        robots: list[RobotConfig],
        teams: list[int],
        sim: SimConfig | None = None,
        seed: int | np.random.Generator | None = 0,
    ) -> None:
        if len(robots) != len(teams):
            raise ValueError(f"{len(robots)} robots but {len(teams)} team entries")
        self.sim_config = sim or SimConfig()
        self.field_config = field
        self.field = FieldGeometry(field)
        self.robot_configs = list(robots)
        self.team_of = np.asarray(teams, dtype=np.int64)
        self.n_robots = len(robots)
        xml, self.names = build_mjcf(field, self.robot_configs, list(teams), self.sim_config)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        self.steps_per_control = self.sim_config.physics_hz // self.sim_config.control_hz
        self.control_dt = self.dt * self.steps_per_control

        jid = [
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, f"r{i}_x")
            for i in range(self.n_robots)
        ]
        self._qadr = np.array([self.model.jnt_qposadr[j] for j in jid], dtype=np.int64)
        self._dadr = np.array([self.model.jnt_dofadr[j] for j in jid], dtype=np.int64)
        bj = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "ball_free")
        self._ball_q = int(self.model.jnt_qposadr[bj])
        self._ball_d = int(self.model.jnt_dofadr[bj])
        # qpos / qvel indices (N, 3) of every robot's planar pose and twist.
        self._pose_idx = self._qadr[:, None] + np.arange(3)
        self._twist_idx = self._dadr[:, None] + np.arange(3)
        self.ball_radius = field.ball.diameter / 2
        # Views into MuJoCo's buffers, fetched once: the arrays do not move.
        self._qpos, self._qvel, self._qfrc = self.data.qpos, self.data.qvel, self.data.qfrc_applied
        # For the compiled physics steps (sim.batch_io): mj_step's C address, the C structs'.
        # None where either is unknown (see mj_step_address): the binding's loop instead.
        address, model_ptr, data_ptr = (
            mj_step_address(),
            getattr(self.model, "_address", None),
            getattr(self.data, "_address", None),
        )
        self._direct_step = None not in (address, model_ptr, data_ptr)
        self._mj_step, self._model_ptr, self._data_ptr = address, model_ptr, data_ptr

        self.wheels = TractionState.from_robots(self.robot_configs)
        self.kickers = [KickerLayout.from_config(r) for r in self.robot_configs]
        self._kick_ready_at = [np.zeros(len(k.angles)) for k in self.kickers]
        # Every robot's kicker readiness, kept until the first recharge still to come (s) or a
        # kicker fires: see _kickers_ready.
        self._ready: list[NDArray[np.bool_]] | None = None
        self._ready_until = -math.inf
        # Squared distance (m^2) from a robot's centre beyond which no mouth can hold the ball.
        reach = [
            k.body_radius + self.ball_radius + k.mouth_depth + k.mouth_width for k in self.kickers
        ]
        self._mouth_reach_sq = np.array([r * r for r in reach])
        self._reach_sq_list = self._mouth_reach_sq.tolist()
        self._qadr_list = self._qadr.tolist()
        self._n_wheels, self._n_free = self.wheels.n_wheels.tolist(), self.wheels.n_free.tolist()
        self._pending_kick: list[tuple[int, float]] = [(-1, 0.0)] * self.n_robots
        self._no_kicks = list(self._pending_kick)  # what _pending_kick is when nobody kicks
        self.kicks_fired = np.zeros(self.n_robots, dtype=np.int64)
        self.kicks_hit = np.zeros(self.n_robots, dtype=np.int64)
        self._cpr_drive = np.array([r.wheels.encoder_cpr for r in self.robot_configs], float)
        self._cpr_free = np.array(
            [r.free_wheels.encoder_cpr if r.free_wheels else 1 for r in self.robot_configs], float
        )
        # (N, 1) encoder counts per wheel radian, for sensor_frames (the same floats as
        # cpr / (2 pi) computed per call).
        self._counts_per_rad_drive = (self._cpr_drive / (2 * np.pi))[:, None]
        self._counts_per_rad_free = (self._cpr_free / (2 * np.pi))[:, None]
        # (N, F) each robot's relative rolling noise of its free wheels (0: none), one per
        # wheel: an in-place product of equal shapes costs half a broadcast one.
        sigma = [[r.free_wheels.noise if r.free_wheels else 0.0] for r in self.robot_configs]
        self._free_sigma = np.ascontiguousarray(
            np.broadcast_to(np.array(sigma), self.wheels.free_noise.shape)
        )
        # Which robot each geom belongs to (-1: none), to see who touches the ball.
        self._geom_robot = [-1] * self.model.ngeom
        for i in range(self.n_robots):
            gid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"r{i}_body")
            self._geom_robot[gid] = i
        self._ball_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "ball_geom")
        self.last_touch = -1  # robot that touched or kicked the ball last
        self.placed_at = np.full(self.n_robots, -np.inf)  # when each robot was last carried
        self.last_touch_t = -np.inf
        self.rng = make_rng(seed)
        self._ticks = 0  # control ticks stepped
        self._delay_ticks = [0] * self.n_robots
        self._delayed: _DelayLine | None = None  # commands waiting out the actuation delay
        # (N, W) which columns of the wheel arrays are each robot's wheels; whether all are.
        self._n_kicker_list = [len(k.angles) for k in self.kickers]
        # For the compiled tick (sim.batch_io): the wheel counts, and with no delay line the
        # zero delays and an empty one-slot ring.
        n, w = self.wheels.voltage.shape
        self._n_wheels_arr = np.ascontiguousarray(self.wheels.n_wheels, dtype=np.int64)
        self._no_delay = (np.zeros(n, np.int64), np.zeros((1, n, w)), np.zeros((1, n), bool))
        self.bumps: WheelBumps | None = None  # bumps lifting wheels (set_bumps)
        self.reset()

    # ------------------------------------------------------------ construction
    @classmethod
    def from_presets(
        cls,
        field: str = "persia2003",
        teams: tuple[tuple[str, int], ...] = (("omni3", 4), ("omni3", 4)),
        sim: SimConfig | None = None,
        seed: int | np.random.Generator | None = 0,
    ) -> Simulator:
        """A world from preset names, e.g. ``teams=(("omni3", 4), ("omni3-onehead", 4))``."""
        fcfg = load_field(field)
        robots, team_ids = [], []
        for t, (name, n) in enumerate(teams):
            cfg = load_robot(name)
            robots += [cfg] * n
            team_ids += [t] * n
        return cls(fcfg, robots, team_ids, sim, seed)

    # ------------------------------------------------------------ state
    @property
    def t(self) -> float:
        """Simulation time (s)."""
        return float(self.data.time)

    def reset(self, poses: ArrayLike | None = None, ball: ArrayLike = (0.0, 0.0)) -> None:
        """Robots at ``poses`` (N, 3) (default: kick-off formation), ball at rest at ``ball``."""
        mujoco.mj_resetData(self.model, self.data)
        if poses is None:
            poses = kickoff_formation(self.field, self.team_of)
        poses = np.asarray(poses, float)
        if poses.shape != (self.n_robots, 3):
            raise ValueError(f"poses must be ({self.n_robots}, 3), got {poses.shape}")
        for i in range(self.n_robots):
            self._qpos[self._qadr[i] : self._qadr[i] + 3] = poses[i]
        self.wheels.reset()
        if self.bumps is not None:
            self.bumps.clear(self.wheels)
        for k in self._kick_ready_at:
            k[:] = 0.0
        self._ready = None
        self._pending_kick = [(-1, 0.0)] * self.n_robots
        if self._delayed is not None:
            self._delayed.clear()
        self.last_touch, self.last_touch_t = -1, -np.inf
        self.placed_at = np.full(self.n_robots, -np.inf)
        self.place_ball(ball)

    def place_ball(self, xy: ArrayLike, vel: ArrayLike = (0.0, 0.0)) -> None:
        """Put the ball on the carpet at ``xy`` (m) with planar velocity ``vel`` (m/s)."""
        q, d = self._ball_q, self._ball_d
        self._qpos[q : q + 3] = [*np.asarray(xy, float)[:2], self.ball_radius]
        self._qpos[q + 3 : q + 7] = [1.0, 0.0, 0.0, 0.0]
        self._qvel[d : d + 6] = 0.0
        self._qvel[d : d + 2] = np.asarray(vel, float)[:2]
        mujoco.mj_forward(self.model, self.data)

    def teleport(self, i: int, pose: ArrayLike) -> None:
        """Move robot ``i`` to ``pose`` (3,) at rest (e.g. a kidnapping, or a referee placement).

        Its encoders do not see the move: that is the point of a kidnapping.
        """
        a, d = self._qadr[i], self._dadr[i]
        self.placed_at[i] = self.t
        self._qpos[a : a + 3] = np.asarray(pose, float)
        self._qvel[d : d + 3] = 0.0
        self.wheels.rim_speed[i] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def reset_robots(self, poses: ArrayLike, only_moved: bool = False) -> None:
        """Place robots at ``poses`` (N, 3) at rest (a referee's placement), keeping the ball.

        With ``only_moved`` only robots whose pose differs are touched.
        """
        poses = np.asarray(poses, float)
        current = self.truth().robot_poses
        for i in range(self.n_robots):
            if not only_moved or not np.allclose(poses[i], current[i]):
                self.teleport(i, poses[i])

    # ------------------------------------------------------------ HAL
    def set_actuation_delay(self, ticks: Sequence[int]) -> None:
        """Delay each robot's commands by ``ticks[i]`` control ticks (0: none) between
        :meth:`apply` and the wheels, as a real robot's motor boards and radio do."""
        ticks = [int(k) for k in ticks]
        if len(ticks) != self.n_robots or min(ticks, default=0) < 0:
            raise ValueError(f"actuation delay: need {self.n_robots} ticks >= 0, got {ticks}")
        self._delay_ticks = ticks
        w = self.wheels.voltage.shape[1]
        self._delayed = _DelayLine(ticks, w) if any(ticks) else None

    def set_carpet(self, carpet: Carpet) -> None:
        """Play on ``carpet``: its grip scales every drive wheel's friction and slip stiffness
        at the wheel's contact point, every physics step."""
        self.wheels = self.wheels.with_carpet(carpet)

    def set_bumps(self, bumps: WheelBumps | None) -> None:
        """Lift wheels as ``bumps`` says (checked every control tick; ``None``: a flat carpet)."""
        if self.bumps is not None:
            self.bumps.clear(self.wheels)
        self.bumps = bumps

    def apply(self, i: int, command: ActuatorCommand) -> None:
        """Hold ``command`` for robot ``i`` until the next one; a kick fires at the next step
        (with an actuation delay, that many ticks later)."""
        n = self._n_wheels[i]
        volts = np.asarray(command.voltages, float)
        if volts.shape != (n,) or not math.isfinite(sum(volts.tolist())):
            raise ValueError(f"robot {i}: voltages must be {n} finite numbers, got {volts!r}")
        if command.kick >= len(self.kickers[i].angles):
            raise ValueError(f"robot {i} has no kicker {command.kick}")
        if self._delayed is not None and self._delay_ticks[i]:
            self._delayed.put(self._ticks, i, volts, command.kick, command.kick_speed)
            return
        self._hold(i, volts, command.kick, command.kick_speed)

    def apply_all(self, voltages: ArrayLike, kick: ArrayLike, kick_speed: ArrayLike) -> None:
        """Every robot's command at once: :meth:`apply` for each robot ``i`` with
        ``ActuatorCommand(voltages[i, :n_i], kick[i], kick_speed[i])``, the same numbers.

        Args:
            voltages: (N, W) drive voltages (V); robot ``i``'s first ``n_i`` columns (its
                wheels) are read, the others ignored.
            kick: (N,) the kicker to fire, or -1.
            kick_speed: (N,) its ball speed (m/s).

        Raises:
            ValueError: wrong shapes, a robot's voltages not finite, or no such kicker (nothing
                is applied then).
        """
        volts = np.asarray(voltages, float)
        kick = np.asarray(kick, np.int64)
        speed = np.asarray(kick_speed, float)
        n, w = self.wheels.voltage.shape
        if volts.shape != (n, w) or kick.shape != (n,) or speed.shape != (n,):
            raise ValueError(
                f"apply_all: need voltages ({n}, {w}), kick ({n},), kick_speed ({n},); got "
                f"{volts.shape}, {kick.shape}, {speed.shape}"
            )
        kicks = kick.tolist()
        kicking = bool(kicks) and max(kicks) >= 0
        if kicking:
            for i, k in enumerate(kicks):
                if k >= self._n_kicker_list[i]:
                    raise ValueError(f"robot {i} has no kicker {k}")
        line = self._delayed
        if line is None:
            delays, ring_volts, ring_due = self._no_delay
        else:
            delays, ring_volts, ring_due = line.delay_ticks, line.volts, line.due
        if not volts.flags.c_contiguous:
            volts = np.ascontiguousarray(volts)
        bad = _put_commands(
            self._ticks,
            volts,
            self._n_wheels_arr,
            delays,
            self.wheels.voltage,
            ring_volts,
            ring_due,
        )
        if bad >= 0:
            nw = self._n_wheels[bad]
            raise ValueError(
                f"robot {bad}: voltages must be {nw} finite numbers, got {volts[bad, :nw]!r}"
            )
        if kicking:
            late = self._delay_ticks if line is not None else None
            for i, k in enumerate(kicks):
                if k < 0:
                    continue
                if late is not None and late[i]:
                    line.put_kick(self._ticks, i, k, float(speed[i]))
                else:
                    self._pending_kick[i] = (int(k), float(speed[i]))

    def _hold(self, i: int, volts: NDArray[np.float64], kick: int, speed: float) -> None:
        self.wheels.voltage[i, : self._n_wheels[i]] = volts
        if kick >= 0:
            self._pending_kick[i] = (int(kick), float(speed))

    def _release_delayed(self) -> None:
        """Hand the wheels the delayed commands now due."""
        line = self._delayed
        _release_commands(
            self._ticks, self._n_wheels_arr, self.wheels.voltage, line.volts, line.due
        )
        for i, k, v in line.take_kicks(self._ticks):
            self._pending_kick[i] = (k, v)

    def sensor_frame(self, i: int) -> SensorFrame:
        """Robot ``i``'s encoders and kicker state now.

        With ``SimConfig.encoder_jitter_s`` the encoders are latched a little off the nominal time
        (the wheels' motion over that offset is added) while the stamp stays nominal.
        """
        w = self.wheels
        n, f = int(w.n_wheels[i]), int(w.n_free[i])
        drive_angle = w.wheel_angle[i, :n]
        free_angle = w.free_angle[i, :f]
        jitter = self.sim_config.encoder_jitter_s
        if jitter > 0:
            dt_latch = self.rng.normal(0.0, jitter)
            drive_angle = drive_angle + dt_latch * w.rim_speed[i, :n] / w.params[i, P_R_WHEEL]
            if f:
                free_angle = free_angle + dt_latch * self._free_wheel_rates(i)
        drive = np.floor(drive_angle * (self._cpr_drive[i] / (2 * np.pi))).astype(np.int64)
        free = np.floor(free_angle * (self._cpr_free[i] / (2 * np.pi))).astype(np.int64)
        return SensorFrame(
            t=self.t,
            robot=i,
            drive_ticks=drive,
            free_ticks=free,
            kicker_ready=self._kickers_ready(self.t)[i],
            ball_in_mouth=self.ball_in_mouth(i),
        )

    def sensor_frames(self) -> list[SensorFrame]:
        """Every robot's :meth:`sensor_frame` now, in robot order (the frames of
        :meth:`sensor_batch`: the same frames and random draws as calling
        :meth:`sensor_frame` for each robot in turn)."""
        batch = self.sensor_batch()
        return [batch.frame(i) for i in range(self.n_robots)]

    def sensor_batch(self) -> SensorFrames:
        """Every robot's encoders and kicker state now, as arrays in one vectorised pass:
        ``sensor_batch().frame(i)`` equals :meth:`sensor_frame` ``(i)`` (with encoder jitter
        the frames are made robot after robot, in the same order of random draws, and
        stacked)."""
        w, t = self.wheels, self.t
        if self.sim_config.encoder_jitter_s > 0:
            frames = [self.sensor_frame(i) for i in range(self.n_robots)]
            drive = np.zeros(w.wheel_angle.shape, np.int64)
            free = np.zeros(w.free_angle.shape, np.int64)
            for i, (f, nw, nf) in enumerate(zip(frames, self._n_wheels, self._n_free, strict=True)):
                drive[i, :nw], free[i, :nf] = f.drive_ticks, f.free_ticks
            ready = [f.kicker_ready for f in frames]
            mouths = [f.ball_in_mouth for f in frames]
        else:
            # New arrays every tick: the frames handed out keep theirs (a held frame, a read).
            drive = np.empty(w.wheel_angle.shape, np.int64)
            free = np.empty(w.free_angle.shape, np.int64)
            _encoder_counts(
                w.wheel_angle,
                self._counts_per_rad_drive,
                w.free_angle,
                self._counts_per_rad_free,
                drive,
                free,
            )
            mouths = self._balls_in_mouths()
            ready = self._kickers_ready(t)
        return SensorFrames(t, drive, free, self._n_wheels, self._n_free, ready, mouths)

    def _kickers_ready(self, t: float) -> list[NDArray[np.bool_]]:
        """Every robot's (k,) kicker readiness at ``t`` (s).

        Readiness changes only when a kicker fires or a recharge completes, so the arrays are
        made then and shared by the frames in between (read-only); per robot per control tick
        a fresh comparison cost more than the rest of its frame.
        """
        if self._ready is None or t >= self._ready_until:
            self._ready = []
            for at in self._kick_ready_at:
                r = at <= t
                r.setflags(write=False)
                self._ready.append(r)
            coming = [x for at in self._kick_ready_at for x in at.tolist() if x > t]
            self._ready_until = min(coming, default=math.inf)
        return self._ready

    def _balls_in_mouths(self) -> list[int]:
        """:meth:`ball_in_mouth` of every robot: who is near the ball (the same floats as the
        per-robot test, in plain floats: a handful of robots), the kicker geometry only for
        those."""
        qpos = self._qpos.tolist()
        q = self._ball_q
        bx, by = qpos[q], qpos[q + 1]
        out = []
        for i, (a, reach_sq) in enumerate(zip(self._qadr_list, self._reach_sq_list, strict=True)):
            dx, dy = bx - qpos[a], by - qpos[a + 1]
            out.append(-1 if dx * dx + dy * dy > reach_sq else self._mouth(i, dx, dy, qpos[a + 2]))
        return out

    def _free_wheel_rates(self, i: int) -> NDArray[np.float64]:
        w = self.wheels
        f = int(w.n_free[i])
        d = self._dadr[i]
        th = self._qpos[self._qadr[i] + 2]
        c, s = np.cos(th), np.sin(th)
        vx, vy, om = self._qvel[d : d + 3]
        u, v = c * vx + s * vy, -s * vx + c * vy
        pos, dirs = w.free_pos[i, :f], w.free_dir[i, :f]
        vg = dirs[:, 0] * (u - om * pos[:, 1]) + dirs[:, 1] * (v + om * pos[:, 0])
        return np.where(w.free_lifted[i, :f], w.free_rate[i, :f], vg / w.params[i, P_R_FREE])

    def ball_in_mouth(self, i: int) -> int:
        """Index of robot ``i``'s kicker whose mouth holds the ball, or -1."""
        a, q = int(self._qadr[i]), self._ball_q
        x, y, th = self._qpos[a : a + 3].tolist()
        bx, by = self._qpos[q : q + 2].tolist()
        dx, dy = bx - x, by - y
        if dx * dx + dy * dy > self._mouth_reach_sq[i]:  # far away: the usual case
            return -1
        return self._mouth(i, dx, dy, th)

    def _mouth(self, i: int, dx: float, dy: float, th: float) -> int:
        """:meth:`ball_in_mouth` of robot ``i`` (heading ``th``, rad) with the ball ``dx``,
        ``dy`` (m, FCS) from its centre."""
        c, s = math.cos(th), math.sin(th)
        return self.kickers[i].ball_in_mouth((c * dx + s * dy, -s * dx + c * dy), self.ball_radius)

    # ------------------------------------------------------------ stepping
    def step_control(self) -> None:
        """One control period: fire pending kicks, then the physics steps with commands held."""
        if self._delayed is not None:
            self._release_delayed()
        self._ticks += 1
        if self.bumps is not None:
            self.bumps.update(self.t, self.wheels)
        self._fire_kicks()
        # The draws of ``rng.normal(size=...)`` in place (a unit normal is a standard one),
        # scaled by each robot's noise.
        noise = self.wheels.free_noise
        self.rng.standard_normal(out=noise)
        noise *= self._free_sigma
        self.step_physics(self.steps_per_control)
        self._track_touch()

    def _track_touch(self) -> None:
        """Note the robot whose body is in contact with the ball (at the end of the tick)."""
        n = self.data.ncon
        if n == 0:
            return
        # A few contacts per tick: plain ints beat a handful of array operations.
        ball, owner = self._ball_geom, self._geom_robot
        for g0, g1 in self.data.contact.geom[:n].tolist():
            if g0 == ball or g1 == ball:
                robot = owner[g1 if g0 == ball else g0]
                if robot >= 0:
                    self.last_touch, self.last_touch_t = robot, self.t
                    return

    def step_physics(self, n: int = 1) -> None:
        """``n`` physics steps with the current commands."""
        if not self._direct_step:
            physics_steps_reference(
                n, self.model, self.data, self._qadr, self._dadr, self.dt, self.wheels
            )
            return
        # One compiled call: mj_step at its C address on the model's and data's structs,
        # MuJoCo's buffers and the robots' joint addresses, then the wheel arrays
        # (TractionState is a tuple in the kernel's order).
        _physics_steps(
            n,
            self._mj_step,
            self._model_ptr,
            self._data_ptr,
            self._qpos,
            self._qvel,
            self._qfrc,
            self._qadr,
            self._dadr,
            self.dt,
            *self.wheels,
        )

    def _fire_kicks(self) -> None:
        if self._pending_kick == self._no_kicks:  # nobody kicks (the usual tick): one compare
            return
        for i, (k, speed) in enumerate(self._pending_kick):
            if k < 0:
                continue
            self._pending_kick[i] = (-1, 0.0)
            if self._kick_ready_at[i][k] > self.t:
                continue
            layout = self.kickers[i]
            self.kicks_fired[i] += 1
            self._kick_ready_at[i][k] = self.t + self.robot_configs[i].kickers.recharge_s
            self._ready = None
            if self.ball_in_mouth(i) != k:
                continue
            self.kicks_hit[i] += 1
            self.last_touch, self.last_touch_t = i, self.t
            th = self._qpos[self._qadr[i] + 2]
            direction = th + layout.angles[k]
            spread = self.robot_configs[i].kickers.speed_noise
            v = min(max(speed, 0.0), layout.speed_max) * (1.0 + spread * self.rng.normal())
            robot_v = self._qvel[self._dadr[i] : self._dadr[i] + 2]
            bd = self._ball_d
            ball_v = robot_v + v * np.array([np.cos(direction), np.sin(direction)])
            self._qvel[bd : bd + 2] = ball_v
            self._qvel[bd + 2] = 0.0
            # The kicker strikes above the ball's centre: it leaves rolling (spin = v / r about
            # the horizontal axis across its path), so it does not lose speed to sliding.
            spin = np.array([-ball_v[1], ball_v[0], 0.0]) / self.ball_radius
            self._qvel[bd + 3 : bd + 6] = self._ball_body_vector(spin)

    def _ball_body_vector(self, v: NDArray[np.float64]) -> NDArray[np.float64]:
        """World vector ``v`` (3,) in the ball's body frame, in which MuJoCo keeps a free
        joint's angular velocity: once the ball has rolled, its axes are anywhere, and a
        spin written in world axes would set it skidding off its line."""
        q = self._qpos[self._ball_q + 3 : self._ball_q + 7]
        out = np.empty(3)
        mujoco.mju_rotVecQuat(out, v, q * _CONJUGATE)
        return out

    # ------------------------------------------------------------ truth
    def ball_truth(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The ball's true centre (3,) (m, FCS, z up) and velocity (3,) (m/s) now: what
        :meth:`truth` says of it, without the robots (the referee looks every tick)."""
        q, d = self._ball_q, self._ball_d
        return self._qpos[q : q + 3].copy(), self._qvel[d : d + 3].copy()

    def ball_floats(self) -> tuple[list[float], list[float]]:
        """:meth:`ball_truth` as plain floats: ``[x, y, z]`` (m, FCS) and ``[vx, vy, vz]``
        (m/s), for the referee's per-tick scalar tests."""
        q, d = self._ball_q, self._ball_d
        return self._qpos[q : q + 3].tolist(), self._qvel[d : d + 3].tolist()

    def planar_floats(self) -> tuple[list[float], list[float], list[float], float, float]:
        """Every robot's true ``x``, ``y`` (m) and heading (rad, wrapped to (-pi, pi]) and the
        ball's ``x``, ``y`` (m), FCS, as plain floats: :meth:`truth`'s ``robot_poses`` columns
        and ``ball_pos[:2]``, the same floats (the wrap is ``wrap_pi``'s), without the arrays
        (the match's statistics look every tick)."""
        q = self._qpos.tolist()
        b, pi, tau = self._ball_q, math.pi, math.tau
        adr = self._qadr_list
        return (
            [q[a] for a in adr],
            [q[a + 1] for a in adr],
            [pi - (pi - q[a + 2]) % tau for a in adr],
            q[b],
            q[b + 1],
        )

    def truth(self) -> Truth:
        """Ground truth now (for the referee, the monitor and tests; never for the robots)."""
        poses = self._qpos[self._pose_idx]
        poses[:, 2] = wrap_pi(poses[:, 2])
        twists = self._qvel[self._twist_idx]
        q, d = self._ball_q, self._ball_d
        return Truth(
            t=self.t,
            robot_poses=poses,
            robot_twists_fcs=twists,
            ball_pos=self._qpos[q : q + 3].copy(),
            ball_vel=self._qvel[d : d + 3].copy(),
            slipping=self.wheels.slipping.any(axis=1),
        )
