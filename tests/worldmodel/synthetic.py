"""A synthetic multi-robot scene for world-model tests: truth plus noisy Observations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from omnisoccer.net.messages import Observation, ball_rows, obstacle_rows
from omnisoccer.worldmodel.kalman import cambada_sigma

HX, HY = 6.0, 4.0
DT = 1.0 / 30.0


@dataclass
class Scene:
    """Truth over time: (T,) times, (T, 2) ball, (T, n, 3) teammates, (T, m, 2) opponents."""

    t: np.ndarray
    ball: np.ndarray
    mates: np.ndarray
    opps: np.ndarray


def _bounce(p: np.ndarray, v: np.ndarray, hx: float, hy: float) -> None:
    for k, h in ((0, hx), (1, hy)):
        out = np.abs(p[..., k]) > h
        p[..., k] = np.where(out, np.sign(p[..., k]) * (2 * h - np.abs(p[..., k])), p[..., k])
        v[..., k] = np.where(out, -v[..., k], v[..., k])


def _separate(mp: np.ndarray, op: np.ndarray, gap: float = 0.6) -> None:
    """Push robots apart in place so that no two centres are closer than ``gap`` (m)."""
    allp = np.concatenate([mp[:, :2], op])
    for _ in range(3):
        d = allp[:, None] - allp[None]
        n = np.linalg.norm(d, axis=-1)
        np.fill_diagonal(n, 1e9)
        push = np.where(n < gap, (gap - n) / 2 / np.maximum(n, 1e-6), 0.0)
        allp += np.einsum("ij,ijk->ik", push, d)
    mp[:, :2], op[:] = allp[: len(mp)], allp[len(mp) :]


def make_scene(
    rng: np.random.Generator, seconds: float = 20.0, n_mates: int = 4, n_opps: int = 4
) -> Scene:
    """Ball rolling and bouncing at 1-3 m/s with occasional kicks; robots wandering at 1 m/s."""
    n = int(seconds / DT)
    t = np.arange(n) * DT
    ball = np.zeros((n, 2))
    b, bv = np.array([0.0, 0.0]), rng.normal(0, 1.5, 2)
    mates = np.zeros((n, n_mates, 3))
    opps = np.zeros((n, n_opps, 2))
    mp = np.column_stack(
        [
            rng.uniform(-4, 4, n_mates),
            rng.uniform(-3, 3, n_mates),
            rng.uniform(-np.pi, np.pi, n_mates),
        ]
    )
    op = np.column_stack([rng.uniform(-4, 4, n_opps), rng.uniform(-3, 3, n_opps)])
    _separate(mp, op)
    mv, ov = rng.normal(0, 0.7, (n_mates, 2)), rng.normal(0, 0.7, (n_opps, 2))
    for i in range(n):
        if rng.random() < 0.01:  # a kick
            bv = rng.normal(0, 3.0, 2)
        bv *= 0.995
        b = b + bv * DT
        _bounce(b, bv, HX - 0.5, HY - 0.5)
        mv += rng.normal(0, 0.1, mv.shape)
        ov += rng.normal(0, 0.1, ov.shape)
        mv = np.clip(mv, -1.2, 1.2)
        ov = np.clip(ov, -1.2, 1.2)
        mp[:, :2] += mv * DT
        mp[:, 2] += 0.3 * DT
        op += ov * DT
        _bounce(mp[:, :2], mv, HX - 1.5, HY - 1.0)
        _bounce(op, ov, HX - 1.5, HY - 1.0)
        _separate(mp, op)
        ball[i], mates[i], opps[i] = b, mp, op
    return Scene(t, ball, mates, opps)


def observe(
    scene: Scene,
    i: int,
    rng: np.random.Generator,
    team: int = 0,
    pose_sigma: float = 0.03,
    heading_sigma: float = 0.01,
    p_ball: float = 0.9,
    p_obstacle: float = 0.9,
    first_id: int = 0,
) -> list[Observation]:
    """Every teammate's observation of frame ``i``: noisy own pose, noisy ball and obstacles."""
    out = []
    t = float(scene.t[i])
    for r, pose in enumerate(scene.mates[i]):
        est = pose + rng.normal(0, [pose_sigma, pose_sigma, heading_sigma])
        cov = np.diag([pose_sigma**2, pose_sigma**2, heading_sigma**2])

        def seen(p: np.ndarray, factor: float, est=est, pose=pose, cov=cov):
            # Measured in RCS from the true pose, placed in FCS with the estimated pose.
            rel = p - pose[:2]
            d = float(np.hypot(*rel))
            s = factor * float(cambada_sigma(d))
            bearing = np.arctan2(rel[1], rel[0]) - pose[2] + rng.normal(0, s / max(d, 0.3))
            dist = d + rng.normal(0, s)
            ang = bearing + est[2]
            pos = est[:2] + dist * np.array([np.cos(ang), np.sin(ang)])
            sig = float(np.sqrt(s**2 + pose_sigma**2 + d**2 * heading_sigma**2))
            # the camera's sigmas along and across the line of sight, and its bearing (FCS)
            cam = {
                "bearing": float(np.remainder(ang + np.pi, 2 * np.pi) - np.pi),
                "sigma_radial": s,
                "sigma_tangential": s * d / max(d, 0.3),
            }
            return pos, d, sig, cam

        balls = ()
        if rng.random() < p_ball:
            pos, d, sig, cam = seen(scene.ball[i], 1.0)
            if d <= 6.0:
                balls = ball_rows(pos, d, sig, 0.9, **cam)
        obst = []
        others = [m[:2] for k, m in enumerate(scene.mates[i]) if k != r]
        for p in [*others, *scene.opps[i]]:
            if rng.random() < p_obstacle:
                pos, d, sig, cam = seen(p, 1.5)
                if d <= 5.0:
                    obst.append(obstacle_rows(pos, d, sig, 0.25, 0.9, -1, **cam))
        out.append(
            Observation(
                robot=first_id + r,
                team=team,
                t=t,
                pose_fcs=est,
                pose_cov=cov,
                pose_confidence=0.9,
                velocity_fcs=np.zeros(3),
                balls=balls,
                obstacles=np.concatenate(obst) if obst else (),
            )
        )
    return out
