"""Reproductions of the paper's measurements, each writing JSON figures and PNG plots.

Experiments (each a module with ``run(out_dir, quick, workers, realism) -> figures``)
    rotation, odometry, localization, worldmodel, team, heads, drill, half, skill
Running and reporting
    MatchJob, play, run_jobs, JobsFailedError, write_result, build_report
Engines (a local process pool, or Ray on this machine or a cluster)
    Engine, use_engine
Sweeps (a grid of match parameters over seeds, a table row per match; not imported here,
so that the command line starts fast)
    experiments.sweep: load_spec, SweepSpec; experiments.sweep_run: run_sweep
Keeping finished jobs (a stopped run resumes)
    use_cache, ResultCache, code_fingerprint
"""

from omnisoccer.experiments.cache import ResultCache, code_fingerprint
from omnisoccer.experiments.engine import Engine
from omnisoccer.experiments.report import build_report
from omnisoccer.experiments.runner import (
    JobsFailedError,
    MatchJob,
    play,
    run_jobs,
    use_cache,
    use_engine,
    write_result,
)

__all__ = [
    "Engine",
    "JobsFailedError",
    "MatchJob",
    "ResultCache",
    "build_report",
    "code_fingerprint",
    "play",
    "run_jobs",
    "use_cache",
    "use_engine",
    "write_result",
]
