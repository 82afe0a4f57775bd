"""The paper's motion control (section 4): a position PID and a heading PID, then *scaling*.

Per control tick, for a batch of robots of one preset (arrays lead with the robot index):

1. **Position PID** (field frame). A reference velocity from the position error ``e`` (m)::

       v_ref = v_ff + kp e + ki I

   limited to ``speed_max`` (direction kept) and to the braking profile ``sqrt(2 accel_max |e|)``
   so the robot can always stop in time, then slewed by ``accel_max``. The motor lag is
   compensated by feeding forward the reference's acceleration over the body's time constant
   ``tau`` (from the rigid-body model), and the derivative term acts on the measured velocity::

       v_cmd = v_ref + tau dv_ref/dt + kd (v_ref - v_meas)

   The result is rotated into the robot frame.
2. **Heading PID**, the same on the wrapped heading error ``e_h`` (rad) with ``turn_rate_max``
   and ``turn_accel_max``.
3. **To voltages**: each command to rim speeds by the kinematics, to voltages by the motor's
   steady-state relation ``U = (b/a) v``. (With ``kd`` the loop is a PD on position in voltage
   terms: ``U ~ (1 + kd) kp e - kd v``.)
4. **Scaling**: if any position voltage exceeds the motor limit, the whole position vector is
   scaled so its direction is kept; the heading voltages are limited to ``heading_share`` of
   the limit; the two are added with the largest factor ``k <= 1`` on the position part for
   which no motor exceeds the limit. Because only the position part is scaled, the direction of
   travel is that of the unsaturated command.
5. **Anti-windup**: the integrators run only near the target (``integral_zone``) and hold
   while the reference is limited or the output scaled.

The per-robot arithmetic is one compiled loop (numba): it runs for every robot 200 times a
simulated second, and a NumPy version's ~60 small array operations cost ~20x more.

Differential-drive robots cannot move sideways: while far from the target they face the way
they must go (forward or backward, whichever needs less turning) and drive forward at the share
of the command that lies along their heading.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.robot.control_reference``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import RobotConfig
from omnisoccer.robot.dynamics import BodyModel, state_space

# Beyond this distance (m) a differential robot faces its path rather than the target heading.
UNICYCLE_FACE_PATH_M = 0.15


class KernelGains(NamedTuple):
    """The gains and limits :func:`_control_kernel` reads, by name (SI units).

    The kernel receives them as one flat float64 vector (:func:`pack_gains`), whose slot ``i``
    holds field ``i`` of this record; it reads slot ``_KP`` for ``kp`` and so on (the ``_*``
    constants below are taken from these names). A flat array is what a compiled call checks
    fastest: it runs for every robot at every control tick.
    """

    kp: float  # 1/s, position error (m) to reference velocity (m/s)
    ki: float  # 1/s^2, on the position integral (m s)
    kd: float  # dimensionless, on the measured velocity's deficit (m/s)
    integral_max: float  # m s, the position integral's clamp
    integral_zone: float  # m, the position integral runs only within this distance
    heading_kp: float  # 1/s, heading error (rad) to turn rate (rad/s)
    heading_ki: float  # 1/s^2
    heading_kd: float  # dimensionless
    heading_integral_max: float  # rad s
    heading_integral_zone: float  # rad
    heading_share: float  # dimensionless, the heading voltages' cap as a share of voltage_max
    accel_max: float  # m/s^2
    speed_max: float  # m/s
    turn_rate_max: float  # rad/s
    turn_accel_max: float  # rad/s^2
    tau_xy: float  # s, time constant of the translation response to voltage
    tau_omega: float  # s, ... of the rotation response
    voltage_max: float  # V, the motor limit
    dt: float  # s, the control period
    holonomic: float  # 1.0 omni drive, 0.0 differential drive


def pack_gains(gains: KernelGains) -> NDArray[np.float64]:
    """``gains`` as the kernel takes them: a (20,) float64 vector, slot ``i`` = field ``i``."""
    return np.array(gains, dtype=np.float64)


def unpack_gains(packed: NDArray[np.float64]) -> KernelGains:
    """The named record of a packed gain vector (the inverse of :func:`pack_gains`)."""
    return KernelGains(*(float(v) for v in packed))


def _slot(name: str) -> int:
    return KernelGains._fields.index(name)


# Slots of the packed gain vector, as the kernel indexes it (numba reads them as constants).
_KP, _KI, _KD, _IMAX, _IZONE = (
    _slot(f) for f in ("kp", "ki", "kd", "integral_max", "integral_zone")
)
_HKP, _HKI, _HKD, _HIMAX, _HIZONE = (
    _slot(f)
    for f in (
        "heading_kp",
        "heading_ki",
        "heading_kd",
        "heading_integral_max",
        "heading_integral_zone",
    )
)
_SHARE, _ACC, _SPEED, _WMAX, _WACC = (
    _slot(f) for f in ("heading_share", "accel_max", "speed_max", "turn_rate_max", "turn_accel_max")
)
_TAU_XY, _TAU_W, _VOLT, _DT, _HOLO = (
    _slot(f) for f in ("tau_xy", "tau_omega", "voltage_max", "dt", "holonomic")
)


@dataclass(frozen=True)
class ScaledVoltages:
    """Result of the scaling step for a batch: ``voltages`` (r, n) in V, ``scale`` (r,) in [0, 1]
    applied to the position part, and ``saturated`` (r,) where that scale is below 1."""

    voltages: NDArray[np.float64]
    scale: NDArray[np.float64]
    saturated: NDArray[np.bool_]


@numba.njit(cache=True)
def _scale_row(up, uh, voltage_max, heading_share, out):
    """Scaling for one robot (see :func:`scale_voltages`); writes ``out`` (n,), returns k."""
    n = up.shape[0]
    peak_h = 0.0
    for i in range(n):
        peak_h = max(peak_h, abs(uh[i]))
    shrink = 1.0 if peak_h <= heading_share * voltage_max else heading_share * voltage_max / peak_h
    k = 1.0
    for i in range(n):
        h = uh[i] * shrink
        # Largest k with |k up_i + h_i| <= V:  k <= (V - sign(up_i) h_i) / |up_i|.
        if abs(up[i]) > 1e-12:
            room = voltage_max - (h if up[i] > 0 else -h)
            k = min(k, room / abs(up[i]))
    k = max(k, 0.0)
    for i in range(n):
        out[i] = k * up[i] + uh[i] * shrink
    return k


def scale_voltages(
    u_position: ArrayLike, u_heading: ArrayLike, voltage_max: float, heading_share: float
) -> ScaledVoltages:
    """Combine position and heading voltages without exceeding ``voltage_max``.

    Args:
        u_position: (r, n) voltages of the position controller (V).
        u_heading: (r, n) voltages of the heading controller (V).
        voltage_max: the motor limit (V).
        heading_share: the heading part is shrunk to at most this share of the limit.

    Returns:
        ``k u_position + u_heading'`` with the largest ``k`` in [0, 1] that keeps every motor
        within the limit.
    """
    up = np.atleast_2d(np.asarray(u_position, float))
    uh = np.atleast_2d(np.asarray(u_heading, float))
    out = np.empty_like(up)
    k = np.array(
        [_scale_row(up[r], uh[r], voltage_max, heading_share, out[r]) for r in range(len(up))]
    )
    return ScaledVoltages(voltages=out, scale=k, saturated=k < 1.0 - 1e-9)


@numba.njit(cache=True)
def _limit(x, y, lim):
    n = np.hypot(x, y)
    if n > lim and n > 1e-12:
        return x * lim / n, y * lim / n
    return x, y


@numba.njit(cache=True)
def _wrap(a):
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


@numba.njit(cache=True)
def _control_kernel(inp, g, vpt, integ_xy, integ_h, cmd_xy, cmd_w, out):
    """Steps 1-5 for each robot r: ``inp[r]`` = (pose, measured twist, target, feed-forward
    twist), 3 each; ``out[r]`` = (the n wheel voltages, command x, y, omega, scale k)."""
    dt = g[_DT]
    n = vpt.shape[0]
    up = np.empty(n)
    uh = np.empty(n)
    for r in range(inp.shape[0]):
        pose, vel, target, ff = inp[r, 0:3], inp[r, 3:6], inp[r, 6:9], inp[r, 9:12]
        th = pose[2]
        # 1. position PID, field frame: reference velocity, limited, braked, slewed
        ex, ey = target[0] - pose[0], target[1] - pose[1]
        dist = np.hypot(ex, ey)
        rx = ff[0] + g[_KP] * ex + g[_KI] * integ_xy[r, 0]
        ry = ff[1] + g[_KP] * ey + g[_KI] * integ_xy[r, 1]
        lim = min(g[_SPEED], np.sqrt(2.0 * g[_ACC] * dist) + np.hypot(ff[0], ff[1]))
        lx, ly = _limit(rx, ry, lim)
        dx, dy = _limit(lx - cmd_xy[r, 0], ly - cmd_xy[r, 1], g[_ACC] * dt)
        vx, vy = cmd_xy[r, 0] + dx, cmd_xy[r, 1] + dy
        limited_xy = np.hypot(vx - rx, vy - ry) > 1e-6
        target_heading = target[2]
        if g[_HOLO] < 0.5 and dist > UNICYCLE_FACE_PATH_M:
            # Differential drive: face the path (or its reverse, whichever is nearer) ...
            path = np.arctan2(ry, rx)
            if abs(_wrap(path - th)) > np.pi / 2:
                path += np.pi
            target_heading = path
        if g[_HOLO] < 0.5:
            # ... and drive only the part of the reference along the heading.
            c0, s0 = np.cos(th), np.sin(th)
            along = (vx * c0 + vy * s0) * max(np.cos(_wrap(target_heading - th)), 0.0)
            vx, vy = along * c0, along * s0
        # 2. heading PID
        eh = _wrap(target_heading - th)
        wraw = ff[2] + g[_HKP] * eh + g[_HKI] * integ_h[r]
        wlim = min(g[_WMAX], np.sqrt(2.0 * g[_WACC] * abs(eh))) + abs(ff[2])
        w = min(max(wraw, -wlim), wlim)
        w = cmd_w[r] + min(max(w - cmd_w[r], -g[_WACC] * dt), g[_WACC] * dt)
        limited_h = abs(w - wraw) > 1e-6
        # lag feed-forward and derivative on the measurement
        cx = vx + g[_TAU_XY] * (vx - cmd_xy[r, 0]) / dt + g[_KD] * (vx - vel[0])
        cy = vy + g[_TAU_XY] * (vy - cmd_xy[r, 1]) / dt + g[_KD] * (vy - vel[1])
        cw = w + g[_TAU_W] * (w - cmd_w[r]) / dt + g[_HKD] * (w - vel[2])
        # 3. to voltages in the robot frame
        c, s = np.cos(th), np.sin(th)
        bx, by = c * cx + s * cy, -s * cx + c * cy
        for i in range(n):
            up[i] = vpt[i, 0] * bx + vpt[i, 1] * by
            uh[i] = vpt[i, 2] * cw
        # 4. scaling
        k = _scale_row(up, uh, g[_VOLT], g[_SHARE], out[r, :n])
        saturated = k < 1.0 - 1e-9
        # 5. anti-windup
        if not (saturated or limited_xy) and dist < g[_IZONE]:
            ix, iy = _limit(integ_xy[r, 0] + ex * dt, integ_xy[r, 1] + ey * dt, g[_IMAX])
            integ_xy[r, 0], integ_xy[r, 1] = ix, iy
        if not (saturated or limited_h) and abs(eh) < g[_HIZONE]:
            integ_h[r] = min(max(integ_h[r] + eh * dt, -g[_HIMAX]), g[_HIMAX])
        cmd_xy[r, 0], cmd_xy[r, 1], cmd_w[r] = vx, vy, w
        out[r, n], out[r, n + 1], out[r, n + 2], out[r, n + 3] = vx, vy, w, k


@dataclass
class ControllerState:
    """The controllers' memory for a batch of r robots (field frame, SI units)."""

    integral_xy: NDArray[np.float64]  # (r, 2) m s
    integral_heading: NDArray[np.float64]  # (r,) rad s
    command_xy: NDArray[np.float64]  # (r, 2) m/s, last reference velocity (slew limit)
    command_omega: NDArray[np.float64]  # (r,) rad/s, last reference turn rate

    @classmethod
    def zeros(cls, n_robots: int) -> ControllerState:
        return cls(
            np.zeros((n_robots, 2)), np.zeros(n_robots), np.zeros((n_robots, 2)), np.zeros(n_robots)
        )


@dataclass(frozen=True)
class ControlOutput:
    """One tick's result: wheel ``voltages`` (r, n) in V, the reference field-frame velocity
    ``command_xy`` (r, 2) in m/s, turn rate ``command_omega`` (r,) in rad/s, and ``scale`` (r,)."""

    voltages: NDArray[np.float64]
    command_xy: NDArray[np.float64]
    command_omega: NDArray[np.float64]
    scale: NDArray[np.float64]


_NO_TWIST = np.zeros(3)  # no feed-forward (m/s, m/s, rad/s)
_NO_TWIST.setflags(write=False)


def _vec3(a: object) -> bool:
    """Whether ``a`` is a (3,) NumPy array (any dtype: copying it into the row converts)."""
    return type(a) is np.ndarray and a.shape == (3,)


def _rows(a: ArrayLike, r: int) -> NDArray[np.float64]:
    """``a`` as (r, 3) floats (a view where it can be; any 3 r numbers, as ``np.reshape``)."""
    return np.asarray(a, dtype=float).reshape(r, 3)


class PoseController:
    """Position and heading PIDs with scaling for ``n_robots`` robots of one preset.

    Args:
        robot: the robot preset (gains, limits, wheels, motor).
        n_robots: batch size.
        dt: control period (s).
    """

    def __init__(self, robot: RobotConfig, n_robots: int, dt: float) -> None:
        cfg = self.cfg = robot.controller
        body = BodyModel.from_config(robot)
        self.wheels, self.motor = body.wheels, body.motor
        self.holonomic = robot.drive == "omni"
        self.dt = dt
        self.n_robots = n_robots
        self.state = ControllerState.zeros(n_robots)
        # Time constants (s) of the translation and rotation responses to voltage.
        a = np.diag(state_space(body).A)
        self.tau_xy, self.tau_omega = -1.0 / a[0], -1.0 / a[2]
        p, h = cfg.position, cfg.heading
        self.gains = KernelGains(
            kp=p.kp,
            ki=p.ki,
            kd=p.kd,
            integral_max=p.integral_max,
            integral_zone=p.integral_zone,
            heading_kp=h.kp,
            heading_ki=h.ki,
            heading_kd=h.kd,
            heading_integral_max=h.integral_max,
            heading_integral_zone=h.integral_zone,
            heading_share=cfg.heading_share,
            accel_max=cfg.accel_max,
            speed_max=cfg.speed_max,
            turn_rate_max=cfg.turn_rate_max,
            turn_accel_max=cfg.turn_accel_max,
            tau_xy=self.tau_xy,
            tau_omega=self.tau_omega,
            voltage_max=self.motor.voltage_max,
            dt=dt,
            holonomic=1.0 if self.holonomic else 0.0,
        )
        self._gains = pack_gains(self.gains)  # what the kernel reads
        # Voltage per unit twist: U = (b/a) W twist_rcs.
        self._volt_per_twist = (self.motor.b / self.motor.a) * self.wheels.jacobian
        # The kernel's input rows (pose, twist, target, feed-forward), refilled every step.
        self._inputs = np.zeros((n_robots, 12))
        self._input_row = self._inputs[0]

    @property
    def signature(self) -> bytes:
        """Gains, wheels and period as bytes: controllers with equal ones can be
        :meth:`sharing` one."""
        return self._gains.tobytes() + self._volt_per_twist.tobytes()

    @classmethod
    def sharing(cls, controllers: Sequence[PoseController]) -> PoseController:
        """One controller for the robots of ``controllers`` (one robot each, of one preset and
        period) whose memory becomes rows of its own: a step of it is a step of each of them,
        with the same numbers (the kernel treats each row alone), and each can still be
        stepped alone. For several robots in one process: one kernel call per tick, not one
        per robot.

        Raises:
            ValueError: a controller of several robots, or of other gains, wheels or period.
        """
        first = controllers[0]
        for c in controllers:
            if c.n_robots != 1:
                raise ValueError(f"sharing: a controller of {c.n_robots} robots, need 1 each")
            if c.signature != first.signature:
                raise ValueError("sharing: the controllers differ in gains, wheels or period")
        batch = copy.copy(first)
        r = batch.n_robots = len(controllers)
        batch._inputs = np.zeros((r, 12))
        batch._input_row = batch._inputs[0]
        st = batch.state = ControllerState.zeros(r)
        for k, c in enumerate(controllers):
            row, views = slice(k, k + 1), {}
            for f in dataclasses.fields(ControllerState):
                shared = getattr(st, f.name)
                shared[row] = getattr(c.state, f.name)  # its memory so far, then a view of it
                views[f.name] = shared[row]
            c.state = ControllerState(**views)
        return batch

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Clear the integrators and slew memory (of the robots in ``mask``, default all)."""
        m = slice(None) if mask is None else np.asarray(mask, bool)
        self.state.integral_xy[m] = 0.0
        self.state.integral_heading[m] = 0.0
        self.state.command_xy[m] = 0.0
        self.state.command_omega[m] = 0.0

    def step(
        self,
        pose: ArrayLike,
        twist_fcs: ArrayLike,
        target: ArrayLike,
        target_twist_fcs: ArrayLike | None = None,
    ) -> ControlOutput:
        """One control tick.

        Args:
            pose: (r, 3) estimated poses ``[x, y, theta]`` (m, rad, FCS).
            twist_fcs: (r, 3) estimated velocities ``[vx, vy, omega]`` (FCS).
            target: (r, 3) target poses.
            target_twist_fcs: (r, 3) feed-forward velocities of a moving target (default zero).

        Returns:
            The wheel voltages and the commands behind them.
        """
        r = self.n_robots
        # One packed input for the kernel: a call per robot per tick, and each array argument
        # costs the compiled call a type check.
        ff = _NO_TWIST if target_twist_fcs is None else target_twist_fcs
        if r == 1:  # a robot's own controller: one copy of the 12 numbers
            inp = self._inputs
            if _vec3(pose) and _vec3(twist_fcs) and _vec3(target) and _vec3(ff):
                # The agent's case (its own (3,) arrays): copied into the kept input row, no
                # new array and no conversion; this runs per robot per tick.
                row = self._input_row
                row[0:3], row[3:6], row[6:9], row[9:12] = pose, twist_fcs, target, ff
            else:
                parts = (pose, twist_fcs, target, ff)
                if any(np.size(a) != 3 for a in parts):
                    raise ValueError(
                        f"pose, twist, target, feed-forward: need 3 numbers each, "
                        f"got {[np.shape(a) for a in parts]}"
                    )
                inp[0] = np.concatenate(parts, axis=None, dtype=float)
        else:
            inp = self._inputs
            inp[:, 0:3] = _rows(pose, r)
            inp[:, 3:6] = _rows(twist_fcs, r)
            inp[:, 6:9] = _rows(target, r)
            inp[:, 9:12] = 0.0 if target_twist_fcs is None else _rows(ff, r)
        return self.step_rows(inp)

    def step_rows(self, inputs: NDArray[np.float64]) -> ControlOutput:
        """:meth:`step` with the inputs packed as the kernel takes them: ``inputs`` (r, 12),
        float64, C order, row ``k`` = robot ``k``'s pose, twist, target and feed-forward twist
        (3 each, as in :meth:`step`). Not checked: for callers that pack their own arrays."""
        n = self.wheels.n
        out = self._step_packed(inputs)
        return ControlOutput(out[:, :n], out[:, n : n + 2], out[:, n + 2], out[:, n + 3])

    def voltages_rows(self, inputs: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`step_rows`' ``voltages`` (r, n) (V) alone, the same step: for the per-tick
        caller that reads nothing else (no result object, no views it would not read)."""
        return self._step_packed(inputs)[:, : self.wheels.n]

    def _step_packed(self, inputs: NDArray[np.float64]) -> NDArray[np.float64]:
        """One kernel step on the packed ``inputs`` (r, 12): a new (r, n + 4) array of the
        voltages (n), ``command_xy`` (2), ``command_omega`` and ``scale``."""
        st = self.state
        out = np.empty((self.n_robots, self.wheels.n + 4))
        _control_kernel(
            inputs,
            self._gains,
            self._volt_per_twist,
            st.integral_xy,
            st.integral_heading,
            st.command_xy,
            st.command_omega,
            out,
        )
        return out
