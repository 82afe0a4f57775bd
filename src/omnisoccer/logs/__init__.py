"""Match logs: record to MCAP with Foxglove schemas, read back with seek, replay in the monitor.

Recording
    MatchRecorder, RecorderError
Reading
    LogReader, LoggedFrame, LogError
Replay
    ReplayPlayer
Schemas and Foxglove messages
    SCHEMAS, TOPICS, field_scene, frame_scene, robots_scene, frame_transforms, frame_errors,
    camera_image
"""

from omnisoccer.logs.foxglove import (
    camera_image,
    field_scene,
    frame_errors,
    frame_scene,
    frame_transforms,
    robots_scene,
)
from omnisoccer.logs.reader import LogError, LoggedFrame, LogReader
from omnisoccer.logs.recorder import MatchRecorder, RecorderError
from omnisoccer.logs.replay import ReplayPlayer
from omnisoccer.logs.schemas import SCHEMAS, TOPICS

# Grouped exports; one sorted list per group (ruff RUF022).
__all__ = [  # recording
    "MatchRecorder",
    "RecorderError",
]
__all__ += [  # reading
    "LogError",
    "LogReader",
    "LoggedFrame",
]
__all__ += [  # replay
    "ReplayPlayer",
]
__all__ += [  # schemas and Foxglove messages
    "SCHEMAS",
    "TOPICS",
    "camera_image",
    "field_scene",
    "frame_errors",
    "frame_scene",
    "frame_transforms",
    "robots_scene",
]
