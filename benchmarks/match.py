"""Real-time factor of a whole 4 v 4 match in one process, and where the time goes.

Both teams' full stacks (fast detection model, localization, ground-station fusion, AI Core,
Role Engine, behaviours, potential fields, PID + scaling) on the default preset.

Prints one JSON object as its last line: ``rtf`` (simulated s per wall s), ``share`` (layer ->
fraction of the loop's time), ``tick_ms_median`` / ``tick_ms_p99`` (one 5 ms control tick) and
``physics_only_rtf`` (the same simulator stepped with no robot software, measured in this run).
``rtf_cpu`` and ``physics_only_rtf_cpu`` divide by this process's CPU time instead of wall time:
on a machine shared with other work they say what one core of it would give.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from omnisoccer.match.runner import load_match


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 simulated seconds instead of 120")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    seconds = 20.0 if args.quick else 120.0
    m = load_match("persia2003", "omni3", "omni3-onehead", seed=args.seed, half_minutes=10.0)
    m.start()
    m.run(1.0)  # warm up (numba caches, first frames)
    for k in m.timing:
        m.timing[k] = 0.0
    n = round(seconds / m.sim.control_dt)
    ticks = np.empty(n)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for i in range(n):
        t0 = time.perf_counter()
        m.step()
        ticks[i] = time.perf_counter() - t0
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    spent = sum(m.timing.values())
    t0, c0 = time.perf_counter(), time.process_time()
    m.sim.step_physics(n * m.sim.steps_per_control)
    physics_rtf = seconds / (time.perf_counter() - t0)
    physics_rtf_cpu = seconds / (time.process_time() - c0)
    print(
        json.dumps(
            {
                "simulated_s": seconds,
                "rtf": round(seconds / wall, 2),
                "rtf_cpu": round(seconds / cpu, 2),
                "physics_only_rtf": round(physics_rtf, 1),
                "physics_only_rtf_cpu": round(physics_rtf_cpu, 1),
                "tick_ms_median": round(float(np.median(ticks)) * 1e3, 3),
                "tick_ms_p99": round(float(np.percentile(ticks, 99)) * 1e3, 3),
                "share": {k: round(v / spent, 3) for k, v in m.timing.items()},
                "score": list(m.referee.stats.goals),
            }
        )
    )


if __name__ == "__main__":
    main()
