"""Potential-field trajectory: the next target pose and feed-forward velocity for the PID.

For a batch of ``r`` robots (one team or a whole match) against ``k`` obstacles, all in one
frame (FCS or attack frame; the maths does not care), per robot ``i``:

* attraction ``F_a = e / max(|e|, d_slow)`` towards the goal, ``e = goal - p``;
* repulsion from every obstacle ``j`` (teammates, opponents, the ball when it must be walked
  around) at its **predicted** position ``o_j + v_j * tau_j``, ``tau_j = min(|p - o_j| / v, 1 s)``
  (opponent motion prediction), with surface distance ``s = |p - o_j'| - r_i - r_j``:
  ``F_r = k_rep (1/s - 1/s0) / s^2`` along ``p - o_j'`` for ``s < s0`` (Khatib), faded out when
  the goal itself lies within ``s0`` of the obstacle (so a robot may still mark or tackle);
* field limits: the same law from the four border lines ``limit`` outside the field lines;
* local-minimum escape: a tangential term ``|F_r| * n`` with ``n`` perpendicular to ``e``,
  on the side away from the obstacles (kept per robot in :class:`EscapeState` so it does not
  dither), which circulates the robot round an obstacle that sits on its path.

The force's direction ``u`` gives the target and the feed-forward so that the pose
controller's reference ``v_ff + kp (target - p)`` is the wanted speed
``v_des = min(v_max, sqrt(2 a |e|))`` along ``u``::

    step = min(|e|, lookahead, v_des / kp);  target = p + u step
    v_ff = u (v_des - kp step) + v_goal

Within ``arrive`` of the goal the goal itself is the target and only its own velocity is fed
forward, leaving the last centimetres to the controller's braking profile.

Each compiled kernel has a plain NumPy twin that states its maths, tested to agree with
it, in ``omnisoccer.strategy.potential_reference``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from omnisoccer.core.kernel_args import kernel_array


@dataclass(frozen=True)
class FieldParams:
    """Potential-field parameters (m, s, m/s).

    Attributes:
        d_slow: attraction saturates beyond this distance (m).
        k_rep: repulsion gain.
        influence: repulsion acts within this surface distance (m).
        limit: the virtual walls stand this far outside the field lines (m).
        lookahead: the target lies at most this far ahead (m).
        speed_max: feed-forward speed cap (m/s).
        accel: deceleration used for the speed profile (m/s^2).
        predict_max: opponents are predicted at most this far ahead (s).
        arrive: within this distance (m) the goal itself is the target.
        kp: the pose controller's position gain (1/s), to split speed into target and feed-forward.
    """

    d_slow: float = 0.5
    k_rep: float = 0.08
    influence: float = 0.6
    limit: float = 0.6
    lookahead: float = 0.6
    speed_max: float = 3.0
    accel: float = 2.0
    predict_max: float = 1.0
    arrive: float = 0.25
    kp: float = 3.0


@dataclass
class EscapeState:
    """Per-robot side (+1 left / -1 right) of the tangential escape term."""

    side: NDArray[np.float64]

    @classmethod
    def zeros(cls, n: int) -> EscapeState:
        return cls(np.zeros(n))


class PlanOutput(NamedTuple):
    """Planned ``target`` (r, 3) poses and ``target_twist`` (r, 3) feed-forward velocities,
    and the ``force`` (r, 2) behind them (a named tuple: every robot's plan makes one)."""

    target: NDArray[np.float64]
    target_twist: NDArray[np.float64]
    force: NDArray[np.float64]


def plan(
    pose: ArrayLike,
    goal: ArrayLike,
    obstacles: ArrayLike,
    obstacle_radius: ArrayLike,
    robot_radius: ArrayLike,
    half_size: tuple[float, float],
    goal_vel: ArrayLike | None = None,
    obstacle_vel: ArrayLike | None = None,
    ignore: ArrayLike | None = None,
    params: FieldParams = FieldParams(),
    escape: EscapeState | None = None,
) -> PlanOutput:
    """One planning step for ``r`` robots.

    Args:
        pose: (r, 3) current poses ``[x, y, theta]``.
        goal: (r, 3) goal poses from the behaviours.
        obstacles: (k, 2) obstacle centres (shared by all robots).
        obstacle_radius: (k,) their radii (m).
        robot_radius: (r,) the robots' radii (m).
        half_size: (half length, half width) of the field (m).
        goal_vel: (r, 3) the goals' own velocities (m/s, rad/s), default zero.
        obstacle_vel: (k, 2) obstacle velocities for prediction, default zero.
        ignore: (r, k) bool, obstacles a robot must not avoid (itself, the ball when it is
            meant to touch it).
        params: field parameters.
        escape: per-robot escape memory, updated in place.

    Returns:
        The targets and feed-forward velocities.
    """
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(pose, float)))
    g = np.ascontiguousarray(np.atleast_2d(np.asarray(goal, float)))
    r = len(p)
    obs = np.ascontiguousarray(np.asarray(obstacles, float).reshape(-1, 2))
    k = len(obs)
    orad = np.ascontiguousarray(np.broadcast_to(np.asarray(obstacle_radius, float), (k,)))
    rrad = np.ascontiguousarray(np.broadcast_to(np.asarray(robot_radius, float), (r,)))
    gv = np.zeros((r, 3)) if goal_vel is None else np.atleast_2d(np.asarray(goal_vel, float))
    ov = np.zeros((k, 2)) if obstacle_vel is None else np.asarray(obstacle_vel, float)
    ign = np.zeros((r, k), np.bool_) if ignore is None else np.asarray(ignore, np.bool_)
    return plan_arrays(
        p,
        g,
        np.ascontiguousarray(gv, float),
        obs,
        np.ascontiguousarray(ov, float),
        orad,
        rrad,
        np.ascontiguousarray(ign),
        (float(half_size[0]), float(half_size[1])),
        params,
        escape,
    )


def plan_arrays(
    pose: NDArray[np.float64],
    goal: NDArray[np.float64],
    goal_vel: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    obstacle_vel: NDArray[np.float64],
    obstacle_radius: NDArray[np.float64],
    robot_radius: NDArray[np.float64],
    ignore: NDArray[np.bool_],
    half_size: tuple[float, float],
    params: FieldParams,
    escape: EscapeState | None,
) -> PlanOutput:
    """:func:`plan` without argument conversion: every array C-contiguous, float64 (``ignore``
    bool), shapes as in :func:`plan`, none optional. For callers that build them anyway."""
    r = pose.shape[0]
    side = np.zeros(r) if escape is None else escape.side
    pr = params
    target = np.empty((r, 3))
    twist = np.empty((r, 3))
    force = np.empty((r, 2))
    _plan_kernel(
        pose,
        goal,
        goal_vel,
        obstacles,
        obstacle_vel,
        kernel_array(obstacle_radius),
        kernel_array(robot_radius),
        ignore,
        half_size[0],
        half_size[1],
        pr.d_slow,
        pr.k_rep,
        pr.influence,
        pr.limit,
        pr.lookahead,
        pr.speed_max,
        pr.accel,
        pr.predict_max,
        pr.arrive,
        pr.kp,
        side,
        escape is not None,
        target,
        twist,
        force,
    )
    return PlanOutput(target, twist, force)


def _khatib(s: float, k_rep: float, influence: float) -> float:
    """Repulsion magnitude at surface distance ``s`` (m): k (1/s - 1/s0) / s^2, capped."""
    s = max(s, 0.03)
    if s >= influence:
        return 0.0
    return min(k_rep * (1.0 / s - 1.0 / influence) / (s * s), 20.0)


@njit(cache=True)
def _plan_kernel(
    p,
    g,
    gv,
    obs,
    ov,
    orad,
    rrad,
    ign,
    hx0,
    hy0,
    d_slow,
    k_rep,
    influence,
    limit,
    lookahead,
    speed_max,
    accel,
    predict_max,
    arrive,
    kp,
    side,
    keep_side,
    target,
    twist,
    force,
):  # pragma: no cover - compiled
    """The per-robot loop of :func:`plan` (see the module doc for the terms)."""
    r, k = p.shape[0], obs.shape[0]
    hx, hy = hx0 + limit, hy0 + limit
    for i in range(r):
        ex, ey = g[i, 0] - p[i, 0], g[i, 1] - p[i, 1]
        dist = math.sqrt(ex * ex + ey * ey)
        den = max(dist, d_slow)
        fx, fy = ex / den, ey / den  # attraction
        rx, ry = 0.0, 0.0
        for j in range(k):
            if ign[i, j]:
                continue
            dx0, dy0 = p[i, 0] - obs[j, 0], p[i, 1] - obs[j, 1]
            tau = min(math.sqrt(dx0 * dx0 + dy0 * dy0) / speed_max, predict_max)
            ox, oy = obs[j, 0] + ov[j, 0] * tau, obs[j, 1] + ov[j, 1] * tau
            dx, dy = p[i, 0] - ox, p[i, 1] - oy
            n = max(math.sqrt(dx * dx + dy * dy), 1e-6)
            mag = _khatib_nb(n - rrad[i] - orad[j], k_rep, influence)
            if mag == 0.0:
                continue
            gdx, gdy = g[i, 0] - ox, g[i, 1] - oy
            fade = (math.sqrt(gdx * gdx + gdy * gdy) - orad[j] - rrad[i]) / influence
            mag *= min(max(fade, 0.0), 1.0)
            rx += mag * dx / n
            ry += mag * dy / n
        # field limits
        wx = _khatib_nb(hx + p[i, 0] - rrad[i], k_rep, influence) - _khatib_nb(
            hx - p[i, 0] - rrad[i], k_rep, influence
        )
        wy = _khatib_nb(hy + p[i, 1] - rrad[i], k_rep, influence) - _khatib_nb(
            hy - p[i, 1] - rrad[i], k_rep, influence
        )
        # tangential escape
        if dist > 1e-9:
            ux, uy = ex / dist, ey / dist
        else:
            ux, uy = 1.0, 0.0
        px, py = -uy, ux
        rn = math.sqrt(rx * rx + ry * ry)
        sd = rx * px + ry * py
        sgn = 1.0 if sd > 0 else (-1.0 if sd < 0 else 0.0)
        if keep_side:
            if side[i] != 0.0 and rn > 1e-3:
                sgn = side[i]
            elif sgn == 0.0:
                sgn = 1.0
            side[i] = sgn if rn > 1e-3 else 0.0
        if sgn == 0.0:
            sgn = 1.0
        tx, ty = 0.0, 0.0
        if rx * ux + ry * uy < 0.0:
            tx, ty = rn * sgn * px, rn * sgn * py
        Fx, Fy = fx + rx + wx + tx, fy + ry + wy + ty
        fn = max(math.sqrt(Fx * Fx + Fy * Fy), 1e-9)
        force[i, 0], force[i, 1] = Fx, Fy
        if dist <= arrive:
            target[i, 0], target[i, 1] = g[i, 0], g[i, 1]
            twist[i, 0], twist[i, 1] = gv[i, 0], gv[i, 1]
        else:
            v_des = min(speed_max, math.sqrt(2.0 * accel * dist))
            step = min(dist, lookahead, v_des / kp)
            speed = max(0.0, v_des - kp * step)
            target[i, 0] = p[i, 0] + Fx / fn * step
            target[i, 1] = p[i, 1] + Fy / fn * step
            twist[i, 0] = Fx / fn * speed + gv[i, 0]
            twist[i, 1] = Fy / fn * speed + gv[i, 1]
        target[i, 2] = g[i, 2]
        twist[i, 2] = gv[i, 2]


_khatib_nb = njit(cache=True)(_khatib)
