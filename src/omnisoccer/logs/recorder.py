"""Record a match to MCAP with foxglove-sdk: every monitor frame losslessly, plus Foxglove's
typed messages to view it.

Usage from the match loop::

    with MatchRecorder("match.mcap", FieldView.from_geometry(geometry)) as rec:
        while running:
            ...
            rec.write(frame)          # every frame you want in the log (e.g. 30 Hz sim time)

Log time is the simulation time in nanoseconds (docs/architecture.md). If the match
restarts (simulated time goes back), later frames are shifted so log time keeps rising; the
frame's own ``t`` is kept as it was. Channels and schemas: :mod:`omnisoccer.logs.schemas`.

The open chunk is closed and written out (flushed to the operating system) once ``flush_s``
has passed in log time or in wall time, whichever comes first, so a writer killed at any
moment leaves a file whose complete chunks hold all but the last ``flush_s`` (log time, and
wall time) of the match: :func:`omnisoccer.logs.recover` reads them back.
"""

from __future__ import annotations

import time
from pathlib import Path
from types import TracebackType
from typing import IO

import foxglove
from foxglove.channels import CompressedImageChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from omnisoccer.logs.foxglove import LogClock, SceneChannels, camera_image
from omnisoccer.logs.schemas import SCHEMAS
from omnisoccer.monitor.frames import FieldView, MonitorFrame

LOG_PROFILE = "omnisoccer"
_COMPRESSION = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}


class RecorderError(ValueError):
    """The recorder was misused (closed, bad frame, bad option) or cannot write its file."""


class MatchRecorder:
    """Writes a match log.

    Args:
        path: output file (``.mcap``, replaced if it exists), or an open binary stream
            (``write``, ``seek``, ``flush``).
        field: the static field (written once, as ``/monitor/field`` and ``/field``).
        foxglove_channels: also write ``/field``, ``/robots``, ``/scene``, ``/tf``,
            ``/errors`` (needed to view the log in Foxglove; the replay reads ``/monitor/*``
            and ``/camera/image``, which are always written).
        foxglove_every: write the Foxglove channels for every k-th frame only (cuts the cost
            of recording when frames come fast).
        compression: ``"zstd"`` (default), ``"lz4"`` or ``"none"``.
        chunk_size: largest MCAP chunk (bytes, uncompressed); smaller chunks make seeks
            cheaper.
        flush_s: close the open chunk and flush the file after this long (s, log time or
            wall time, whichever comes first): what a crash can lose.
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
        flush_s: float = 1.0,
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
        if not flush_s > 0:
            raise RecorderError(f"MatchRecorder.flush_s: expected > 0 s, got {flush_s!r}")
        if not isinstance(field, FieldView):
            raise RecorderError(
                f"MatchRecorder.field: expected FieldView, got {type(field).__name__}"
            )
        self._context = foxglove.Context()
        options = MCAPWriteOptions(
            compression=_COMPRESSION[compression],
            profile=LOG_PROFILE,
            chunk_size=chunk_size,
            compression_threads=0,  # compress in the caller's thread: no pool of our own
        )
        try:
            self._writer = foxglove.open_mcap(
                path, allow_overwrite=True, context=self._context, writer_options=options
            )
        except (OSError, RuntimeError, ValueError) as exc:
            raise RecorderError(f"MatchRecorder: cannot write {path} ({exc})") from None
        if metadata:
            self._writer.write_metadata("match", {str(k): str(v) for k, v in metadata.items()})
        ctx = self._context
        self._monitor_field = foxglove.Channel(
            "/monitor/field", schema=SCHEMAS["omnisoccer.FieldView"], context=ctx
        )
        self._monitor_frame = foxglove.Channel(
            "/monitor/frame", schema=SCHEMAS["omnisoccer.MonitorFrame"], context=ctx
        )
        self._image = CompressedImageChannel("/camera/image", context=ctx)
        self._scene = SceneChannels(ctx, field) if foxglove_channels else None
        self._every = foxglove_every
        self._flush_ns = round(flush_s * 1e9)
        self._flush_s = flush_s
        self._flushed = (0, time.monotonic())  # (log time ns, wall s) of the last flush
        self._log_time = LogClock()  # log time keeps rising across restarts
        self._last_camera: object | None = None
        self.frames_written = 0
        self.flushes = 0
        self._field = field
        self._closed = False

    def write(self, frame: MonitorFrame) -> None:
        """Append one frame (and its Foxglove messages); flush when one is due.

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
        if self.frames_written == 0:
            self._monitor_field.log(self._field.to_dict(), log_time=t_ns)
            self._flushed = (t_ns, self._flushed[1])
        if frame.camera is not None and frame.camera is not self._last_camera:
            self._image.log(camera_image(frame, t_ns), log_time=t_ns)
            self._last_camera = frame.camera
        self._monitor_frame.log(frame.to_json(), log_time=t_ns)
        if self._scene is not None and self.frames_written % self._every == 0:
            self._scene.log(frame, t_ns)
        self.frames_written += 1
        now = time.monotonic()
        if t_ns - self._flushed[0] >= self._flush_ns or now - self._flushed[1] >= self._flush_s:
            self._writer.flush()
            self._flushed = (t_ns, now)
            self.flushes += 1

    def close(self) -> None:
        """Finish the file (summary, indexes) and close it (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._writer.close()

    def __enter__(self) -> MatchRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
