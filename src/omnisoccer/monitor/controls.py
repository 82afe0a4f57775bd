"""Controls from the monitor to the match loop: pause, speed, restart, referee commands, seek.

The server validates every control before it reaches the queue, so the match loop only ever
sees well-formed :class:`Control` values:

| kind | value (type, unit) | meaning |
|---|---|---|
| ``pause`` | None | stop advancing simulated time |
| ``resume`` | None | advance again |
| ``speed`` | float (sim s per wall s), 0.05..100 | target speed of the loop |
| ``restart`` | None | start the match (or the replay) from the beginning |
| ``referee`` | str, one of :data:`REFEREE_COMMANDS` | a referee command, as a RefBox would send |
| ``seek`` | float (s, simulation time) >= 0 | jump to a time (replay only) |

The queue is thread-safe: the server's event loop thread puts, the match loop thread takes
with :meth:`ControlQueue.get_nowait` (None when empty) or :meth:`ControlQueue.drain`.
"""

from __future__ import annotations

import math
import queue
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

REFEREE_COMMANDS = (
    "START",
    "STOP",
    "DROP_BALL",
    "PARK",
    "END_HALF",
    "KICKOFF_HOME",
    "KICKOFF_AWAY",
    "FREEKICK_HOME",
    "FREEKICK_AWAY",
    "GOALKICK_HOME",
    "GOALKICK_AWAY",
    "THROWIN_HOME",
    "THROWIN_AWAY",
    "CORNER_HOME",
    "CORNER_AWAY",
    "PENALTY_HOME",
    "PENALTY_AWAY",
)
"""Referee commands the monitor may send (MSL RefBox names, the team spelled out)."""

CONTROL_KINDS = ("pause", "resume", "speed", "restart", "referee", "seek")
SPEED_RANGE = (0.05, 100.0)


class ControlError(ValueError):
    """A control request is malformed; the message says which part."""


@dataclass(frozen=True)
class Control:
    """One validated control: ``kind`` from :data:`CONTROL_KINDS` and its ``value``."""

    kind: str
    value: float | str | None = None

    def __post_init__(self) -> None:
        if self.kind not in CONTROL_KINDS:
            raise ControlError(f"control.kind: expected one of {CONTROL_KINDS}, got {self.kind!r}")
        if self.kind in ("pause", "resume", "restart"):
            object.__setattr__(self, "value", None)
        elif self.kind in ("speed", "seek"):
            try:
                v = float(self.value)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                raise ControlError(
                    f"control {self.kind}: value {self.value!r} is not a number"
                ) from None
            if not math.isfinite(v):
                raise ControlError(f"control {self.kind}: value must be finite, got {v}")
            if self.kind == "speed" and not SPEED_RANGE[0] <= v <= SPEED_RANGE[1]:
                raise ControlError(
                    f"control speed: expected {SPEED_RANGE[0]}..{SPEED_RANGE[1]}, got {v}"
                )
            if self.kind == "seek" and v < 0:
                raise ControlError(f"control seek: expected a time >= 0 s, got {v}")
            object.__setattr__(self, "value", v)
        elif self.value not in REFEREE_COMMANDS:
            raise ControlError(
                f"control referee: expected one of {REFEREE_COMMANDS}, got {self.value!r}"
            )

    @classmethod
    def from_dict(cls, d: Any) -> Control:
        """Parse ``{"kind": ..., "value": ...}`` as sent by the page.

        Raises:
            ControlError: for anything but a dict with a known kind and a valid value.
        """
        if not isinstance(d, Mapping):
            raise ControlError(f"control: expected an object, got {type(d).__name__}")
        if "kind" not in d:
            raise ControlError("control: missing 'kind'")
        return cls(str(d["kind"]), d.get("value"))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict."""
        return {"kind": self.kind, "value": self.value}


class ControlQueue:
    """A bounded, thread-safe FIFO of :class:`Control` s (server puts, match loop takes).

    Args:
        maxsize: at most this many pending controls; :meth:`put` refuses more.
    """

    def __init__(self, maxsize: int = 256) -> None:
        self._q: queue.Queue[Control] = queue.Queue(maxsize=maxsize)

    def put(self, control: Control) -> bool:
        """Enqueue; False (and nothing queued) when the queue is full."""
        try:
            self._q.put_nowait(control)
        except queue.Full:
            return False
        return True

    def get_nowait(self) -> Control | None:
        """The oldest pending control, or None when there is none. Never blocks."""
        try:
            return self._q.get_nowait()
        except queue.Empty:
            return None

    def get(self, timeout: float | None = None) -> Control | None:
        """The oldest pending control, waiting up to ``timeout`` s; None on time-out."""
        try:
            return self._q.get(timeout=timeout)
        except queue.Empty:
            return None

    def drain(self) -> list[Control]:
        """Every pending control, oldest first."""
        out = []
        while (c := self.get_nowait()) is not None:
            out.append(c)
        return out

    def __len__(self) -> int:
        return self._q.qsize()
