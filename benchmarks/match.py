"""Real-time factor of a whole match in one process, and where the time goes: 4 v 4 on
persia2003 and 5 v 5 on msl2024.

Both teams' full stacks (fast detection model, localization, ground-station fusion, AI Core,
Role Engine, behaviours, potential fields, PID + scaling), ``omni3`` v ``omni3-onehead``, in the
realism profile ``omnisoccer match`` plays by default (``realistic``; ``--realism``).

Prints one JSON object as its last line. For 4 v 4 persia2003: ``rtf`` (simulated s per wall
s), ``share`` (stage -> fraction of the loop's time: physics, sensing, localization,
world_model, ai, control, other; ``Match.step``), ``tick_ms_median`` / ``tick_ms_p99`` (one 5 ms
control tick) and ``physics_only_rtf`` (the same simulator stepped with no robot software,
measured in this run), ``rtf_over_physics`` (``rtf / physics_only_rtf``). The same keys with
``_5v5`` for 5 v 5 msl2024 (``rtf_5v5``, ``share_5v5``, ...). ``rtf_cpu`` and
``physics_only_rtf_cpu`` (and their ``_5v5``) divide by this process's CPU time instead of wall
time: on a machine shared with other work they say what one core of it would give.
``load_average`` (1, 5, 15 min) is the machine's when the run ended, ``realism`` the profile.

Lock step against another revision (``--old REV``, exported with ``git archive``, or
``--old-tree DIR``, a checkout whose numba cache is warm): two worker processes, one per tree,
each plays the same seeded match (``--field``, default persia2003) and, round after round, a
block of ``--block`` simulated seconds (the order alternating), so both see the same load at
almost the same time; both trees play the same game when their matches are the same to the
bit. The last line is then one JSON object: ``ratio`` (median over rounds of new / old) of
``rtf`` and ``rtf_cpu`` and, per stage, of its seconds per simulated second (``Match.timing``;
below 1: the new tree spends less), ``ratio_p10`` / ``ratio_p90``, each tree's median ``old`` /
``new`` figures, ``rounds``, ``load_average``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _revision import add_arguments, alternate, export, ratios
from omnisoccer.match.runner import load_match


def measure(field: str, seconds: float, seed: int, realism: str) -> dict:
    """Play 1 s (loading the kernels, first frames), then time ``seconds`` of control ticks
    (s, simulated) and the same number of physics steps alone on the same simulator."""
    m = load_match(field, "omni3", "omni3-onehead", seed=seed, half_minutes=10.0, realism=realism)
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
    return {
        "robots": m.sim.n_robots,
        "rtf": round(seconds / wall, 2),
        "rtf_cpu": round(seconds / cpu, 2),
        "physics_only_rtf": round(physics_rtf, 1),
        "physics_only_rtf_cpu": round(physics_rtf_cpu, 1),
        "rtf_over_physics": round(seconds / wall / physics_rtf, 3),
        "tick_ms_median": round(float(np.median(ticks)) * 1e3, 3),
        "tick_ms_p99": round(float(np.percentile(ticks, 99)) * 1e3, 3),
        "share": {k: round(v / spent, 3) for k, v in m.timing.items()},
        "score": list(m.referee.stats.goals),
    }


HERE = Path(__file__).resolve().parent


def worker(field: str, seed: int, realism: str) -> None:
    """Play the match (its first second as warm-up), then for each line read a block of that
    many simulated seconds; print the block's wall and CPU seconds and ``Match.timing``."""
    m = load_match(field, "omni3", "omni3-onehead", seed=seed, half_minutes=10.0, realism=realism)
    m.start()
    m.run(1.0)
    for line in sys.stdin:
        n = round(float(line) / m.sim.control_dt)
        for k in m.timing:
            m.timing[k] = 0.0
        wall0, cpu0 = time.perf_counter(), time.process_time()
        for _ in range(n):
            m.step()
        out = {"wall": time.perf_counter() - wall0, "cpu": time.process_time() - cpu0}
        print(json.dumps({**out, "timing": dict(m.timing)}), flush=True)


def lock_step(old: Path, new: Path, args: argparse.Namespace) -> dict:
    """Rounds of one block per tree, the order alternating; the ratios new / old."""
    worker = [str(Path(__file__).resolve()), "--worker", "--field", args.field]
    worker += ["--seed", str(args.seed), "--realism", args.realism]
    got = alternate(old, new, worker, args.rounds, str(args.block), "match benchmark")

    def figures(block: dict) -> dict[str, float]:
        out = {"rtf": args.block / block["wall"], "rtf_cpu": args.block / block["cpu"]}
        return out | {k: v / args.block for k, v in block["timing"].items()}

    return {
        "field": args.field,
        "realism": args.realism,
        "block_s": args.block,
        "rounds": args.rounds,
        **ratios(got, figures),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 simulated seconds instead of 120")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--realism", default="realistic", help="realism profile (name or TOML)")
    add_arguments(ap)
    ap.add_argument("--field", default="persia2003", help="the lock step's field preset")
    ap.add_argument("--block", type=float, default=5.0, help="simulated s per round and tree")
    args = ap.parse_args()
    if args.worker:
        worker(args.field, args.seed, args.realism)
        return
    if args.old or args.old_tree:
        if args.quick:
            args.rounds = min(args.rounds, 4)
        with tempfile.TemporaryDirectory() as tmp:
            old = args.old_tree if args.old_tree else export(args.old, Path(tmp), "match benchmark")
            result = lock_step(old.resolve(), HERE.parent, args)
        print(json.dumps({"old_revision": args.old or str(args.old_tree), **result}))
        return
    seconds = 20.0 if args.quick else 120.0
    four = measure("persia2003", seconds, args.seed, args.realism)
    five = measure("msl2024", seconds, args.seed, args.realism)
    out = {"simulated_s": seconds, "realism": args.realism, **four}
    out.update({f"{k}_5v5": v for k, v in five.items()})
    out["load_average"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
