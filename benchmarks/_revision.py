"""An older revision of this repository, exported for a lock-step benchmark against it, and
the lock step itself: two worker processes, one per tree, taking turns.

Not a benchmark itself (``run_all.py`` skips modules whose name starts with ``_``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def export(rev: str, into: Path, who: str) -> Path:
    """``rev``'s ``src`` and ``benchmarks`` folders under ``into`` (``git archive``); returns
    the tree's root. A revision git cannot export ends the run with a message naming ``who``
    (the benchmark) and the revision."""
    try:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", rev, "src", "benchmarks"],
            capture_output=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        err = getattr(e, "stderr", b"") or b""
        sys.exit(f"{who}: cannot export revision {rev!r} of {ROOT}: {err.decode() or e}")
    tar = into / "tree.tar"
    tar.write_bytes(archive)
    with tarfile.open(tar) as t:
        # git's own archive; the "data" filter (Python >= 3.11.4) refuses links out of it
        t.extractall(into, **({"filter": "data"} if hasattr(tarfile, "data_filter") else {}))
    return into


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """A lock-step benchmark's options: ``--old REV``, ``--old-tree DIR``, ``--rounds`` and the
    hidden ``--worker`` (each script adds its own ``--block``)."""
    ap.add_argument("--old", help="lock step against this git revision (e.g. main)")
    ap.add_argument("--old-tree", type=Path, help="lock step against this checkout")
    ap.add_argument("--rounds", type=int, default=10, help="lock-step rounds (--quick: 4)")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)


def alternate(
    old: Path, new: Path, worker: Sequence[str], rounds: int, block: str, who: str
) -> dict[str, list[dict]]:
    """Rounds of one block per tree, the order alternating (old first in even rounds), so
    both trees see the same load at almost the same time.

    ``worker`` is the command of a worker process (this tree's benchmark script with its
    worker flag), started once per tree with that tree's ``src`` on ``PYTHONPATH``: it reads
    one line per round (``block``) and answers with one JSON line. Returns each tree's
    answers (``"old"``, ``"new"``), in round order. A worker that ends early ends the run
    with a message naming ``who``."""
    procs = {}
    for name, tree in (("old", old), ("new", new)):
        env = dict(os.environ, PYTHONPATH=str(tree / "src"), PYTHONHASHSEED="0")
        procs[name] = subprocess.Popen(
            [sys.executable, *worker],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
    got: dict[str, list[dict]] = {"old": [], "new": []}
    try:
        for r in range(rounds):
            for name in ("old", "new") if r % 2 == 0 else ("new", "old"):
                p = procs[name]
                assert p.stdin is not None and p.stdout is not None
                p.stdin.write(f"{block}\n")
                p.stdin.flush()
                line = p.stdout.readline()
                if not line:
                    sys.exit(f"{who}: the {name} tree's worker ended")
                got[name].append(json.loads(line))
    finally:
        for p in procs.values():
            if p.stdin is not None:
                p.stdin.close()
            p.wait()
    return got


def ratios(got: dict[str, list[dict]], figures: Callable[[dict], dict[str, float]]) -> dict:
    """The lock step's summary: each round's ``figures`` of both trees' answers, and per
    figure the median over rounds of new / old (``ratio``), its 10th and 90th percentiles
    (``ratio_p10``, ``ratio_p90``) and each tree's median (``old``, ``new``)."""
    old_f = [figures(b) for b in got["old"]]
    new_f = [figures(b) for b in got["new"]]
    keys = [k for k in new_f[0] if k in old_f[0]]
    ratio = {
        k: np.array([n[k] / max(o[k], 1e-12) for o, n in zip(old_f, new_f, strict=True)])
        for k in keys
    }
    return {
        "ratio": {k: round(float(np.median(v)), 3) for k, v in ratio.items()},
        "ratio_p10": {k: round(float(np.percentile(v, 10)), 3) for k, v in ratio.items()},
        "ratio_p90": {k: round(float(np.percentile(v, 90)), 3) for k, v in ratio.items()},
        "old": {k: round(float(np.median([f[k] for f in old_f])), 4) for k in keys},
        "new": {k: round(float(np.median([f[k] for f in new_f])), 4) for k in keys},
    }
