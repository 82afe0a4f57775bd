"""Compiling the in-process match's numerical kernels ahead of time, with a progress bar.

The numba kernels are cached on disk (``cache=True``), in the ``__pycache__`` beside their source
files; a cache entry holds for the source file as it is (its modification time and size), this
Python and this CPU. On a fresh install the cache is empty and the first match compiles about
thirty kernels, about a minute on two cores, before its first frame. ``make play``'s install step
therefore runs ``python -m omnisoccer.match.warmup``, in the venv that plays next: it plays
what the first match plays (its first second, then the localization paths that play reaches only
later: a fix replay, triangulation, relocalization) so that ``omnisoccer match --monitor`` loads
every kernel from the cache and shows the monitor in seconds. With a warm cache it takes a few
seconds.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from contextlib import ExitStack

# The top-level kernels the default match compiles (``module.name``; the kernels they call are
# compiled with them, and a kernel may compile for more than one set of argument types). The
# progress bar counts against this list; a kernel not on it still compiles, and the bar's total
# grows by one.
KERNELS = (
    "omnisoccer.agent.twist._twist_rows",
    "omnisoccer.localization.frame_fix._frame_fix",
    "omnisoccer.localization.line_matching._fit",
    "omnisoccer.localization.line_matching.batch_errors",
    "omnisoccer.localization.line_noise._line_weights",
    "omnisoccer.localization.mirror_calibration._line_fix",
    "omnisoccer.localization.odometry._direct_rows",
    "omnisoccer.localization.pose_filter._inflate",
    "omnisoccer.localization.pose_filter._motion",
    "omnisoccer.localization.pose_filter._nearest",
    "omnisoccer.localization.pose_filter._predict_push",
    "omnisoccer.localization.triangulation._triangulate_fix",
    "omnisoccer.localization.validation.all_finite",
    "omnisoccer.robot.control._control_kernel",
    "omnisoccer.sim.batch_io._encoder_counts",
    "omnisoccer.sim.batch_io._physics_steps",
    "omnisoccer.sim.batch_io._put_commands",
    "omnisoccer.sim.batch_io._release_commands",
    "omnisoccer.sim.camera.sensing.sense_frames",
    "omnisoccer.strategy.potential._plan_kernel",
    "omnisoccer.worldmodel.frames._ball_sightings",
    "omnisoccer.worldmodel.fusion._track_frames",
    "omnisoccer.worldmodel.local._observe_frame",
    "omnisoccer.worldmodel.offsets._predict_correct",
    "omnisoccer.worldmodel.sightings._sighting_rows",
)


class CompileCounter:
    """Counts the numba compilations of a block (``with CompileCounter(on_kernel): ...``).

    ``on_kernel(name, seconds)`` is called after each top-level kernel is compiled (not for a
    kernel loaded from the cache, nor for the kernels it calls, which compile inside it), with
    its ``module.name`` and the wall seconds it took; ``on_start(name)`` when one starts.
    """

    def __init__(
        self,
        on_kernel: Callable[[str, float], None] | None = None,
        on_start: Callable[[str], None] | None = None,
    ) -> None:
        from numba.core import event

        counter = self

        class _Listener(event.Listener):
            def on_start(self, ev: event.Event) -> None:
                counter._depth += 1
                if counter._depth == 1:
                    counter._t0 = time.perf_counter()
                    if counter.on_start is not None:
                        counter.on_start(_name(ev))

            def on_end(self, ev: event.Event) -> None:
                counter._depth -= 1
                if counter._depth == 0:
                    dt = time.perf_counter() - counter._t0
                    counter.compiled.append((_name(ev), dt))
                    if counter.on_kernel is not None:
                        counter.on_kernel(_name(ev), dt)

        self.on_kernel, self.on_start = on_kernel, on_start
        self.compiled: list[tuple[str, float]] = []  # (module.name, wall s), in order
        self._depth, self._t0 = 0, 0.0
        self._listener = _Listener()
        self._stack = ExitStack()

    def __enter__(self) -> CompileCounter:
        from numba.core import event

        self._stack.enter_context(event.install_listener("numba:compile", self._listener))
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()


def _name(ev) -> str:
    f = ev.data["dispatcher"].py_func
    return f"{f.__module__}.{f.__name__}"


def warm_up(
    field: str = "persia2003",
    home: str = "omni3",
    away: str = "omni3-onehead",
    realism: str = "realistic",
    seconds: float = 1.0,
    on_stage: Callable[[str], None] | None = None,
) -> list[str]:
    """Load (or, with an empty cache, compile) every kernel a match of these presets uses: its
    first ``seconds`` of play (s), then each robot preset's localization paths
    (``runtime.warm.warm_up_localizer``) on the robots' own settings. ``on_stage(text)`` is
    called as each of the two stages starts. Returns the stage names."""
    from omnisoccer.match.runner import load_match
    from omnisoccer.runtime.warm import warm_up_localizer

    stages = []

    def stage(text: str) -> None:
        stages.append(text)
        if on_stage is not None:
            on_stage(text)

    stage("the match's first second")
    m = load_match(field, home, away, seed=0, half_minutes=5.0, realism=realism)
    m.start()
    m.run(seconds)
    stage("the localization paths play reaches later")
    seen = set()
    for agent in m.agents:
        if agent.config.name in seen:
            continue
        seen.add(agent.config.name)
        warm_up_localizer(agent.field, agent.config, agent.localizer.params)
    return stages


def main(argv: list[str] | None = None) -> None:
    """``python -m omnisoccer.match.warmup [--preset] [--home] [--away] [--realism]``: compile
    (or load) the kernels of that match (default: what ``omnisoccer match`` plays), with a
    progress bar of the kernels compiled."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    ap = argparse.ArgumentParser(description=main.__doc__.splitlines()[0])
    ap.add_argument("--preset", default="persia2003", help="field preset")
    ap.add_argument("--home", default="omni3", help="robot preset of the home team")
    ap.add_argument("--away", default="omni3-onehead", help="robot preset of the away team")
    ap.add_argument("--realism", default="realistic", help="realism profile")
    args = ap.parse_args(argv)

    console = Console(stderr=True)
    columns = (
        TextColumn("compiling kernels"),
        BarColumn(bar_width=30),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.description}"),
    )
    t0 = time.perf_counter()
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task("", total=len(KERNELS))
        seen: set[str] = set()

        def started(name: str) -> None:
            short = ".".join(name.split(".")[-2:])  # module.kernel
            bar.update(task, description=short)

        def done(name: str, dt: float) -> None:
            if name in seen:  # another variant (argument types) of a kernel counted already
                return
            seen.add(name)
            t = bar.tasks[0]
            if t.completed + 1 > t.total:
                bar.update(task, total=t.completed + 1)
            bar.advance(task)

        def on_stage(text: str) -> None:
            bar.update(task, description=text)

        with CompileCounter(done, started) as counter:
            warm_up(args.preset, args.home, args.away, args.realism, on_stage=on_stage)
        bar.update(task, completed=bar.tasks[0].total)
    n = len({name for name, _ in counter.compiled})
    took = time.perf_counter() - t0
    if n:
        console.print(
            f"compiled {n} kernels ({len(counter.compiled)} variants) in {took:.0f} s "
            "(later runs load them in seconds)"
        )
    else:
        console.print(f"kernels loaded from the cache in {took:.1f} s")


if __name__ == "__main__":
    main()
