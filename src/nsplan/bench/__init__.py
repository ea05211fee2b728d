"""The experiment harness: the paper's sweep as one command, resumable records, reports.

::

    from nsplan.bench import BenchConfig, LocalExecutor, run_sweep
    config = BenchConfig.build(domains="gripper-new", ns="2..3", problems=2,
                               methods="fd,symbolic:decomposer=agenda")
    run_sweep(config, Path("runs/small"), LocalExecutor(jobs=2))

Records (RUNDIR/results.jsonl) are the only input of reports (``nsplan.bench.report``).
"""

from nsplan.bench.config import PRESETS, BenchConfig, WorkItem, parse_n_range
from nsplan.bench.dask import DaskExecutor, check_scheduler_address
from nsplan.bench.executors import Executor, LocalExecutor
from nsplan.bench.methods import parse_methods
from nsplan.bench.records import RecordStore, read_records
from nsplan.bench.report import aggregate, time_ratios, write_report
from nsplan.bench.runner import Progress, SweepSummary, run_sweep

__all__ = [
    "PRESETS",
    "BenchConfig",
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "Progress",
    "RecordStore",
    "SweepSummary",
    "WorkItem",
    "aggregate",
    "check_scheduler_address",
    "parse_methods",
    "parse_n_range",
    "read_records",
    "run_sweep",
    "time_ratios",
    "write_report",
]
