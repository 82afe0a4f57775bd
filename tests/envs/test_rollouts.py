"""Seeded rollouts repeat to the bit the recorded ones: a fixed seed and a fixed action
sequence give the recorded observations, rewards, terminations, truncations and infos.

The recordings (``data/rollouts.json``) are what the environments return; a change that
means to keep the environments' results (a cheaper step) must keep them. A seeded match's
floats differ between MuJoCo (and NumPy) versions and CPUs, so the file holds one recording
per set of versions and CPU features (``_versions``): the comparison runs against the
recording made with the running set and is skipped, saying so, when there is none.
``python tests/envs/test_rollouts.py`` records the running set (replacing its earlier
recording, keeping the others): for a set that has none yet, from a tree whose results are
the recorded ones, or for a change that means to alter what the environments return (a robot
that plays otherwise), then on every set of the file.
"""

from __future__ import annotations

import hashlib
import json
import pathlib

import numpy as np
import pytest

pytest.importorskip("gymnasium")

DATA = pathlib.Path(__file__).with_name("data") / "rollouts.json"

SHAPED = {
    "time_limit_s": 1.0,
    "realism": "ideal",
    "ball_to_goal_weight": 0.1,
    "robot_to_ball_weight": 0.05,
}

#: name -> (environment, its options, reset seed, steps, scripted steps first)
CASES = {
    "shoot_belief": ("Shoot-v0", {"time_limit_s": 1.0}, 11, 45, 0),
    "shoot_truth": ("Shoot-v0", {"time_limit_s": 1.0, "obs": "truth"}, 12, 45, 0),
    "shoot_scripted": ("Shoot-v0", {"time_limit_s": 2.0, "start": "spot"}, 13, 45, 33),  # a goal
    "shoot_shaped_ideal": ("Shoot-v0", SHAPED, 14, 30, 0),
    "keep": ("Keep-v0", {"time_limit_s": 0.5}, 15, 20, 0),
    "match": ("Match-v0", {"time_limit_s": 0.5}, 16, 15, 0),
}


def _env(name: str, options: dict):
    from omnisoccer.envs import KeepEnv, MatchEnv, ShootEnv

    return {"Shoot-v0": ShootEnv, "Keep-v0": KeepEnv, "Match-v0": MatchEnv}[name](**options)


def rollout(case: str) -> dict:
    """One case's rollout: ``steps`` steps (a new episode, ``reset()`` without a seed, after
    each end), the first ``scripted`` of them by the robot's own stack, the rest uniform
    random actions of a fixed stream; every observation's bytes hashed, the rest kept."""
    name, options, seed, steps, scripted = CASES[case]
    env = _env(name, options)
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    digest = hashlib.sha256(obs.tobytes())
    first = obs.tolist()
    out = {"rewards": [], "terminated": [], "truncated": [], "infos": [info]}
    for k in range(steps):
        if k < scripted:
            obs, r, term, trunc, info = env.unwrapped.step_scripted()
        else:
            obs, r, term, trunc, info = env.step(
                rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            )
        digest.update(obs.tobytes())
        out["rewards"].append(r)
        out["terminated"].append(bool(term))
        out["truncated"].append(bool(trunc))
        out["infos"].append(info)
        if term or trunc:
            obs, info = env.reset()
            digest.update(obs.tobytes())
            out["infos"].append(info)
    out["first_obs"], out["last_obs"] = first, obs.tolist()
    out["obs_sha256"] = digest.hexdigest()
    return json.loads(json.dumps(out))  # tuples as lists, as recorded


def versions() -> dict[str, str]:
    """The versions of the libraries a rollout's floats depend on, and the CPU features NumPy
    found (its BLAS picks its kernels, and so its rounding, by them)."""
    import mujoco
    import numba
    import scipy

    return {
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "cpu": " ".join(np.__config__.CONFIG["SIMD Extensions"]["found"]),
    }


def recordings() -> list[dict]:
    """The file's recordings, one per set of versions (an older file's one recording alone)."""
    data = json.loads(DATA.read_text()) if DATA.exists() else []
    return [data] if isinstance(data, dict) else data


@pytest.mark.parametrize("case", list(CASES))
def test_seeded_rollout_repeats_the_recorded_one(case):
    running = versions()
    mine = [r for r in recordings() if r["_versions"] == running]
    if not mine:
        sets = [r["_versions"] for r in recordings()]
        pytest.skip(f"recorded with {sets}, running {running}")
    recorded = mine[0][case]
    now = rollout(case)
    assert now["first_obs"] == recorded["first_obs"]
    assert now["rewards"] == recorded["rewards"]
    assert now["terminated"] == recorded["terminated"]
    assert now["truncated"] == recorded["truncated"]
    assert now["infos"] == recorded["infos"]
    assert now["last_obs"] == recorded["last_obs"]
    assert now["obs_sha256"] == recorded["obs_sha256"]


if __name__ == "__main__":
    DATA.parent.mkdir(exist_ok=True)
    running = versions()
    others = [r for r in recordings() if r["_versions"] != running]
    out = [*others, {"_versions": running, **{c: rollout(c) for c in CASES}}]
    DATA.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {DATA}: {len(out)} recordings, this one with {running}")
