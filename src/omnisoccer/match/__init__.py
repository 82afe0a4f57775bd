"""Whole matches in one process: the runner and its statistics, and truth as belief for
drills and AI-only matches.

Match, MatchConfig, load_match, MatchStats, truth_world
"""

from omnisoccer.match.oracle import truth_world
from omnisoccer.match.runner import Match, MatchConfig, load_match
from omnisoccer.match.stats import MatchStats

__all__ = ["Match", "MatchConfig", "MatchStats", "load_match", "truth_world"]
