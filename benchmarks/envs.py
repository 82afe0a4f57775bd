"""Steps per second of the reinforcement-learning environments, one process, random actions.

A step is one 30 Hz decision of the learner (6-7 control ticks of the whole stack: physics,
referee, cameras, every robot's agent, the ground stations). Per environment: ``Shoot-v0``
(1 v 1) on the robot's belief and on truth, ``Match-v0`` (4 v 4, one learner) and the
PettingZoo ``omnisoccer_v0`` (4 agents), all in the default realistic world with the fast
camera model, plus ``Shoot-v0`` in the ideal world and with the cheaper fidelity option
``stack="truth"`` (perception from the simulator; ``shoot_stack_truth``, not a default). Resets
(a new match per episode) are counted in the rate and timed apart. Each environment first
takes ``WARMUP_STEPS`` random steps, untimed: the first environment's are where the process
loads its compiled kernels from their cache (``warmup_s``: those steps' wall time).

Prints one JSON object as its last line: ``<env>_steps_per_s`` (wall), ``<env>_steps_per_s_cpu``
(this process's CPU time: on a shared machine, what one core of it gives),
``<env>_step_ms_median`` / ``_p99``, ``shoot_reset_ms_median``, and ``load_average`` (1 min)
at the start and the end.

Lock step against another revision (``--old REV``, exported with ``git archive``, or
``--old-tree DIR``): a worker process per tree builds the environment ``--env`` (a name of the
table above, default ``shoot``), takes 200 random steps, then, round after round, a block of
``--block`` steps (the order alternating), the same seeded actions in both. The last line is
then one JSON object: ``ratio`` (median over rounds of new / old; above 1: the new tree is
faster) of ``steps_per_s`` and ``steps_per_s_cpu``, ``ratio_p10`` / ``ratio_p90``, each tree's
median figures ``old`` / ``new``, ``rounds``, ``load_average``. A single run of a few hundred
steps varies by a quarter between two runs of the same tree on a busy machine; compare
revisions this way.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from _revision import add_arguments, alternate, export, ratios

#: Random steps each environment takes, untimed, before it is measured.
WARMUP_STEPS = 100


def _measure(env, steps: int, seed: int, parallel: bool = False) -> dict:
    """Random actions for ``steps`` steps (resets included): rate and step times."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    times, resets = [], []
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        if parallel:
            actions = {a: env.action_space(a).sample() for a in env.agents}
        else:
            actions = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        t0 = time.perf_counter()
        out = env.step(actions)
        times.append(time.perf_counter() - t0)
        done = (not env.agents) if parallel else (out[2] or out[3])
        if done:
            t1 = time.perf_counter()
            env.reset()
            resets.append(time.perf_counter() - t1)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    t = np.array(times) * 1e3
    return {
        "steps_per_s": round(steps / wall, 1),
        "steps_per_s_cpu": round(steps / cpu, 1),
        "step_ms_median": round(float(np.median(t)), 3),
        "step_ms_p99": round(float(np.percentile(t, 99)), 3),
        "reset_ms_median": round(float(np.median(resets)) * 1e3, 1) if resets else None,
    }


def cases() -> dict[str, tuple[Callable[[], object], bool]]:
    """Every measured environment by name: (what makes it, whether it is PettingZoo's)."""
    from omnisoccer.envs import KeepEnv, MatchEnv, ShootEnv, omnisoccer_v0

    return {
        "shoot": (lambda: ShootEnv(), False),
        "shoot_truth": (lambda: ShootEnv(obs="truth"), False),
        "shoot_ideal": (lambda: ShootEnv(realism="ideal"), False),
        "shoot_stack_truth": (lambda: ShootEnv(stack="truth"), False),
        "keep": (lambda: KeepEnv(), False),
        "match": (lambda: MatchEnv(), False),
        "pettingzoo_home": (lambda: omnisoccer_v0.parallel_env(), True),
    }


def worker(name: str) -> None:
    """Environment ``name`` after 200 random steps; then for each line read a block of that
    many (random actions of one seeded stream, resets included); print its wall and CPU s."""
    make, parallel = cases()[name]
    env = make()
    _measure(env, 200, 0, parallel)
    seed = 1
    for line in sys.stdin:
        n = int(line)
        wall0, cpu0 = time.perf_counter(), time.process_time()
        _measure(env, n, seed, parallel)
        print(
            json.dumps(
                {"steps": n, "wall": time.perf_counter() - wall0, "cpu": time.process_time() - cpu0}
            ),
            flush=True,
        )
        seed += 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="300 steps per environment, not 3000")
    add_arguments(ap)
    ap.add_argument("--env", default="shoot", help="the lock step's environment (see above)")
    ap.add_argument("--block", type=int, default=1000, help="steps per round and tree")
    args = ap.parse_args()
    if args.worker:
        worker(args.env)
        return
    if args.old or args.old_tree:
        if args.env not in cases():
            sys.exit(f"envs benchmark: --env {args.env!r}: choose from {sorted(cases())}")
        rounds = min(args.rounds, 4) if args.quick else args.rounds
        with tempfile.TemporaryDirectory() as tmp:
            old = args.old_tree or export(args.old, Path(tmp), "envs benchmark")
            script = [str(Path(__file__).resolve()), "--worker", "--env", args.env]
            got = alternate(
                old.resolve(),
                Path(__file__).resolve().parent.parent,
                script,
                rounds,
                str(args.block),
                "envs benchmark",
            )

        def figures(b: dict) -> dict[str, float]:
            return {"steps_per_s": b["steps"] / b["wall"], "steps_per_s_cpu": b["steps"] / b["cpu"]}

        out = {"old_revision": args.old or str(args.old_tree), "env": args.env}
        out |= {"block_steps": args.block, "rounds": rounds, **ratios(got, figures)}
        print(json.dumps(out | {"load_average": [round(x, 2) for x in os.getloadavg()]}))
        return
    steps = 300 if args.quick else 3000
    out: dict = {"steps": steps, "load_average_start": round(os.getloadavg()[0], 2)}
    for name, (make, parallel) in cases().items():
        env = make()
        # Untimed first steps (as the lock step's worker takes): the process's first calls
        # load the compiled kernels from their cache, once per process, not per step.
        t0 = time.perf_counter()
        _measure(env, WARMUP_STEPS, 1, parallel)
        if "warmup_s" not in out:
            out["warmup_s"] = round(time.perf_counter() - t0, 2)
        r = _measure(env, steps if name != "keep" else steps // 3, 0, parallel)
        for k, v in r.items():
            if k != "reset_ms_median" or name == "shoot":
                out[f"{name}_{k}"] = v
    out["load_average_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
