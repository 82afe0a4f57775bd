"""The wire codec of the simulator <-> robot HAL link (the message codec of ``net``, other ids).

Ids: ``SensorFrame`` 100, ``ActuatorCommand`` 101, ``Detections`` 102, ``FrameNotice`` 103 (a
camera frame in shared memory, ``hal.shared_frames``); above the team messages' ids, so a frame
of one link can never decode as a message of the other.
"""

from __future__ import annotations

from functools import lru_cache

from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.hal.shared_frames import FrameNotice
from omnisoccer.net.codec import Codec, codec_for

HAL_FIRST_ID = 100


@lru_cache(maxsize=1)
def hal_codec() -> Codec:
    """The codec of the HAL link: sensor frames, actuator commands, detections and frame
    notices, for a simulator that serves each robot's hardware interface over the network."""
    types = (SensorFrame, ActuatorCommand, Detections, FrameNotice)
    return codec_for(types, first_id=HAL_FIRST_ID)
