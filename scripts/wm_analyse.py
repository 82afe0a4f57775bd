"""What a recorded match's ball sightings' errors are made of (``scripts/wm_record.py``).

For every admissible ball sighting the station received (the one it would fuse per frame):
the true ball and the robot's true pose at the capture time, from the recorded ticks. The
sighting error splits exactly into a *vision* part (the sighting re-placed with the true pose,
against the true ball) and a *pose* part (the rest: the robot's pose error carried along).
Printed: both parts by distance and by robot speed (median norm, mean radial bias), the pose
part's autocorrelation over frames and its correlation between robots at the same time, and
the reported pose sigma against the real pose error.

Usage: ``.venv/bin/python scripts/wm_analyse.py /tmp/wm200.wmrec [...]``
"""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path

import numpy as np
from wm_recording import load  # scripts/ is on sys.path when run as a script

from omnisoccer.net.messages import COL_CONFIDENCE, COL_DISTANCE, COL_SIGMA


def sightings(data: dict) -> dict[str, np.ndarray]:
    """One row per fused ball sighting: robot, t, d, speed, turn rate, vision and pose error
    (2-D, m, FCS), radial unit vector, reported pose sigma (m), true pose error (m)."""
    tt = data["tick_t"]
    rows = []
    for c in data["cycles"]:
        for o in c["obs"]:
            balls = [
                b for b in o.balls.tolist() if b[COL_DISTANCE] <= 9.0 and b[COL_CONFIDENCE] >= 0.3
            ]
            if not balls:
                continue
            bx, by = min(balls, key=lambda b: b[COL_SIGMA])[:2]
            k = int(np.argmin(np.abs(tt - o.t)))
            true_pose = data["tick_poses"][k, o.robot]
            tw = data["tick_twists"][k, o.robot]
            ball = data["tick_ball"][k]
            ex, ey, eth = o.pose_fcs
            # the sighting in the robot frame by its estimated pose, re-placed with the true one
            dx, dy = bx - ex, by - ey
            c1, s1 = math.cos(eth), math.sin(eth)
            rx, ry = c1 * dx + s1 * dy, -s1 * dx + c1 * dy
            tx, ty, tth = true_pose
            c2, s2 = math.cos(tth), math.sin(tth)
            zt = (tx + c2 * rx - s2 * ry, ty + s2 * rx + c2 * ry)
            vis = (zt[0] - ball[0], zt[1] - ball[1])
            pose = (bx - zt[0], by - zt[1])
            d = math.hypot(ball[0] - tx, ball[1] - ty)
            ur = ((ball[0] - tx) / max(d, 1e-6), (ball[1] - ty) / max(d, 1e-6))
            rep = math.sqrt(0.5 * (o.pose_cov[0, 0] + o.pose_cov[1, 1]))
            perr = math.hypot(ex - tx, ey - ty)
            rows.append(
                (
                    o.robot,
                    o.t,
                    d,
                    math.hypot(tw[0], tw[1]),
                    abs(tw[2]),
                    *vis,
                    *pose,
                    *ur,
                    rep,
                    perr,
                    math.sqrt(o.pose_cov[2, 2]),
                    abs(math.remainder(eth - tth, 2 * math.pi)),
                )
            )
    a = np.array(rows)
    names = [
        "robot",
        "t",
        "d",
        "speed",
        "turn",
        "vx",
        "vy",
        "px",
        "py",
        "ux",
        "uy",
        "rep",
        "perr",
        "rep_th",
        "eth",
    ]
    return {n: a[:, i] for i, n in enumerate(names)}


OUTLIER_M = 0.02  # pose parts beyond this (m) are clipped in the correlations


def _bins(x: np.ndarray, edges: list[float]) -> list[tuple[str, np.ndarray]]:
    return [(f"{lo:g}-{hi:g}", (x >= lo) & (x < hi)) for lo, hi in itertools.pairwise(edges)]


def report(s: dict[str, np.ndarray]) -> None:
    vis = np.hypot(s["vx"], s["vy"])
    pose = np.hypot(s["px"], s["py"])
    tot = np.hypot(s["vx"] + s["px"], s["vy"] + s["py"])
    # radial biases without the rare gross errors (median-like, but signed)
    vrad = np.clip(s["vx"] * s["ux"] + s["vy"] * s["uy"], -OUTLIER_M, OUTLIER_M)
    prad = np.clip(s["px"] * s["ux"] + s["py"] * s["uy"], -OUTLIER_M, OUTLIER_M)
    print(
        f"sightings {len(vis)}; median cm: total {100 * np.median(tot):.3f} "
        f"vision {100 * np.median(vis):.3f} pose {100 * np.median(pose):.3f}"
    )
    print("by distance (m): n, median total / vision / pose (cm), mean radial bias vis / pose (cm)")
    for name, m in _bins(s["d"], [0, 0.5, 1, 2, 3, 5, 9]):
        if m.sum() < 10:
            continue
        med = [100 * np.median(e[m]) for e in (tot, vis, pose)]
        bias = [100 * e[m].mean() for e in (vrad, prad)]
        print(
            f"  {name:>6} {m.sum():6d}"
            + "".join(f" {v:6.3f}" for v in med)
            + "  "
            + "".join(f" {v:+6.3f}" for v in bias)
        )
    print(
        "by robot speed (m/s): n, median pose part (cm), median true pose error (cm), "
        "median reported pose sigma (cm)"
    )
    for name, m in _bins(s["speed"], [0, 0.1, 0.5, 1, 1.5, 2.5, 9]):
        if m.sum() < 10:
            continue
        med = [100 * np.median(e[m]) for e in (pose, s["perr"], s["rep"])]
        print(f"  {name:>7} {m.sum():6d}" + "".join(f" {v:6.3f}" for v in med))
    th_true, th_rep = np.degrees(np.median(s["eth"])), np.degrees(np.median(s["rep_th"]))
    print(f"heading: true error median {th_true:.4f} deg, reported sigma median {th_rep:.4f} deg")
    # autocorrelation of each robot's pose part over k of its frames (30 Hz)
    for k in (1, 2, 3, 5, 10, 30):
        num = den = 0.0
        for r in np.unique(s["robot"]):
            m = s["robot"] == r
            t, px, py = s["t"][m], s["px"][m], s["py"][m]
            # robust: a handful of pose errors of decimetres (collisions) would decide the sums
            px, py = np.clip(px, -OUTLIER_M, OUTLIER_M), np.clip(py, -OUTLIER_M, OUTLIER_M)
            ok = np.abs(t[k:] - t[:-k] - k / 30) < 0.01
            num += float(np.sum(px[k:][ok] * px[:-k][ok] + py[k:][ok] * py[:-k][ok]))
            den += float(np.sum(px[:-k][ok] ** 2 + py[:-k][ok] ** 2))
        print(f"pose part autocorrelation after {k:2d} frames: {num / max(den, 1e-12):.2f}")
    # correlation between two robots' pose parts at the same capture time
    by_t: dict[float, list[int]] = {}
    for i, t in enumerate(s["t"]):
        by_t.setdefault(round(float(t), 4), []).append(i)
    num = den_a = den_b = 0.0
    for idx in by_t.values():
        for a in range(len(idx)):
            for b in range(a + 1, len(idx)):
                i, j = idx[a], idx[b]
                if max(pose[i], pose[j]) > OUTLIER_M:
                    continue
                num += s["px"][i] * s["px"][j] + s["py"][i] * s["py"][j]
                den_a += s["px"][i] ** 2 + s["py"][i] ** 2
                den_b += s["px"][j] ** 2 + s["py"][j] ** 2
    print(f"pose parts of two robots, same frame: correlation {num / math.sqrt(den_a * den_b):.2f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("paths", nargs="+", type=Path)
    for p in ap.parse_args().paths:
        data = load(p)
        print(f"== seed {data['seed']}")
        report(sightings(data))


if __name__ == "__main__":
    main()
