"""Running one service as a process: signal handling, the event log, exit codes.

SIGINT and SIGTERM set the service's stop event (never a ``KeyboardInterrupt`` half-way
through a tick; once stopping, further ones are ignored); the service finishes its loop,
closes its sockets, writes a ``stopped`` event with its counts and the process exits with
code 0. A service that fails prints its
traceback to stderr and exits with 1. A bad setting or a missing key exits with 2 and one line
on stderr that names it.

Once warmed up, a service calls :func:`freeze_heap` before it says it is ready: see there.
"""

from __future__ import annotations

import asyncio
import gc
import os
import signal
import sys
import time
import traceback
from collections.abc import Awaitable, Callable

from omnisoccer.runtime.events import EventLog

#: Set to a directory to write a cProfile of each service there (``<proc>.prof``).
PROFILE_ENV = "OMNISOCCER_PROFILE_DIR"


def freeze_heap() -> int:
    """Move every object alive now to the collector's permanent generation; returns how many.

    A service imports NumPy, numba, SciPy and its own modules and warms its kernels up: about
    120,000 tracked objects that live as long as the process. CPython's full (oldest
    generation) collection traverses all of them now and then, tens of milliseconds each:
    on a loaded machine several missed 30 Hz station cycles in one go.
    Frozen, they are never traversed again, while everything a service allocates afterwards
    is collected as before (``gc.freeze``). Call it once, after the warm-up.
    """
    gc.collect()  # what the start-up left as garbage is not kept for ever
    gc.freeze()
    return gc.get_freeze_count()


def serve(proc: str, make: Callable[[EventLog], Callable[[asyncio.Event], Awaitable[dict]]]) -> int:
    """Build a service with ``make(events)`` and run ``service(stop)`` until it returns or a
    signal arrives; returns the exit code."""
    events = EventLog(proc)
    try:
        run = make(events)
    except ValueError as e:
        sys.stderr.write(f"{proc}: {e}\n")
        return 2

    async def main() -> dict:
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop.set)
        try:
            return await run(stop)
        finally:
            # A second SIGINT (the terminal's and ``up``'s forwarded one) may still arrive
            # while we shut down; once the loop is gone it would be a KeyboardInterrupt (and
            # exit code 130), so from here on both signals are ignored.
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)
                signal.signal(sig, signal.SIG_IGN)

    profile_dir = os.environ.get(PROFILE_ENV, "")
    try:
        if profile_dir:  # development aid: cProfile the whole service
            import cProfile

            prof = cProfile.Profile()
            summary = prof.runcall(asyncio.run, main())
            prof.dump_stats(os.path.join(profile_dir, f"{proc}.prof"))
        else:
            summary = asyncio.run(main())
    except Exception:
        traceback.print_exc()
        return 1
    events.emit("stopped", cpu_s=round(time.process_time(), 2), **(summary or {}))
    return 0
