"""Readable twin of the compiled kernel in :mod:`omnisoccer.strategy.potential`.

:func:`plan_reference` computes what ``_plan_kernel`` computes, in NumPy over the obstacles of
each robot, so a reader can check the maths; the kernel stays the one that runs. The repulsion
law ``_khatib`` is already plain Python (the kernel's ``_khatib_nb`` is it, compiled).
``tests/strategy/test_potential_reference.py`` checks that both agree.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from omnisoccer.strategy.potential import FieldParams, PlanOutput, _khatib


def plan_reference(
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
    side: NDArray[np.float64],
    keep_side: bool,
) -> tuple[PlanOutput, NDArray[np.float64]]:
    """One planning step, as the module doc of :mod:`~omnisoccer.strategy.potential` gives it
    (arguments as :func:`~omnisoccer.strategy.potential.plan_arrays` takes them; ``side`` is
    left as it is and its new value returned).

    Per robot ``i`` at ``p`` with goal ``g`` (``e = g - p``), with ``K(s) = _khatib(s)``:

    - attraction ``F_a = e / max(|e|, d_slow)``;
    - repulsion ``F_r = sum_j K(|p - o_j'| - r_i - r_j) clip(f_j, 0, 1) (p - o_j') / |p - o_j'|``
      over the obstacles not ignored, at ``o_j' = o_j + v_j min(|p - o_j| / speed_max,
      predict_max)``, faded by ``f_j = (|g - o_j'| - r_j - r_i) / influence``;
    - walls at ``h = half_size + limit``: ``(K(h_x + p_x - r_i) - K(h_x - p_x - r_i), ...)``;
    - escape: with ``u = e / |e|`` and ``n = (-u_y, u_x)``, the side ``sgn(F_r . n)`` (kept
      from ``side`` while the repulsion lasts, if ``keep_side``) and, when ``F_r . u < 0``, the
      term ``|F_r| side n``;
    - ``F`` the sum; within ``arrive`` the goal and its velocity are the target and
      feed-forward; else ``v_des = min(speed_max, sqrt(2 accel |e|))``, ``step = min(|e|,
      lookahead, v_des / kp)``, target ``p + step F / |F|``, feed-forward
      ``(v_des - kp step) F / |F| + v_goal``. The heading is the goal's.

    Returns:
        The plan and the new ``side`` (r,).
    """
    pr = params
    r = pose.shape[0]
    side = side.copy()
    target, twist, force = np.empty((r, 3)), np.empty((r, 3)), np.empty((r, 2))
    hx, hy = half_size[0] + pr.limit, half_size[1] + pr.limit

    def k(s: float) -> float:
        return _khatib(s, pr.k_rep, pr.influence)

    for i in range(r):
        p, g, ri = pose[i, :2], goal[i, :2], robot_radius[i]
        e = g - p
        dist = np.hypot(e[0], e[1])
        f_att = e / max(dist, pr.d_slow)
        f_rep = np.zeros(2)
        for j in np.flatnonzero(~ignore[i]):
            tau = min(np.hypot(*(p - obstacles[j])) / pr.speed_max, pr.predict_max)
            o = obstacles[j] + obstacle_vel[j] * tau
            away = p - o
            n = max(np.hypot(away[0], away[1]), 1e-6)
            mag = k(n - ri - obstacle_radius[j])
            if mag == 0.0:
                continue
            fade = (np.hypot(*(g - o)) - obstacle_radius[j] - ri) / pr.influence
            f_rep += mag * min(max(fade, 0.0), 1.0) * away / n
        f_wall = np.array(
            [
                k(hx + p[0] - ri) - k(hx - p[0] - ri),
                k(hy + p[1] - ri) - k(hy - p[1] - ri),
            ]
        )
        u = e / dist if dist > 1e-9 else np.array([1.0, 0.0])
        normal = np.array([-u[1], u[0]])
        rn = np.hypot(f_rep[0], f_rep[1])
        sgn = float(np.sign(f_rep @ normal))
        if keep_side:
            if side[i] != 0.0 and rn > 1e-3:
                sgn = side[i]
            elif sgn == 0.0:
                sgn = 1.0
            side[i] = sgn if rn > 1e-3 else 0.0
        sgn = sgn or 1.0
        f_esc = rn * sgn * normal if f_rep @ u < 0.0 else np.zeros(2)
        f = f_att + f_rep + f_wall + f_esc
        force[i] = f
        if dist <= pr.arrive:
            target[i, :2], twist[i, :2] = g, goal_vel[i, :2]
        else:
            heading = f / max(np.hypot(f[0], f[1]), 1e-9)
            v_des = min(pr.speed_max, np.sqrt(2.0 * pr.accel * dist))
            step = min(dist, pr.lookahead, v_des / pr.kp)
            target[i, :2] = p + heading * step
            twist[i, :2] = heading * max(0.0, v_des - pr.kp * step) + goal_vel[i, :2]
        target[i, 2], twist[i, 2] = goal[i, 2], goal_vel[i, 2]
    return PlanOutput(target, twist, force), side
