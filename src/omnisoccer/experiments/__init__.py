"""Reproductions of the paper's measurements, each writing JSON figures and PNG plots.

Experiments (each a module with ``run(out_dir, quick, workers) -> figures``)
    rotation, odometry, localization, worldmodel, team
Running and reporting
    MatchJob, play, run_jobs, write_result, build_report
"""

from omnisoccer.experiments.report import build_report
from omnisoccer.experiments.runner import MatchJob, play, run_jobs, write_result

__all__ = ["MatchJob", "build_report", "play", "run_jobs", "write_result"]
