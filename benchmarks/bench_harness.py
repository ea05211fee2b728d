"""Harness overhead per problem and how a sweep's wall time scales with workers.

    python benchmarks/bench_harness.py [--problems 8] [--out DIR]

Runs the same small sweep (Gripper-new and Blocksworld-new, n = 2..4, Fast Downward
lama-first) with 1 and 2 local workers and through a Dask LocalCluster on 127.0.0.1 with 2
single-threaded workers, twice on the same cluster (the second sweep finds the worker
processes of the first alive), and prints wall time and the per-problem overhead: what a
record's round trip takes beyond the planner's own wall time (problem generation, parsing,
validation and the worker round trip). The first run of each worker pays its imports and
is left out of the overhead figure.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from nsplan.bench import BenchConfig, DaskExecutor, LocalExecutor, read_records, run_sweep


def _sweep(config: BenchConfig, run_dir: Path, executor: object) -> tuple[float, list[dict]]:
    start = time.perf_counter()
    run_sweep(config, run_dir, executor)  # type: ignore[arg-type]
    return time.perf_counter() - start, read_records(run_dir / "results.jsonl")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--problems", type=int, default=8)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    config = BenchConfig.build(
        domains="gripper-new,blocksworld-new",
        ns="2..4",
        problems=args.problems,
        methods="fd:alias=lama-first",
        time_limit_s=60.0,
    )
    root = args.out or Path(tempfile.mkdtemp(prefix="nsplan-bench-harness-"))
    load = os.getloadavg()[0]
    print(f"{len(config.items())} runs per sweep; {os.cpu_count()} cores; load {load:.1f}")
    rows = []
    for label, make in (
        ("local, 1 worker", lambda: LocalExecutor(jobs=1)),
        ("local, 2 workers", lambda: LocalExecutor(jobs=2)),
    ):
        wall, records = _sweep(config, root / label.replace(" ", "").replace(",", "-"), make())
        rows.append((label, wall, records))
    try:
        from distributed import LocalCluster

        with LocalCluster(
            n_workers=2, threads_per_worker=1, host="127.0.0.1", dashboard_address="127.0.0.1:0"
        ) as cluster:
            for label in ("Dask LocalCluster, 2 workers", "the same cluster, second sweep"):
                executor = DaskExecutor(cluster.scheduler_address)
                wall, records = _sweep(config, root / f"dask{len(rows)}", executor)
                rows.append((label, wall, records))
    except ImportError:
        print("dask not installed: skipping the LocalCluster run")
    print(
        "| executor | wall time | runs | succeeded | planner time (sum) "
        "| overhead per run, median (first runs left out) |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    for label, wall, records in rows:
        ok = sum(r["success"] for r in records)
        planner = sum(r.get("planner_wall_s") or 0.0 for r in records)
        steady = [r["overhead_s"] for r in records[2:] if "overhead_s" in r]
        over = statistics.median(steady) * 1000 if steady else float("nan")
        print(
            f"| {label} | {wall:.1f} s | {len(records)} | {ok} | {planner:.1f} s | {over:.1f} ms |"
        )


if __name__ == "__main__":
    main()
