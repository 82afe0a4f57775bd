"""The wire codec of the simulator <-> robot HAL link (the message codec of ``net``, other ids).

Ids: ``SensorFrame`` 100, ``ActuatorCommand`` 101, ``Detections`` 102 (above the team messages'
ids, so a frame of one link can never decode as a message of the other).
"""

from __future__ import annotations

from functools import lru_cache

from omnisoccer.hal.detections import Detections
from omnisoccer.hal.frames import ActuatorCommand, SensorFrame
from omnisoccer.net.codec import Codec, codec_for

HAL_FIRST_ID = 100


@lru_cache(maxsize=1)
def hal_codec() -> Codec:
    """The codec of the HAL link: sensor frames, actuator commands and detections, for a
    simulator that serves each robot's hardware interface over the network."""
    return codec_for((SensorFrame, ActuatorCommand, Detections), first_id=HAL_FIRST_ID)
