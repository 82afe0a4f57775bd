"""Record a match to MCAP: every monitor frame losslessly, plus Foxglove channels to view it.

Usage from the match loop::

    with MatchRecorder("match.mcap", FieldView.from_geometry(geometry)) as rec:
        while running:
            ...
            rec.write(frame)          # every frame you want in the log (e.g. 30 Hz sim time)

Log time is the simulation time in nanoseconds (docs/architecture.md). If the match
restarts (simulated time goes back), later frames are shifted so log time keeps rising; the
frame's own ``t`` is kept as it was. Channels and schemas: :mod:`omnisoccer.logs.schemas`.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from omnisoccer.logs import foxglove
from omnisoccer.logs.schemas import TOPICS, schema_bytes
from omnisoccer.monitor.frames import FieldView, MonitorFrame

LOG_PROFILE = "omnisoccer"
ROBOTS_RESEND_NS = 1_000_000_000  # re-send the robot models at least every second
_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}


_REPLAY_TOPICS = ("/monitor/field", "/monitor/frame", "/camera/image")


class RecorderError(ValueError):
    """The recorder was misused (closed, bad frame, bad option)."""


def _dumps(obj: Any) -> bytes:
    return json.dumps(obj, separators=(",", ":")).encode()


class MatchRecorder:
    """Writes a match log.

    Args:
        path: output file (``.mcap``), or an open binary stream.
        field: the static field (written once, as ``/monitor/field`` and ``/field``).
        foxglove_channels: also write ``/field``, ``/scene``, ``/tf``, ``/errors`` (needed
            to view the log in Foxglove; the replay reads ``/monitor/*`` and
            ``/camera/image``, which are always written).
        foxglove_every: write the Foxglove channels for every k-th frame only (cuts the cost
            of recording, ~0.6 ms a frame for 10 robots, when frames come fast).
        compression: ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
        chunk_size: MCAP chunk size (bytes); smaller chunks make seeks cheaper.
        metadata: extra key/value strings stored in an MCAP metadata record ("match").
    """

    def __init__(
        self,
        path: str | Path | IO[bytes],
        field: FieldView,
        *,
        foxglove_channels: bool = True,
        foxglove_every: int = 1,
        compression: str = "zstd",
        chunk_size: int = 512 * 1024,
        metadata: dict[str, str] | None = None,
    ) -> None:
        if compression not in _COMPRESSION:
            raise RecorderError(
                f"MatchRecorder.compression: expected one of "
                f"{tuple(_COMPRESSION)}, got {compression!r}"
            )
        if not (isinstance(foxglove_every, int) and foxglove_every >= 1):
            raise RecorderError(
                f"MatchRecorder.foxglove_every: expected an int >= 1, got {foxglove_every!r}"
            )
        if not isinstance(field, FieldView):
            raise RecorderError(
                f"MatchRecorder.field: expected FieldView, got {type(field).__name__}"
            )
        self._own = not hasattr(path, "write")
        self._stream: IO[bytes] = open(path, "wb") if self._own else path  # type: ignore[arg-type]  # noqa: SIM115
        self._writer = Writer(
            self._stream, chunk_size=chunk_size, compression=_COMPRESSION[compression]
        )
        self._writer.start(profile=LOG_PROFILE, library="omnisoccer")
        self._foxglove = foxglove_channels
        self._every = foxglove_every
        schema_ids = {
            name: self._writer.register_schema(name, "jsonschema", schema_bytes(name))
            for name in sorted(set(TOPICS.values()))
        }
        self._channels = {
            topic: self._writer.register_channel(topic, "json", schema_ids[name])
            for topic, name in TOPICS.items()
            if foxglove_channels or topic in _REPLAY_TOPICS
        }
        if metadata:
            self._writer.add_metadata("match", {str(k): str(v) for k, v in metadata.items()})
        self._seq = 0
        self._last_ns = -1
        self._offset_ns = 0
        self._last_camera: object | None = None
        self._robots_key: tuple | None = None
        self._robots_ns = 0
        self.frames_written = 0
        self._field = field
        self._field_written = False
        self._closed = False

    def _add(self, topic: str, t_ns: int, data: bytes) -> None:
        self._seq += 1
        self._writer.add_message(
            self._channels[topic], log_time=t_ns, data=data, publish_time=t_ns, sequence=self._seq
        )

    def _log_time(self, t: float) -> int:
        t_ns = round(t * 1e9) + self._offset_ns
        if t_ns <= self._last_ns:  # restart or repeated time: keep log time rising
            self._offset_ns += self._last_ns + 1 - t_ns
            t_ns = self._last_ns + 1
        self._last_ns = t_ns
        return t_ns

    def write(self, frame: MonitorFrame) -> None:
        """Append one frame (and its Foxglove messages).

        Raises:
            RecorderError: if closed, or ``frame`` is not a MonitorFrame.
        """
        if self._closed:
            raise RecorderError("MatchRecorder.write: the recorder is closed")
        if not isinstance(frame, MonitorFrame):
            raise RecorderError(
                f"MatchRecorder.write: expected MonitorFrame, got {type(frame).__name__}"
            )
        t_ns = self._log_time(frame.t)
        if not self._field_written:
            self._add("/monitor/field", t_ns, _dumps(self._field.to_dict()))
            if self._foxglove:
                self._add("/field", t_ns, _dumps(foxglove.field_scene(self._field, t_ns)))
            self._field_written = True
        if frame.camera is not None and frame.camera is not self._last_camera:
            self._add("/camera/image", t_ns, _dumps(foxglove.camera_image(frame, t_ns)))
            self._last_camera = frame.camera
        self._add("/monitor/frame", t_ns, frame.to_json().encode())
        if self._foxglove and self.frames_written % self._every == 0:
            key = tuple(
                (r.team, r.robot_id, r.preset, r.role, r.behaviour, r.radius, r.kicker_angles_rcs)
                for r in frame.robots
            )
            if key != self._robots_key or t_ns - self._robots_ns >= ROBOTS_RESEND_NS:
                self._add("/robots", t_ns, _dumps(foxglove.robots_scene(frame, t_ns)))
                self._robots_key, self._robots_ns = key, t_ns
            self._add("/scene", t_ns, _dumps(foxglove.frame_scene(frame, t_ns)))
            for tf in foxglove.frame_transforms(frame, t_ns):
                self._add("/tf", t_ns, _dumps(tf))
            self._add("/errors", t_ns, _dumps(foxglove.frame_errors(frame, t_ns)))
        self.frames_written += 1

    def close(self) -> None:
        """Finish the file (summary, indexes) and close it (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        if self._own:
            self._stream.close()

    def __enter__(self) -> MatchRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
