"""How many RPROP iterations a tracking line fit needs: the fit's distance from its optimum
after each iteration count, and what the count does to a match's localization.

**The fits.** A seeded match (``--field``, ``--seed``, ``--realism``) is played for
``--seconds`` after a second of warm-up; every frame a robot tracks with (its localizer not
lost, enough line points) gives the frame's points as the localizer fits them (corrected by
its mirror calibration, weighted by distance) and the filter's state at the capture time, the
fit's start. Each is fitted from that start by :func:`~omnisoccer.localization.line_matching
.match_lines` with each count of ``--iterations`` and with ``--reference`` iterations (the
optimum); per count the table gives the fit's distance from the optimum in position (mm) and
heading (deg), median, 90th and 99th percentile, and the CPU time per fit.

**The matches** (``--matches``: seeds, empty for none): each seed's match of ``--minutes``
minutes is played once per count of ``--compare`` with the robots' tuning of the realism
profile and ``line_iterations`` set to that count (a profile with ``base`` the named one and
a tuning with ``base`` its tuning, the way a team writes its own); per count, the
localization error's median over the seeds of each match's median and RMSE, the largest
error, and the real-time factor's median.

Prints one JSON object as its last line: ``fits`` (per count: ``pos_mm_p50``, ``pos_mm_p90``,
``pos_mm_p99``, ``deg_p50``, ``deg_p99``, ``us_per_fit``), ``frames``, ``matches`` (per count:
``localization_median_m``, ``localization_rmse_m``, ``localization_max_m``, ``rtf``, each over
the seeds), and the settings.

Usage: ``python scripts/line_fit_convergence.py [--iterations 5,10,15,20,30] [--matches 1,2,3,4]
[--compare 20,10]``.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from omnisoccer.core.realism import load_realism
from omnisoccer.localization.line_matching import match_lines
from omnisoccer.localization.line_noise import line_point_weights
from omnisoccer.localization.localizer import Localizer
from omnisoccer.match.runner import load_match


def tracked_frames(field: str, seed: int, seconds: float, realism: str) -> list[tuple]:
    """``(points (k, 2), weights (k,), start pose (3,), localizer)`` of every frame the
    match's robots tracked with during ``seconds`` (s) after a second of play."""
    m = load_match(field, "omni3", "omni3-onehead", seed=seed, half_minutes=10.0, realism=realism)
    m.start()
    m.run(1.0)
    frames: list[tuple] = []
    original = Localizer.on_detections

    def recording(loc: Localizer, det, now=None):
        pts = det.line_points_rcs
        p = loc.params
        if loc._started and not loc.lost and len(pts) >= max(p.min_line_points, 3):
            q = loc.calibration.correct(np.asarray(pts, float))
            start, _ = loc.ekf.state_at(float(det.t))
            frames.append((q, line_point_weights(q), start.copy(), loc))
        return original(loc, det, now)

    Localizer.on_detections = recording
    try:
        m.run(seconds)
    finally:
        Localizer.on_detections = original
    return frames


def fit_table(frames: list[tuple], counts: list[int], reference: int) -> dict:
    """Per iteration count: the fits' distance from the ``reference``-iteration optimum."""
    best = [
        match_lines(q, x0, loc.dmap, loc.params.lines, w, reference) for q, w, x0, loc in frames
    ]
    out = {}
    for n in counts:
        t0 = time.process_time()
        fits = [match_lines(q, x0, loc.dmap, loc.params.lines, w, n) for q, w, x0, loc in frames]
        cpu = time.process_time() - t0
        pos = (
            np.array(
                [np.hypot(*(f.pose[:2] - b.pose[:2])) for f, b in zip(fits, best, strict=True)]
            )
            * 1e3
        )
        dth = np.degrees(
            [
                abs(np.remainder(f.pose[2] - b.pose[2] + np.pi, 2 * np.pi) - np.pi)
                for f, b in zip(fits, best, strict=True)
            ]
        )
        out[str(n)] = {
            "pos_mm_p50": round(float(np.median(pos)), 2),
            "pos_mm_p90": round(float(np.percentile(pos, 90)), 2),
            "pos_mm_p99": round(float(np.percentile(pos, 99)), 2),
            "deg_p50": round(float(np.median(dth)), 3),
            "deg_p99": round(float(np.percentile(dth, 99)), 3),
            "us_per_fit": round(cpu / len(frames) * 1e6, 1),
        }
    return out


def profile_with_iterations(realism: str, n: int, folder: Path) -> str:
    """A realism profile file: ``realism`` with its robots' tuning fitting lines in ``n``
    RPROP iterations."""
    base_tuning = load_realism(realism).robot_tuning
    tuning = folder / f"tuning-iter{n}.toml"
    tuning.write_text(
        f'base = "{base_tuning}"\nname = "iter{n}"\n[localizer]\nline_iterations = {n}\n'
    )
    profile = folder / f"realism-iter{n}.toml"
    profile.write_text(f'base = "{realism}"\nname = "iter{n}"\nrobot_tuning = "{tuning}"\n')
    return str(profile)


def match_table(
    field: str, seeds: list[int], counts: list[int], minutes: float, realism: str
) -> dict:
    """Per iteration count: the matches' localization errors and real-time factor."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in counts:
            profile = profile_with_iterations(realism, n, Path(tmp))
            rows = []
            for seed in seeds:
                m = load_match(
                    field,
                    "omni3",
                    "omni3-onehead",
                    seed=seed,
                    half_minutes=minutes / 2,
                    realism=profile,
                )
                s = m.run()
                rows.append(s)
                print(
                    f"iterations {n:3d} seed {seed}: median {s['localization_median_m']:.4f} m, "
                    f"rmse {s['localization_rmse_m']:.4f} m, max {s['localization_max_m']:.3f} m, "
                    f"rtf {s['rtf']}",
                    flush=True,
                )
            out[str(n)] = {
                "localization_median_m": round(
                    float(np.median([r["localization_median_m"] for r in rows])), 4
                ),
                "localization_rmse_m": round(
                    float(np.median([r["localization_rmse_m"] for r in rows])), 4
                ),
                "localization_max_m": round(float(max(r["localization_max_m"] for r in rows)), 3),
                "rtf": round(float(np.median([r["rtf"] for r in rows])), 2),
                "per_seed_median_m": [r["localization_median_m"] for r in rows],
            }
    return out


def _ints(text: str) -> list[int]:
    return [int(v) for v in text.split(",") if v.strip()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--field", default="persia2003")
    ap.add_argument("--seed", type=int, default=1, help="the seed of the match the fits come from")
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated s of frames to fit")
    ap.add_argument("--realism", default="realistic")
    ap.add_argument("--iterations", default="5,10,15,20,30", help="iteration counts to fit with")
    ap.add_argument("--reference", type=int, default=60, help="iterations of the optimum")
    ap.add_argument("--matches", default="", help="seeds of the matches to compare (none: skip)")
    ap.add_argument("--compare", default="20,10", help="iteration counts of the matches")
    ap.add_argument("--minutes", type=float, default=2.0, help="length of each match")
    args = ap.parse_args()
    frames = tracked_frames(args.field, args.seed, args.seconds, args.realism)
    fits = fit_table(frames, _ints(args.iterations), args.reference)
    for n, row in fits.items():
        print(f"{n:>4} iterations: {row}", flush=True)
    seeds = _ints(args.matches)
    matches = (
        match_table(args.field, seeds, _ints(args.compare), args.minutes, args.realism)
        if seeds
        else {}
    )
    print(
        json.dumps(
            {
                "field": args.field,
                "realism": args.realism,
                "seed": args.seed,
                "frames": len(frames),
                "reference_iterations": args.reference,
                "fits": fits,
                "matches": matches,
                "match_seeds": seeds,
                "match_minutes": args.minutes,
                "load_average": [round(v, 2) for v in os.getloadavg()],
            }
        )
    )


if __name__ == "__main__":
    main()
