"""Wheel, motor and traction model: the forces the drive wheels put on each robot body.

Every physics step, for every robot r and drive wheel i (robot frame, SI units):

- contact-point velocity ``c = (vx - omega py, vy + omega px)``; its part along the wheel's
  rolling direction ``d`` is the ground speed ``v_g``, across it the lateral speed ``v_lat``;
- the wheel's rim speed ``v_r`` (its own spin state, rotor inertia reflected as ``m_rim``) is
  driven by the motor ``a U - b v_r`` and held back by the traction force ``F``;
- traction ``F = k (v_r - v_g)`` (slip stiffness k), capped by friction ``|F| <= mu N`` with the
  normal load ``N = m g / n``. The rim speed is updated implicitly::

      v_r' = (m_rim v_r / dt + a U + k v_g) / (m_rim / dt + b + k)

  and, when ``F`` would exceed the cap, with the capped force instead (the wheel slips);
- across the wheel: omni rollers give a small rolling resistance ``-c_roll N tanh(v_lat / 5 cm/s)``;
  a fixed wheel (differential drive) grips like the traction, capped by ``mu N``.

The free encoder wheels roll with the ground: their angle advances by ``v_g dt / r_free``, times
``(1 + noise)`` supplied per control tick. They never slip.

The kernel is one compiled loop (numba) over all robots so that the per-step Python stays thin.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.sim.traction_reference``.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from omnisoccer.core.config import RobotConfig
from omnisoccer.robot.kinematics import WheelGeometry
from omnisoccer.robot.motor import DcMotor

GRAVITY = 9.81  # m/s^2
LATERAL_SMOOTHING_MPS = 0.05  # speed (m/s) over which roller resistance reaches its full value

# Columns of the per-robot parameter table.
P_A, P_B, P_VMAX, P_RIM_MASS, P_NORMAL, P_MU, P_K, P_ROLL, P_FIXED, P_R_WHEEL, P_R_FREE = range(11)
N_PARAMS = 11


class TractionState(NamedTuple):
    """Arrays the kernel reads and writes, padded to the largest wheel count.

    A tuple in the order :func:`traction_step` takes them after ``dt``, so that the simulator
    calls ``traction_step(qpos, qvel, qfrc, qadr, dadr, dt, *state)``; the arrays are changed in
    place, never replaced.

    Attributes:
        params: (N, 11) per-robot constants (columns ``P_*``).
        n_wheels, n_free: (N,) wheel counts.
        wheel_pos, wheel_dir: (N, W, 2) drive wheels (m, unit; RCS).
        free_pos, free_dir: (N, F, 2) free encoder wheels.
        voltage: (N, W) commanded voltages (V), held between control ticks.
        rim_speed: (N, W) drive-wheel rim speeds (m/s).
        wheel_angle: (N, W) drive-wheel angles (rad).
        free_angle: (N, F) free-wheel angles (rad).
        free_noise: (N, F) relative rolling noise for the current control tick.
        slipping: (N, W) whether each wheel's traction hit the friction cap last step.
    """

    params: NDArray[np.float64]
    n_wheels: NDArray[np.int64]
    n_free: NDArray[np.int64]
    wheel_pos: NDArray[np.float64]
    wheel_dir: NDArray[np.float64]
    free_pos: NDArray[np.float64]
    free_dir: NDArray[np.float64]
    voltage: NDArray[np.float64]
    rim_speed: NDArray[np.float64]
    wheel_angle: NDArray[np.float64]
    free_angle: NDArray[np.float64]
    free_noise: NDArray[np.float64]
    slipping: NDArray[np.bool_]

    @classmethod
    def from_robots(cls, robots: list[RobotConfig]) -> TractionState:
        """The state of ``robots`` at rest: their constants, wheel layouts and zero motion."""
        n = len(robots)
        w_max = max(len(r.wheels.angles_deg) for r in robots)
        f_max = max((len(r.free_wheels.angles_deg) if r.free_wheels else 0) for r in robots)
        f_max = max(f_max, 1)
        st = cls(
            params=np.zeros((n, N_PARAMS)),
            n_wheels=np.zeros(n, np.int64),
            n_free=np.zeros(n, np.int64),
            wheel_pos=np.zeros((n, w_max, 2)),
            wheel_dir=np.zeros((n, w_max, 2)),
            free_pos=np.zeros((n, f_max, 2)),
            free_dir=np.zeros((n, f_max, 2)),
            voltage=np.zeros((n, w_max)),
            rim_speed=np.zeros((n, w_max)),
            wheel_angle=np.zeros((n, w_max)),
            free_angle=np.zeros((n, f_max)),
            free_noise=np.zeros((n, f_max)),
            slipping=np.zeros((n, w_max), bool),
        )
        for k, r in enumerate(robots):
            wg = WheelGeometry.from_config(r.wheels)
            motor = DcMotor.from_config(r.motor, r.wheels.radius, r.wheels.inertia)
            st.n_wheels[k] = wg.n
            st.wheel_pos[k, : wg.n] = wg.positions
            st.wheel_dir[k, : wg.n] = wg.directions
            p = st.params[k]
            p[P_A], p[P_B], p[P_VMAX], p[P_RIM_MASS] = (
                motor.a,
                motor.b,
                motor.voltage_max,
                motor.rim_mass,
            )
            p[P_NORMAL] = r.mass * GRAVITY / wg.n
            p[P_MU], p[P_K] = r.wheels.friction, r.wheels.slip_stiffness
            p[P_ROLL] = r.wheels.roller_resistance
            p[P_FIXED] = 1.0 if r.wheels.lateral == "fixed" else 0.0
            p[P_R_WHEEL] = r.wheels.radius
            if r.free_wheels is not None:
                fg = WheelGeometry.from_config(r.free_wheels)
                st.n_free[k] = fg.n
                st.free_pos[k, : fg.n] = fg.positions
                st.free_dir[k, : fg.n] = fg.directions
                p[P_R_FREE] = r.free_wheels.radius
        return st

    def reset(self) -> None:
        """Wheels at rest, angles zero, no command."""
        for a in (self.voltage, self.rim_speed, self.wheel_angle, self.free_angle, self.free_noise):
            a[:] = 0.0
        self.slipping[:] = False


@numba.njit(cache=True, fastmath=False)
def traction_step(
    qpos: NDArray[np.float64],
    qvel: NDArray[np.float64],
    qfrc: NDArray[np.float64],
    qadr: NDArray[np.int64],
    dadr: NDArray[np.int64],
    dt: float,
    params: NDArray[np.float64],
    n_wheels: NDArray[np.int64],
    n_free: NDArray[np.int64],
    wheel_pos: NDArray[np.float64],
    wheel_dir: NDArray[np.float64],
    free_pos: NDArray[np.float64],
    free_dir: NDArray[np.float64],
    voltage: NDArray[np.float64],
    rim_speed: NDArray[np.float64],
    wheel_angle: NDArray[np.float64],
    free_angle: NDArray[np.float64],
    free_noise: NDArray[np.float64],
    slipping: NDArray[np.bool_],
) -> None:
    """Advance every robot's wheels by ``dt`` and write the body forces into ``qfrc``.

    ``qadr[r]``/``dadr[r]`` are the qpos/qvel addresses of robot r's (x, y, yaw) joints; the
    forces go to ``qfrc[dadr[r] : dadr[r] + 3]`` as world-frame (Fx, Fy, torque).
    """
    for r in range(qadr.shape[0]):
        th = qpos[qadr[r] + 2]
        c, s = np.cos(th), np.sin(th)
        vxw, vyw, w = qvel[dadr[r]], qvel[dadr[r] + 1], qvel[dadr[r] + 2]
        u = c * vxw + s * vyw
        v = -s * vxw + c * vyw
        a, b, vmax, m_rim = params[r, P_A], params[r, P_B], params[r, P_VMAX], params[r, P_RIM_MASS]
        normal, mu, k = params[r, P_NORMAL], params[r, P_MU], params[r, P_K]
        f_cap = mu * normal
        fx = 0.0
        fy = 0.0
        tau = 0.0
        for i in range(n_wheels[r]):
            px, py = wheel_pos[r, i, 0], wheel_pos[r, i, 1]
            dx, dy = wheel_dir[r, i, 0], wheel_dir[r, i, 1]
            cu = u - w * py
            cv = v + w * px
            vg = dx * cu + dy * cv
            vlat = -dy * cu + dx * cv
            volt = min(max(voltage[r, i], -vmax), vmax)
            vr = rim_speed[r, i]
            inertia_term = m_rim * vr / dt
            vr_new = (inertia_term + a * volt + k * vg) / (m_rim / dt + b + k)
            f = k * (vr_new - vg)
            slip = False
            if f > f_cap or f < -f_cap:
                f = f_cap if f > 0 else -f_cap
                vr_new = (inertia_term + a * volt - f) / (m_rim / dt + b)
                slip = True
            rim_speed[r, i] = vr_new
            wheel_angle[r, i] += vr_new * dt / params[r, P_R_WHEEL]
            slipping[r, i] = slip
            if params[r, P_FIXED] > 0.5:
                f_lat = -k * vlat
                f_lat = min(max(f_lat, -f_cap), f_cap)
            else:
                f_lat = -params[r, P_ROLL] * normal * np.tanh(vlat / LATERAL_SMOOTHING_MPS)
            fbx = f * dx - f_lat * dy
            fby = f * dy + f_lat * dx
            fx += fbx
            fy += fby
            tau += px * fby - py * fbx
        for j in range(n_free[r]):
            px, py = free_pos[r, j, 0], free_pos[r, j, 1]
            vg = free_dir[r, j, 0] * (u - w * py) + free_dir[r, j, 1] * (v + w * px)
            free_angle[r, j] += vg * dt * (1.0 + free_noise[r, j]) / params[r, P_R_FREE]
        qfrc[dadr[r]] = c * fx - s * fy
        qfrc[dadr[r] + 1] = s * fx + c * fy
        qfrc[dadr[r] + 2] = tau
