"""The robot's sensor model is its own data: each sighting it sends carries that belief."""

from __future__ import annotations

import numpy as np

from omnisoccer.agent import AgentParams, RobotAgent
from omnisoccer.core.config import load_field, load_robot
from omnisoccer.core.field import FieldGeometry
from omnisoccer.hal import HalInput, SensorFrame
from omnisoccer.hal.detections import BallDetection, Detections
from omnisoccer.net.messages import COL_SIGMA_RADIAL, COL_SIGMA_TANGENTIAL
from omnisoccer.worldmodel import SensorModel


def _agent(params: AgentParams) -> RobotAgent:
    """A robot standing still for 0.1 s (its odometry started)."""
    agent = RobotAgent(
        0,
        0,
        load_robot("omni3"),
        FieldGeometry(load_field("persia2003")),
        np.array([-2.0, 1.0, 0.5]),
        +1,
        np.random.default_rng(0),
        params,
    )
    cfg = agent.config
    n_free = 0 if cfg.free_wheels is None else len(cfg.free_wheels.angles_deg)
    frames = [
        SensorFrame(
            t=k * 0.005,
            robot=0,
            drive_ticks=np.zeros(len(cfg.wheels.angles_deg), np.int64),
            free_ticks=np.zeros(n_free, np.int64),
            kicker_ready=np.ones(3, bool),
            ball_in_mouth=-1,
        )
        for k in range(21)
    ]
    agent.on_hal_input(HalInput(frames=frames))
    return agent


def test_each_robot_sends_its_own_sensor_model() -> None:
    """By default the shipped calibration; per robot another (CAMBADA's law, 1 deg) through
    ``AgentParams.sensor``: the same detection, each robot's own radial and tangential sigma."""
    det = Detections(t=0.05, balls=(BallDetection(bearing=0.3, distance=3.0),))
    law = SensorModel.from_law((0.01, -0.01, 0.039), np.radians(1.0))
    rows = {}
    for name, params in (("shipped", AgentParams()), ("law", AgentParams(sensor=law))):
        obs = _agent(params).on_detections(det, now=0.1)
        assert obs is not None and len(obs.balls) == 1
        rows[name] = obs.balls[0, [COL_SIGMA_RADIAL, COL_SIGMA_TANGENTIAL]].tolist()
    assert AgentParams().sensor == SensorModel.shipped()
    assert rows["shipped"] == list(SensorModel.shipped().ball_sigmas(3.0))
    assert rows["law"] == list(law.ball_sigmas(3.0))
    assert rows["law"][0] > 10 * rows["shipped"][0]  # a real camera's 9.9 cm at 3 m
