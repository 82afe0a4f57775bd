"""Whole matches in one process: the runner and its statistics.

Match, MatchConfig, load_match, MatchStats
"""

from omnisoccer.match.runner import Match, MatchConfig, load_match
from omnisoccer.match.stats import MatchStats

__all__ = ["Match", "MatchConfig", "MatchStats", "load_match"]
