"""Whole matches in one process: the runner and its statistics, and truth as belief for
drills and AI-only matches.

Match, MatchConfig, load_match, MatchStats, truth_world

The names load on first use, so the command line (which names ``match.cli``) does not load the
simulator into a robot or station process.
"""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "Match": "omnisoccer.match.runner",
    "MatchConfig": "omnisoccer.match.runner",
    "load_match": "omnisoccer.match.runner",
    "MatchStats": "omnisoccer.match.stats",
    "truth_world": "omnisoccer.match.oracle",
}

__all__ = ["Match", "MatchConfig", "MatchStats", "load_match", "truth_world"]


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'omnisoccer.match' has no attribute {name!r}")
