"""Readable twins of the compiled kernels in :mod:`omnisoccer.robot.control`.

Each function here computes what its kernel computes, in plain NumPy and with named gains, so a
reader can check the maths; the kernels stay the ones that run (a call of these costs ~20x
more). ``tests/robot/test_control_reference.py`` checks that both agree.

Twins: :func:`scale_row_reference` of ``_scale_row``; :func:`control_step_reference` of
``_control_kernel`` (it covers the helpers ``_limit`` and ``_wrap`` too).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from omnisoccer.robot.control import UNICYCLE_FACE_PATH_M, ControllerState, KernelGains


def _wrap(a: float) -> float:
    """Angle ``a`` (rad) wrapped into (-pi, pi]."""
    return float(np.pi - np.mod(np.pi - a, 2.0 * np.pi))


def _limit(v: NDArray[np.float64], lim: float) -> NDArray[np.float64]:
    """The 2-vector ``v`` shortened to length ``lim`` if it is longer (direction kept)."""
    n = np.hypot(v[0], v[1])
    return v * lim / n if n > lim and n > 1e-12 else v


def scale_row_reference(
    up: NDArray[np.float64], uh: NDArray[np.float64], voltage_max: float, heading_share: float
) -> tuple[NDArray[np.float64], float]:
    """The scaling step for one robot: ``(k up + s uh, k)`` (V, dimensionless).

    The heading part is shrunk by ``s = min(1, heading_share V / max|uh|)``; ``k`` is the largest
    value in [0, 1] with ``|k up_i + s uh_i| <= V`` for every motor ``i``, i.e.
    ``k = max(0, min(1, min_i (V - sign(up_i) s uh_i) / |up_i|))`` over the motors with
    ``up_i != 0``.
    """
    cap = heading_share * voltage_max
    peak = np.max(np.abs(uh))
    h = uh * (1.0 if peak <= cap else cap / peak)
    moving = np.abs(up) > 1e-12
    room = voltage_max - np.where(up > 0, h, -h)
    k = min([1.0, *(room[moving] / np.abs(up[moving]))])
    k = max(k, 0.0)
    return k * up + h, k


def control_step_reference(
    inputs: NDArray[np.float64],
    gains: KernelGains,
    volt_per_twist: NDArray[np.float64],
    state: ControllerState,
) -> tuple[NDArray[np.float64], ControllerState]:
    """One control tick for each robot ``r``, as the module doc of :mod:`~omnisoccer.robot.control`
    describes it; ``state`` is left as it is and the new one returned.

    With pose ``p = (x, y, theta)``, measured twist ``v_m``, target ``(g, theta_g)`` and
    feed-forward twist ``(v_ff, omega_ff)`` (``inputs[r]``, 3 numbers each, FCS), integrals ``I``,
    ``I_h`` and last commands ``c``, ``c_w`` (``state``), and period ``dt``:

    1. ``e = g - p_xy``; ``v_raw = v_ff + kp e + ki I``; ``v_lim`` is ``v_raw`` limited to
       ``min(speed_max, sqrt(2 accel_max |e|) + |v_ff|)``; ``v = c + limit(v_lim - c,
       accel_max dt)``.
    2. A differential robot farther than ``UNICYCLE_FACE_PATH_M`` faces the path
       ``atan2(v_raw)`` (or its reverse, whichever is within pi/2 of ``theta``), and keeps only
       ``v . (cos theta, sin theta) max(cos(theta_g' - theta), 0)`` along its heading.
    3. ``e_h = wrap(theta_g' - theta)``; ``w_raw = omega_ff + hkp e_h + hki I_h``, clipped to
       ``+-(min(turn_rate_max, sqrt(2 turn_accel_max |e_h|)) + |omega_ff|)``, then slewed from
       ``c_w`` by at most ``turn_accel_max dt``: ``w``.
    4. Commands with the lag feed-forward and the derivative on the measurement:
       ``v_c = v + tau_xy (v - c) / dt + kd (v - v_m)``, ``w_c = w + tau_omega (w - c_w) / dt +
       hkd (w - omega_m)``; in the robot frame ``b = R(-theta) v_c``; voltages
       ``up = M[:, :2] b``, ``uh = M[:, 2] w_c`` with ``M = volt_per_twist`` (n, 3).
    5. :func:`scale_row_reference` gives the voltages and ``k``.
    6. Anti-windup: ``I = limit(I + e dt, integral_max)`` only if ``k = 1``, the reference was
       not limited (``|v - v_raw| <= 1e-6``) and ``|e| < integral_zone``; the same for ``I_h``
       (clipped to ``+-heading_integral_max``, within ``heading_integral_zone``).

    Returns:
        ``out`` (r, n + 4): the n wheel voltages (V), the command ``v`` (m/s, FCS), ``w``
        (rad/s) and ``k``; and the new state (``c = v``, ``c_w = w``).
    """
    g, dt = gains, gains.dt
    n = volt_per_twist.shape[0]
    holonomic = g.holonomic >= 0.5
    new = ControllerState(
        state.integral_xy.copy(),
        state.integral_heading.copy(),
        state.command_xy.copy(),
        state.command_omega.copy(),
    )
    out = np.empty((inputs.shape[0], n + 4))
    for r, row in enumerate(inputs):
        pose, vel, target, ff = row[0:3], row[3:6], row[6:9], row[9:12]
        th = pose[2]
        integ, cmd, cmd_w = new.integral_xy[r], new.command_xy[r].copy(), new.command_omega[r]
        # 1. position PID
        e = target[:2] - pose[:2]
        dist = np.hypot(e[0], e[1])
        v_raw = ff[:2] + g.kp * e + g.ki * integ
        lim = min(g.speed_max, np.sqrt(2.0 * g.accel_max * dist) + np.hypot(ff[0], ff[1]))
        v = cmd + _limit(_limit(v_raw, lim) - cmd, g.accel_max * dt)
        limited_xy = np.hypot(*(v - v_raw)) > 1e-6
        # 2. differential drive
        heading_goal = target[2]
        if not holonomic and dist > UNICYCLE_FACE_PATH_M:
            path = np.arctan2(v_raw[1], v_raw[0])
            heading_goal = path + np.pi if abs(_wrap(path - th)) > np.pi / 2 else path
        if not holonomic:
            u = np.array([np.cos(th), np.sin(th)])
            v = u * ((v[0] * u[0] + v[1] * u[1]) * max(np.cos(_wrap(heading_goal - th)), 0.0))
        # 3. heading PID
        eh = _wrap(heading_goal - th)
        w_raw = ff[2] + g.heading_kp * eh + g.heading_ki * new.integral_heading[r]
        wlim = min(g.turn_rate_max, np.sqrt(2.0 * g.turn_accel_max * abs(eh))) + abs(ff[2])
        w = np.clip(w_raw, -wlim, wlim)
        w = cmd_w + np.clip(w - cmd_w, -g.turn_accel_max * dt, g.turn_accel_max * dt)
        limited_h = abs(w - w_raw) > 1e-6
        # 4. commands and voltages
        v_c = v + g.tau_xy * (v - cmd) / dt + g.kd * (v - vel[:2])
        w_c = w + g.tau_omega * (w - cmd_w) / dt + g.heading_kd * (w - vel[2])
        c, s = np.cos(th), np.sin(th)
        b = np.array([c * v_c[0] + s * v_c[1], -s * v_c[0] + c * v_c[1]])
        up = volt_per_twist[:, 0] * b[0] + volt_per_twist[:, 1] * b[1]
        uh = volt_per_twist[:, 2] * w_c
        # 5. scaling
        out[r, :n], k = scale_row_reference(up, uh, g.voltage_max, g.heading_share)
        saturated = k < 1.0 - 1e-9
        # 6. anti-windup
        if not (saturated or limited_xy) and dist < g.integral_zone:
            new.integral_xy[r] = _limit(integ + e * dt, g.integral_max)
        if not (saturated or limited_h) and abs(eh) < g.heading_integral_zone:
            new.integral_heading[r] = np.clip(
                new.integral_heading[r] + eh * dt, -g.heading_integral_max, g.heading_integral_max
            )
        new.command_xy[r], new.command_omega[r] = v, w
        out[r, n : n + 2], out[r, n + 2], out[r, n + 3] = v, w, k
    return out, new
