"""Physics real-time factor with every robot driven by its controllers, and bare mj_step.

For 4 v 4 on persia2003 and 5 v 5 on msl2024: every robot drives to random waypoints under its
PID + scaling controller (ground truth in the loop), the full wheel-traction model every physics
step. The bare rate steps the same MuJoCo model with no Python around it.

Prints one JSON object as its last line:
    rtf_4v4, rtf_5v5               simulated seconds per wall second, full stack
    bare_rtf_4v4, bare_rtf_5v5     the same model under mj_step(model, data, n) alone
    step_us_median_4v4, step_us_p99_4v4   wall time per control tick (3 physics steps)
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from omnisoccer.sim import Simulator
from omnisoccer.sim.scenarios import TeamDriver


def _waypoints(sim: Simulator, rng: np.random.Generator) -> np.ndarray:
    hx, hy = sim.field.half_length - 1.0, sim.field.half_width - 1.0
    return np.column_stack(
        [
            rng.uniform(-hx, hx, sim.n_robots),
            rng.uniform(-hy, hy, sim.n_robots),
            rng.uniform(-np.pi, np.pi, sim.n_robots),
        ]
    )


def measure(field: str, teams, seconds: float, seed: int = 0) -> dict:
    sim = Simulator.from_presets(field=field, teams=teams, seed=seed)
    rng = np.random.default_rng(seed)
    driver = TeamDriver(sim)
    targets = _waypoints(sim, rng)
    driver.step(targets)  # compile / warm up
    n_ticks = round(seconds / sim.control_dt)
    per_tick = np.empty(n_ticks)
    start_t = sim.t
    wall0 = time.perf_counter()
    for k in range(n_ticks):
        if k % 400 == 0:  # new waypoints every 2 s
            targets = _waypoints(sim, rng)
        t0 = time.perf_counter()
        driver.step(targets)
        per_tick[k] = time.perf_counter() - t0
    wall = time.perf_counter() - wall0
    rtf = (sim.t - start_t) / wall

    n_steps = n_ticks * sim.steps_per_control
    t0 = time.perf_counter()
    mujoco.mj_step(sim.model, sim.data, n_steps)
    bare_rtf = n_steps * sim.dt / (time.perf_counter() - t0)
    return {
        "rtf": rtf,
        "bare_rtf": bare_rtf,
        "step_us_median": float(np.median(per_tick) * 1e6),
        "step_us_p99": float(np.percentile(per_tick, 99) * 1e6),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="5 simulated seconds instead of 60")
    args = ap.parse_args()
    seconds = 5.0 if args.quick else 60.0
    a = measure("persia2003", (("omni3", 4), ("omni3-onehead", 4)), seconds)
    b = measure("msl2024", (("omni3", 5), ("omni3", 5)), seconds)
    out = {
        "simulated_s": seconds,
        "physics_hz": 600,
        "rtf_4v4": round(a["rtf"], 1),
        "bare_rtf_4v4": round(a["bare_rtf"], 1),
        "rtf_5v5": round(b["rtf"], 1),
        "bare_rtf_5v5": round(b["bare_rtf"], 1),
        "ratio_4v4": round(a["rtf"] / a["bare_rtf"], 3),
        "step_us_median_4v4": round(a["step_us_median"], 1),
        "step_us_p99_4v4": round(a["step_us_p99"], 1),
        "step_us_median_5v5": round(b["step_us_median"], 1),
        "step_us_p99_5v5": round(b["step_us_p99"], 1),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
