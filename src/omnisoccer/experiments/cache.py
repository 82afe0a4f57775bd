"""Finished experiment jobs on disk, so that a long run stopped half-way resumes where it was.

A seeded job (a match, a localization course) gives the same result every time it runs on the
same code, so its result can be kept. The key is the job, the function that ran it and the code
that ran it: :func:`code_fingerprint` hashes the ``omnisoccer`` package's sources and data
files (presets, schemas; not its READMEs or the monitor's web page) and the versions of the
libraries that decide a match's floats. Change any of them
and the cached results are simply not found; they are never mixed with new ones.

Layout: ``ROOT/<fingerprint[:16]>/<function>-<job hash[:16]>.json``, each holding
``{"job": ..., "result": ...}``, written atomically as each job ends. A file that cannot be
read back (cut short, edited) is reported and the job runs again.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import omnisoccer

#: Libraries whose version can change a seeded result (physics, arrays, kernels, assignment).
LIBRARIES = ("mujoco", "numpy", "numba", "scipy")
# code, presets, schemas, data (the colour table, trained policies): what a result depends on
_RESULT_FILES = (".py", ".toml", ".json", ".npz")


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 (hex) over the package's source and data files (path and bytes, in path order),
    the Python version and the :data:`LIBRARIES`' versions."""
    h = hashlib.sha256()
    root = Path(omnisoccer.__file__).parent
    for p in sorted(root.rglob("*")):
        if p.suffix in _RESULT_FILES and "__pycache__" not in p.parts and p.is_file():
            h.update(p.relative_to(root).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    h.update(sys.version.encode())
    for lib in LIBRARIES:
        try:
            h.update(f"{lib}={metadata.version(lib)}".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{lib}=none".encode())
    return h.hexdigest()


def _job_data(job: Any) -> Any:
    return dataclasses.asdict(job) if dataclasses.is_dataclass(job) else repr(job)


class ResultCache:
    """Job results under ``root`` for the code that runs now (or for ``fingerprint``).

    Args:
        root: folder of the cache (created when the first result is stored).
        fingerprint: the code's fingerprint; :func:`code_fingerprint` by default.
    """

    def __init__(self, root: Path, fingerprint: str | None = None) -> None:
        self.dir = Path(root) / (fingerprint or code_fingerprint())[:16]
        self.problems: list[str] = []  # files that could not be read back

    def path(self, fn: str, job: Any) -> Path:
        """Where the result of ``fn`` (a name) over ``job`` is kept."""
        key = json.dumps(_job_data(job), sort_keys=True, default=str)
        return self.dir / f"{fn}-{hashlib.sha256(key.encode()).hexdigest()[:16]}.json"

    def get(self, fn: str, job: Any) -> dict | None:
        """The stored result, or None (not run yet, or its file unreadable: noted in
        :attr:`problems`)."""
        p = self.path(fn, job)
        if not p.exists():
            return None
        try:
            data = json.loads(p.read_text())
            if data["job"] != json.loads(json.dumps(_job_data(job), default=str)):
                raise ValueError("the file holds another job")  # a 64-bit hash collision
            return data["result"]
        except (OSError, ValueError, KeyError, TypeError) as e:
            self.problems.append(f"{p}: {e}; the job runs again")
            return None

    def put(self, fn: str, job: Any, result: dict) -> None:
        """Store ``result`` (JSON-able; NumPy scalars become floats) atomically."""
        p = self.path(fn, job)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"job": _job_data(job), "result": result}, default=float))
        os.replace(tmp, p)  # a reader sees the old file or the whole new one
