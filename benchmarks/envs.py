"""Steps per second of the reinforcement-learning environments, one process, random actions.

A step is one 30 Hz decision of the learner (6-7 control ticks of the whole stack: physics,
referee, cameras, every robot's agent, the ground stations). Per environment: ``Shoot-v0``
(1 v 1) on the robot's belief and on truth, ``Match-v0`` (4 v 4, one learner) and the
PettingZoo ``omnisoccer_v0`` (4 agents), all in the default realistic world with the fast
camera model, plus ``Shoot-v0`` in the ideal world and with the cheaper fidelity option
``stack="truth"`` (perception from the simulator; ``shoot_stack_truth``, not a default). Resets
(a new match per episode) are counted in the rate and timed apart.

Prints one JSON object as its last line: ``<env>_steps_per_s`` (wall), ``<env>_steps_per_s_cpu``
(this process's CPU time: on a shared machine, what one core of it gives),
``<env>_step_ms_median`` / ``_p99``, ``shoot_reset_ms_median``, and ``load_average`` (1 min)
at the start and the end.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="300 steps per environment, not 3000")
    args = ap.parse_args()
    steps = 300 if args.quick else 3000
    from omnisoccer.envs import KeepEnv, MatchEnv, ShootEnv, omnisoccer_v0

    out: dict = {"steps": steps, "load_average_start": round(os.getloadavg()[0], 2)}
    cases = {
        "shoot": (ShootEnv(), False),
        "shoot_truth": (ShootEnv(obs="truth"), False),
        "shoot_ideal": (ShootEnv(realism="ideal"), False),
        "shoot_stack_truth": (ShootEnv(stack="truth"), False),
        "keep": (KeepEnv(), False),
        "match": (MatchEnv(), False),
        "pettingzoo_home": (omnisoccer_v0.parallel_env(), True),
    }
    for name, (env, parallel) in cases.items():
        r = _measure(env, steps if name != "keep" else steps // 3, 0, parallel)
        for k, v in r.items():
            if k != "reset_ms_median" or name == "shoot":
                out[f"{name}_{k}"] = v
    out["load_average_end"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
