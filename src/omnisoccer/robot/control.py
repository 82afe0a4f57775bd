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

Differential-drive robots cannot move sideways: while far from the target they face the way
they must go (forward or backward, whichever needs less turning) and drive forward at the share
of the command that lies along their heading.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.config import RobotConfig
from omnisoccer.core.geometry import wrap_pi
from omnisoccer.robot.dynamics import BodyModel, state_space


@dataclass(frozen=True)
class ScaledVoltages:
    """Result of the scaling step for a batch: ``voltages`` (r, n) in V, ``scale`` (r,) in [0, 1]
    applied to the position part, and ``saturated`` (r,) where that scale is below 1."""

    voltages: NDArray[np.float64]
    scale: NDArray[np.float64]
    saturated: NDArray[np.bool_]


def scale_voltages(
    u_position: ArrayLike, u_heading: ArrayLike, voltage_max: float, heading_share: float
) -> ScaledVoltages:
    """Combine position and heading voltages without exceeding ``voltage_max``.

    Args:
        u_position: (r, n) voltages of the position controller (V).
        u_heading: (r, n) voltages of the heading controller (V).
        voltage_max: the motor limit (V).
        heading_share: the heading part is clipped to this share of the limit.

    Returns:
        ``k u_position + clip(u_heading)`` with the largest ``k`` in [0, 1] that keeps every
        motor within the limit.
    """
    up = np.atleast_2d(np.asarray(u_position, float))
    head_max = heading_share * voltage_max
    uh = np.atleast_2d(np.asarray(u_heading, float))
    peak_h = np.max(np.abs(uh), axis=1, keepdims=True)
    uh = uh * np.minimum(1.0, head_max / np.maximum(peak_h, 1e-12))
    # Largest k with |k up_i + uh_i| <= V for every wheel i:  k <= (V - sign(up_i) uh_i) / |up_i|.
    room = voltage_max - np.sign(up) * uh
    with np.errstate(divide="ignore", invalid="ignore"):
        k_wheel = np.where(np.abs(up) > 1e-12, room / np.abs(up), np.inf)
    k = np.clip(np.min(k_wheel, axis=1), 0.0, 1.0)
    return ScaledVoltages(voltages=k[:, None] * up + uh, scale=k, saturated=k < 1.0 - 1e-9)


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
    """One tick's result: wheel ``voltages`` (r, n) in V, the commanded field-frame velocity
    ``command_xy`` (r, 2) in m/s, turn rate ``command_omega`` (r,) in rad/s, and ``scale`` (r,)."""

    voltages: NDArray[np.float64]
    command_xy: NDArray[np.float64]
    command_omega: NDArray[np.float64]
    scale: NDArray[np.float64]


class PoseController:
    """Position and heading PIDs with scaling for ``n_robots`` robots of one preset.

    Args:
        robot: the robot preset (gains, limits, wheels, motor).
        n_robots: batch size.
        dt: control period (s).
    """

    def __init__(self, robot: RobotConfig, n_robots: int, dt: float) -> None:
        self.cfg = robot.controller
        body = BodyModel.from_config(robot)
        self.wheels, self.motor = body.wheels, body.motor
        self.holonomic = robot.drive == "omni"
        self.dt = dt
        self.state = ControllerState.zeros(n_robots)
        # Time constants (s) of the translation and rotation responses to voltage.
        a = np.diag(state_space(body).A)
        self.tau_xy, self.tau_omega = -1.0 / a[0], -1.0 / a[2]
        # Voltage per unit twist: U = (b/a) W twist_rcs.
        self._volt_per_twist = (self.motor.b / self.motor.a) * self.wheels.jacobian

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
        cfg, st, dt = self.cfg, self.state, self.dt
        pose, vel, target = (np.atleast_2d(np.asarray(a, float)) for a in (pose, twist_fcs, target))
        ff = np.zeros_like(target) if target_twist_fcs is None else np.atleast_2d(target_twist_fcs)
        theta = pose[:, 2]

        # 1. position PID in the field frame
        err = target[:, :2] - pose[:, :2]
        p = cfg.position
        v_raw = ff[:, :2] + p.kp * err + p.ki * st.integral_xy
        brake = np.sqrt(2.0 * cfg.accel_max * np.linalg.norm(err, axis=1))
        speed_lim = np.minimum(cfg.speed_max, brake + np.linalg.norm(ff[:, :2], axis=1))
        v_ref = st.command_xy + _limit_norm(
            _limit_norm(v_raw, speed_lim) - st.command_xy, cfg.accel_max * dt
        )
        limited_xy = np.linalg.norm(v_ref - v_raw, axis=1) > 1e-6

        # 2. heading PID
        h = cfg.heading
        target_heading = target[:, 2]
        if not self.holonomic:
            target_heading, v_ref = _unicycle(theta, target_heading, err, v_raw, v_ref)
        e_h = wrap_pi(target_heading - theta)
        w_raw = ff[:, 2] + h.kp * e_h + h.ki * st.integral_heading
        w_lim = np.minimum(cfg.turn_rate_max, np.sqrt(2.0 * cfg.turn_accel_max * np.abs(e_h)))
        w_lim = w_lim + np.abs(ff[:, 2])
        w_ref = np.clip(w_raw, -w_lim, w_lim)
        w_ref = st.command_omega + np.clip(
            w_ref - st.command_omega, -cfg.turn_accel_max * dt, cfg.turn_accel_max * dt
        )
        limited_h = np.abs(w_ref - w_raw) > 1e-6
        accel_xy = (v_ref - st.command_xy) / dt
        accel_w = (w_ref - st.command_omega) / dt
        v_cmd = v_ref + self.tau_xy * accel_xy + p.kd * (v_ref - vel[:, :2])
        w_cmd = w_ref + self.tau_omega * accel_w + h.kd * (w_ref - vel[:, 2])

        # 3. to voltages, in the robot frame
        c, s = np.cos(theta), np.sin(theta)
        v_rcs = np.column_stack(
            [c * v_cmd[:, 0] + s * v_cmd[:, 1], -s * v_cmd[:, 0] + c * v_cmd[:, 1]]
        )
        u_pos = v_rcs @ self._volt_per_twist[:, :2].T
        u_head = w_cmd[:, None] * self._volt_per_twist[:, 2][None, :]

        # 4. scaling
        out = scale_voltages(u_pos, u_head, self.motor.voltage_max, cfg.heading_share)

        # 5. anti-windup: integrate only where nothing was limited or scaled down
        free = ~(out.saturated | limited_xy) & (np.linalg.norm(err, axis=1) < p.integral_zone)
        st.integral_xy[free] = _limit_norm(st.integral_xy[free] + err[free] * dt, p.integral_max)
        free_h = ~(out.saturated | limited_h) & (np.abs(e_h) < h.integral_zone)
        st.integral_heading[free_h] = np.clip(
            st.integral_heading[free_h] + e_h[free_h] * dt, -h.integral_max, h.integral_max
        )
        st.command_xy = v_ref
        st.command_omega = w_ref
        return ControlOutput(out.voltages, v_ref, w_ref, out.scale)


def _limit_norm(v: NDArray[np.float64], limit: float) -> NDArray[np.float64]:
    """Scale rows of ``v`` (r, 2) down to at most ``limit`` in length, keeping their direction."""
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return v * np.minimum(1.0, limit / np.maximum(n, 1e-12))


# Beyond this distance (m) a differential robot faces its path rather than the target heading.
_UNICYCLE_FACE_PATH_M = 0.15


def _unicycle(
    theta: NDArray[np.float64],
    target_heading: NDArray[np.float64],
    err: NDArray[np.float64],
    v_wanted: NDArray[np.float64],
    v_cmd: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Heading to hold and velocity to command for a robot that can only drive along its x.

    ``v_wanted`` (r, 2) is the unlimited PID output, whose direction is the path to face;
    ``v_cmd`` (r, 2) the limited reference, of which only the part along the heading is driven.
    """
    far = np.linalg.norm(err, axis=1) > _UNICYCLE_FACE_PATH_M
    path = np.arctan2(v_wanted[:, 1], v_wanted[:, 0])
    # Drive backwards when that needs less turning.
    back = np.abs(wrap_pi(path - theta)) > np.pi / 2
    path = np.where(back, path + np.pi, path)
    heading = np.where(far, path, target_heading)
    along = np.column_stack([np.cos(theta), np.sin(theta)])
    speed = np.einsum("rk,rk->r", v_cmd, along)
    # Only the part of the command along the current heading can be driven; none while facing away.
    misalign = np.abs(wrap_pi(heading - theta))
    speed = speed * np.clip(np.cos(misalign), 0.0, 1.0)
    return heading, along * speed[:, None]
