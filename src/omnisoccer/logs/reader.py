"""Read a match log back: frames in order, and seek by time through MCAP's chunk index.

A seek costs one binary search over the summary's chunk index (kept in memory after open) and
the decompression of the one or two chunks (512 KiB each by default) that hold the wanted
time, whatever the log's length.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

from mcap.exceptions import McapError
from mcap.reader import SeekingReader

from omnisoccer.monitor.frames import FieldView, FrameError, MonitorFrame

FRAME_TOPIC = "/monitor/frame"
FIELD_TOPIC = "/monitor/field"
IMAGE_TOPIC = "/camera/image"


class LogError(ValueError):
    """A log file is missing, truncated or not a match log; the message names the file."""


@dataclass(frozen=True)
class LoggedFrame:
    """A frame as read from a log: ``log_t`` (s, log time, always rising) and the frame."""

    log_t: float
    frame: MonitorFrame


class LogReader:
    """Random access to a match log written by :class:`~omnisoccer.logs.MatchRecorder`.

    Args:
        path: the ``.mcap`` file.

    Raises:
        LogError: if the file cannot be opened, has no summary (unfinished recording) or
            holds no ``/monitor/frame`` channel.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._file = open(self.path, "rb")  # noqa: SIM115  (closed by close())
        except OSError as exc:
            raise LogError(f"{self.path}: cannot open ({exc.strerror})") from None
        try:
            self._reader = SeekingReader(self._file)
            summary = self._reader.get_summary()
        except (McapError, ValueError, OSError, EOFError) as exc:
            self._file.close()
            raise LogError(f"{self.path}: not a readable MCAP file ({exc})") from None
        if summary is None or not summary.chunk_indexes:
            self._file.close()
            raise LogError(f"{self.path}: no summary/chunk index (recording not finished?)")
        topics = {ch.topic: cid for cid, ch in summary.channels.items()}
        if FRAME_TOPIC not in topics:
            self._file.close()
            raise LogError(f"{self.path}: no {FRAME_TOPIC} channel: not a match log")
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        self.frame_count = int(counts.get(topics[FRAME_TOPIC], 0))
        self.has_images = counts.get(topics.get(IMAGE_TOPIC, -1), 0) > 0
        frame_chunks = [
            c for c in summary.chunk_indexes if topics[FRAME_TOPIC] in c.message_index_offsets
        ]
        self.start_ns = frame_chunks[0].message_start_time if frame_chunks else 0
        self.end_ns = max((c.message_end_time for c in frame_chunks), default=0)
        self._field: FieldView | None = None

    # ---------------------------------------------------------------- info
    @property
    def start(self) -> float:
        """Log time of the first frame (s)."""
        return self.start_ns / 1e9

    @property
    def end(self) -> float:
        """Log time of the last frame (s)."""
        return self.end_ns / 1e9

    @property
    def duration(self) -> float:
        """end - start (s)."""
        return self.end - self.start

    def field(self) -> FieldView:
        """The static field stored at the log's start."""
        if self._field is None:
            for _, _, msg in self._reader.iter_messages(topics=[FIELD_TOPIC]):
                self._field = FieldView.from_dict(json.loads(msg.data))
                break
            else:
                raise LogError(f"{self.path}: no {FIELD_TOPIC} message")
        return self._field

    # ---------------------------------------------------------------- access
    def _image_before(self, t_ns: int) -> bytes | None:
        if not self.has_images:
            return None
        for _, _, msg in self._reader.iter_messages(
            topics=[IMAGE_TOPIC], ending_at=t_ns, reverse=True
        ):
            return base64.b64decode(json.loads(msg.data)["data"])
        return None

    def _decode(self, data: bytes, image: bytes | None) -> MonitorFrame:
        try:
            d = json.loads(data)
            if d.get("camera") is not None and image is None:
                d["camera"] = None
            return MonitorFrame.from_dict(d, image=image)
        except (json.JSONDecodeError, FrameError) as exc:
            raise LogError(f"{self.path}: bad {FRAME_TOPIC} message ({exc})") from None

    def frames(self, start: float | None = None, end: float | None = None) -> Iterator[LoggedFrame]:
        """Frames from log time ``start`` (s, inclusive) to ``end`` (s, exclusive), in order,
        each with the latest camera image at or before it."""
        start_ns = None if start is None else max(round(start * 1e9), self.start_ns)
        end_ns = None if end is None else round(end * 1e9)
        image = None if start_ns is None else self._image_before(start_ns)
        topics = [FRAME_TOPIC, IMAGE_TOPIC] if self.has_images else [FRAME_TOPIC]
        for _, channel, msg in self._reader.iter_messages(
            topics=topics, starting_at=start_ns, ending_before=end_ns
        ):
            if channel.topic == IMAGE_TOPIC:
                image = base64.b64decode(json.loads(msg.data)["data"])
                continue
            yield LoggedFrame(msg.log_time / 1e9, self._decode(msg.data, image))

    def seek(self, t: float) -> LoggedFrame:
        """The first frame at or after log time ``t`` (s), clamped to the log's range.

        Raises:
            LogError: if the log holds no frame.
        """
        t_ns = min(max(round(t * 1e9), self.start_ns), self.end_ns)
        for lf in self.frames(t_ns / 1e9):
            return lf
        raise LogError(f"{self.path}: no frame at or after {t} s")

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> LogReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
