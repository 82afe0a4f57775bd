"""One seed, named streams: ``match_rngs`` splits a seed as every run mode did before it, and
the camera's timing has one definition."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from omnisoccer.core import CameraTiming, MatchRngs, make_rng, match_rngs, spawn_rngs
from omnisoccer.core.seeding import MAX_ROBOTS


def _draws(rng: np.random.Generator) -> list[int]:
    return rng.integers(0, 2**62, 4).tolist()


@pytest.mark.parametrize("seed", [0, 3, 12345], ids=["seed0", "seed3", "seed12345"])
def test_match_rngs_are_the_spawned_children_in_order(seed):
    """Children 0 and 1 of the seed's generator are the simulator's and the cameras', child
    ``2 + i`` robot ``i``'s agent's: the split the match, simulator and robot processes used."""
    rngs = match_rngs(seed)
    sim, sensor, *agents = spawn_rngs(make_rng(seed), 2 + 64)
    assert isinstance(rngs, MatchRngs) and len(rngs.agents) == MAX_ROBOTS == 64
    assert _draws(rngs.sim) == _draws(sim)
    assert _draws(rngs.sensor) == _draws(sensor)
    for mine, theirs in zip(rngs.agents, agents, strict=True):
        assert _draws(mine) == _draws(theirs)


def test_match_rngs_streams_differ_and_repeat():
    a, b = match_rngs(7), match_rngs(7)
    first = [_draws(g) for g in (a.sim, a.sensor, *a.agents[:3])]
    assert len({tuple(d) for d in first}) == len(first)  # independent streams
    assert first == [_draws(g) for g in (b.sim, b.sensor, *b.agents[:3])]  # reproducible


def test_camera_timing_defaults_and_limits():
    cam = CameraTiming()
    assert (cam.rate_hz, cam.latency_s) == (30.0, 0.04)
    for bad in ({"rate_hz": 0.0}, {"rate_hz": 500.0}, {"latency_s": -0.01}):
        with pytest.raises(ValidationError):
            CameraTiming(**bad)


def test_every_run_mode_takes_the_one_camera_timing():
    from omnisoccer.experiments.course import CourseParams
    from omnisoccer.match.runner import MatchConfig
    from omnisoccer.runtime.simulator_service import SimulatorSettings
    from omnisoccer.runtime.station_service import StationSettings

    cam = CameraTiming()
    assert MatchConfig().camera == SimulatorSettings().camera == StationSettings().camera == cam
    course = CourseParams().camera
    assert course.rate_hz == cam.rate_hz and course.latency_s == 0.1  # the course's own delay
