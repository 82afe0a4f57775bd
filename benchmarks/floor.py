"""How fast a match could run with no Python left: the time a seeded match spends inside its
compiled kernels and MuJoCo, per simulated second, and the real-time factor that time alone
allows.

The match is ``benchmarks/match.py``'s (both teams' full stacks, ``omni3`` v ``omni3-onehead``,
the realism profile ``omnisoccer match`` plays by default): 4 v 4 on persia2003 and 5 v 5 on
msl2024. After a second of warm-up it plays ``--seconds`` simulated seconds unprofiled (the
``rtf`` of this run), then as many under :mod:`cProfile`, whose own time of each numba
dispatcher (the kernel, its arguments' unboxing and its results' boxing) and of each MuJoCo
function is the compiled time. The rest of the profiled run is Python, inflated by the
profiler, so only the compiled keys are the floor's figures.

Prints one JSON object as its last line: per field ``rtf``, ``compiled_s`` and ``mujoco_s``
(s per simulated second), ``floor_rtf`` (``1 / (compiled_s + mujoco_s)``: the real-time factor
if the Python between the kernels took no time at all), ``compiled_share_of_run`` (their sum
over the unprofiled run's seconds per simulated second) and ``kernels`` (the six largest, s
per simulated second); the 5 v 5 keys end in ``_5v5``; ``load_average`` (1, 5, 15 min) when the
run ended.
"""

from __future__ import annotations

import argparse
import cProfile
import importlib
import json
import os
import pstats
import time

import numba

from omnisoccer.match.runner import load_match


def _dispatcher(filename: str, name: str) -> bool:
    """Whether ``name`` of the omnisoccer module in ``filename`` is a numba dispatcher."""
    if "/omnisoccer/" not in filename or not filename.endswith(".py"):
        return False
    module = "omnisoccer." + filename.rsplit("/omnisoccer/", 1)[1][:-3].replace("/", ".")
    try:
        obj = getattr(importlib.import_module(module), name, None)
    except ImportError:
        return False
    return isinstance(obj, numba.core.dispatcher.Dispatcher)


def measure(field: str, seconds: float, seed: int, realism: str) -> dict:
    """One field's figures (module docs)."""
    m = load_match(field, "omni3", "omni3-onehead", seed=seed, half_minutes=10.0, realism=realism)
    m.start()
    m.run(1.0)  # warm up (numba caches, first frames)
    t0 = time.perf_counter()
    m.run(seconds)
    wall = time.perf_counter() - t0
    prof = cProfile.Profile()
    prof.enable()
    m.run(seconds)
    prof.disable()
    compiled = mujoco = 0.0
    kernels: dict[str, float] = {}
    for (filename, _line, name), row in pstats.Stats(prof).stats.items():
        own = row[2]
        if filename == "~":  # a built-in: MuJoCo's functions are mujoco._functions.*
            mujoco += own if "mujoco" in name else 0.0
        elif _dispatcher(filename, name):
            compiled += own
            kernels[name] = kernels.get(name, 0.0) + own
    top = sorted(kernels.items(), key=lambda kv: -kv[1])[:6]
    return {
        "rtf": round(seconds / wall, 2),
        "compiled_s": round(compiled / seconds, 4),
        "mujoco_s": round(mujoco / seconds, 4),
        "floor_rtf": round(seconds / (compiled + mujoco), 2),
        "compiled_share_of_run": round((compiled + mujoco) / wall, 3),
        "kernels": {k: round(v / seconds, 4) for k, v in top},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated s per measurement")
    ap.add_argument("--quick", action="store_true", help="5 simulated s per measurement")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--realism", default="realistic")
    args = ap.parse_args()
    seconds = 5.0 if args.quick else args.seconds
    out = measure("persia2003", seconds, args.seed, args.realism)
    five = measure("msl2024", seconds, args.seed, args.realism)
    out |= {f"{k}_5v5": v for k, v in five.items()}
    out |= {"realism": args.realism, "load_average": [round(x, 2) for x in os.getloadavg()]}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
