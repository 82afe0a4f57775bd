"""Machine-readable progress from every runtime process: one JSON object per stdout line.

Every event has ``event`` (its kind), ``proc`` (e.g. ``"robot3"``), ``wall`` (``time.time()``,
s) and whatever the kind adds (``t`` is simulation time, s). ``omnisoccer up`` and the tests
read these lines; a person can too.

| event | from | fields |
|---|---|---|
| ready | every process | its ports (``hal_port``, ``refbox_port``, ``port``), ``frozen`` |
| progress | simulator | ``t``, ``score``, ``speed`` (sim s per wall s), ``alive`` |
| kickoff / goal | simulator | ``t``, robots and stations present / ``score`` |
| robot_timeout | simulator | ``t``, ``robot``: silent too long, now at zero voltage |
| roles | station | ``t``, ``roles`` (robot -> role), ``alive`` robots |
| source | robot | ``t``, ``source`` (``"fused"`` / ``"local"``): the model it plans on |
| station | robot | ``t``, ``up`` (bool): the station link's liveness changed |
| stopped | every process | counts (rejected packets by reason, ...) |

``frozen``: the start-up objects moved out of the collector's reach (``process.freeze_heap``).
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any, TextIO


class EventLog:
    """Writes events as JSON lines.

    Args:
        proc: process name put in every event.
        stream: where to write (stdout by default); flushed after every line.
    """

    def __init__(self, proc: str, stream: TextIO | None = None) -> None:
        self.proc = proc
        self.stream = stream if stream is not None else sys.stdout

    def emit(self, event: str, **fields: Any) -> dict[str, Any]:
        """Write one event and return it."""
        obj = {"event": event, "proc": self.proc, "wall": round(time.time(), 4), **fields}
        self.stream.write(json.dumps(obj, separators=(",", ":"), default=_plain) + "\n")
        self.stream.flush()
        return obj


def _plain(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return x.tolist()
    if isinstance(x, (set, frozenset)):
        return sorted(x)
    return str(x)


def parse_event(line: str) -> dict[str, Any] | None:
    """The event on one output line, or None if the line is not an event."""
    line = line.strip()
    if not line.startswith("{"):
        return None
    try:
        obj = json.loads(line)
    except json.JSONDecodeError:
        return None
    return obj if isinstance(obj, dict) and "event" in obj else None
