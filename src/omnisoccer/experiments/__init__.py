"""Reproductions of the paper's measurements, each writing JSON figures and PNG plots.

Experiments (each a module with ``run(out_dir, quick, workers) -> figures``)
    rotation, odometry, localization, worldmodel, team, heads, drill
Running and reporting
    MatchJob, play, run_jobs, write_result, build_report
Keeping finished jobs (a stopped run resumes)
    use_cache, ResultCache, code_fingerprint
"""

from omnisoccer.experiments.cache import ResultCache, code_fingerprint
from omnisoccer.experiments.report import build_report
from omnisoccer.experiments.runner import MatchJob, play, run_jobs, use_cache, write_result

__all__ = [
    "MatchJob",
    "ResultCache",
    "build_report",
    "code_fingerprint",
    "play",
    "run_jobs",
    "use_cache",
    "write_result",
]
