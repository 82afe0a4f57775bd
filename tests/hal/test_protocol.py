"""Every HAL backend is a ``hal.Hal``: frames come out of ``read()`` oldest first, a command
given to ``write()`` reaches the hardware (the serial line, the simulator's socket, the
simulator)."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
import serial

from omnisoccer.hal import NOTHING, ActuatorCommand, Detections, Hal, HalInput, SensorFrame
from omnisoccer.hal.network import HalServer, NetworkHal
from omnisoccer.hal.serial_board import (
    ENCODER,
    KICK,
    KICKER,
    MOTOR,
    FrameParser,
    SerialBoard,
    decode_kick,
    decode_motor,
    encode_frame,
    encoder_payload,
    kicker_payload,
)

KEY = bytes(range(32))


def test_hal_input_is_a_small_frozen_record() -> None:
    assert HalInput() == NOTHING and NOTHING.frames == () and NOTHING.detections == ()
    with pytest.raises(AttributeError):
        NOTHING.frames = ()  # type: ignore[misc]
    assert not hasattr(NOTHING, "__dict__")  # slotted


def test_the_protocol_checks_both_verbs() -> None:
    class ReadOnly:
        def read(self) -> HalInput:
            return NOTHING

    class Both(ReadOnly):
        def write(self, command: ActuatorCommand) -> None:
            pass

    assert isinstance(Both(), Hal) and not isinstance(ReadOnly(), Hal)


# ----------------------------------------------------------------------------- serial board
def test_serial_board_is_a_hal_frames_in_order_command_on_the_line() -> None:
    port = serial.serial_for_url("loop://", timeout=0)
    board: Hal = SerialBoard(port, robot=2, n_drive=3, n_free=0, n_kickers=2)
    assert isinstance(board, Hal)
    assert board.read() is NOTHING  # nothing on the line
    for k in range(3):  # three encoder frames, the kicker state changing between them
        port.write(encode_frame(KICKER, 2 * k, kicker_payload(np.array([k > 0, True]), k - 1)))
        ticks = np.array([10, 20, 30]) * (k + 1)
        port.write(encode_frame(ENCODER, 2 * k + 1, encoder_payload(1000 * (k + 1), ticks, [])))
    got = board.read()
    assert [f.t for f in got.frames] == pytest.approx([1e-3, 2e-3, 3e-3])  # oldest first
    assert [f.drive_ticks.tolist() for f in got.frames] == [
        [10, 20, 30],
        [20, 40, 60],
        [30, 60, 90],
    ]
    assert [f.ball_in_mouth for f in got.frames] == [-1, 0, 1]
    assert [f.kicker_ready.tolist() for f in got.frames] == [
        [False, True],
        [True, True],
        [True, True],
    ]
    assert got.detections == () and all(f.robot == 2 for f in got.frames)
    assert board.read().frames == ()  # handed out once

    board.write(ActuatorCommand(np.array([1.0, -2.0, 3.0]), kick=1, kick_speed=4.0))
    sent = FrameParser().feed(port.read(port.in_waiting))  # loop:// echoes the line
    assert [f.ftype for f in sent] == [MOTOR, KICK]
    assert decode_motor(sent[0].payload).tolist() == [1.0, -2.0, 3.0]
    assert decode_kick(sent[1].payload) == (1, 4.0)
    port.close()


# ----------------------------------------------------------------------------- network
def test_network_hal_is_a_hal_frames_in_order_command_at_the_simulator() -> None:
    async def run() -> None:
        server = await HalServer.open(KEY, [3], [1])
        robot = await NetworkHal.open(KEY, 0, server.address)
        assert isinstance(robot, Hal)
        assert robot.read() is NOTHING
        robot.write(ActuatorCommand(np.array([1.5, 0.0, -1.5]), kick=0, kick_speed=2.0))
        await asyncio.sleep(0.05)
        server.poll(0.0)  # learns the robot's address from its command
        cmd = server.take_command(0)
        assert cmd.voltages.tolist() == [1.5, 0.0, -1.5] and (cmd.kick, cmd.kick_speed) == (0, 2.0)
        zeros = np.zeros(0, np.int64)
        for k in (1, 2, 3):
            frame = SensorFrame(0.005 * k, 0, np.array([k, k, k]), zeros, np.ones(1, bool), -1)
            assert server.send_frame(frame)
        assert server.send_detections(0, Detections(t=0.0))
        assert await robot.wait(1.0)
        await asyncio.sleep(0.05)
        got = robot.read()
        assert [f.t for f in got.frames] == [0.005, 0.010, 0.015]
        assert [f.drive_ticks.tolist() for f in got.frames] == [[1, 1, 1], [2, 2, 2], [3, 3, 3]]
        assert [d.t for d in got.detections] == [0.0] and robot.t == 0.015
        assert robot.read() is NOTHING  # handed out once
        server.close()
        robot.close()

    asyncio.run(run())


# ----------------------------------------------------------------------------- simulator
def test_the_in_process_simulator_is_a_hal_per_robot() -> None:
    from omnisoccer.sim.hal import SimHal, SimRobotHal
    from omnisoccer.sim.simulator import Simulator

    sim = Simulator.from_presets(teams=(("omni3", 2),), seed=1)
    hal = SimHal(sim)
    assert len(hal) == 2 and all(isinstance(h, Hal) for h in hal)
    assert isinstance(hal[1], SimRobotHal) and hal[1] is hal.robots[1]
    assert hal[0].read() is NOTHING  # nothing sampled yet
    times = []
    for _ in range(3):  # a frame per tick, read every tick: one each, oldest first
        hal[0].write(ActuatorCommand(np.full(3, 6.0)))
        sim.step_control()
        hal.sample()
        (frame,) = hal[0].read().frames
        times.append(frame.t)
        ref = sim.sensor_frame(0)
        assert frame.t == ref.t and frame.drive_ticks.tolist() == ref.drive_ticks.tolist()
        assert hal[0].read() is NOTHING  # handed out once
    assert times == sorted(times) and times[0] > 0.0
    assert sim.wheels.voltage[0, :3].tolist() == [6.0, 6.0, 6.0]  # the command reached it
    a, b = Detections(t=0.01), Detections(t=0.02)
    hal.deliver(1, a)
    hal.deliver(1, b)
    got = hal[1].read()
    assert got.frames[0].robot == 1 and got.detections == (a, b)  # the objects, not copies
    assert hal[1].read() is NOTHING and hal[0].read() is NOTHING
    with pytest.raises(ValueError, match="voltages"):
        hal[1].write(ActuatorCommand(np.zeros(2)))
