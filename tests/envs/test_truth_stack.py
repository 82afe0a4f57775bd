"""The cheaper fidelity option ``stack="truth"``: perception from the simulator, the rest of
the stack as in the default; explicit, never the default."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env

from omnisoccer.envs import ShootEnv
from omnisoccer.envs.core import EnvOptions
from omnisoccer.envs.truth import NoCameras, TruthFusion, TruthLocalizer


def test_the_default_is_the_full_stack_and_a_bad_stack_is_named():
    assert EnvOptions().stack == "full"
    with pytest.raises(ValueError, match="stack='perfect'"):
        ShootEnv(stack="perfect")


def test_check_env_and_what_the_robots_know():
    env = ShootEnv(stack="truth", time_limit_s=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=4)
    ep = env.episode
    m = ep.stack.match
    assert isinstance(m.cameras, NoCameras)
    assert all(isinstance(a.localizer, TruthLocalizer) for a in m.agents)
    assert all(isinstance(st.fusion, TruthFusion) for st in m.stations)
    tr = ep.sim.truth()
    x, y, th = tr.robot_poses[0].tolist()
    assert obs[:4].tolist() == pytest.approx([x, y, np.cos(th), np.sin(th)], abs=1e-6)
    world = m.agents[0].local.current(ep.t)
    assert world.ball_confidence == 1.0
    assert world.opponents.track == (1,)


def test_the_keepers_stack_plays_and_an_episode_repeats():
    def roll(seed):
        env = ShootEnv(stack="truth", start="spot", time_limit_s=2.0)
        obs, _ = env.reset(seed=seed)
        seen, end = [obs], None
        for _ in range(60):
            obs, r, term, trunc, info = env.step_scripted()
            seen.append(obs)
            if term or trunc:
                end = (r, term, info["calls"][:1])
                break
        return np.array(seen), end

    a, end = roll(13)
    b, _ = roll(13)
    np.testing.assert_array_equal(a, b)
    assert end == (1.0, True, ["GOAL"])  # the scripted striker scores past their keeper
