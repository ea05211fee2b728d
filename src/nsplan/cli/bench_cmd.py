"""``nsplan bench`` (run the paper's sweep into a run directory) and ``nsplan report``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from nsplan.cli.exit_codes import ExitCode

if TYPE_CHECKING:
    from collections.abc import Sequence

    from nsplan.bench import BenchConfig, Executor, SweepSummary
    from nsplan.bench.problems import DistinctCount


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``bench`` command."""
    p = subparsers.add_parser(
        "bench",
        help="run a sweep of methods over generated problems; resumable JSON-lines records",
        description=(
            "Plan every (domain, n, problem, method) and append one record per run to "
            "RUNDIR/results.jsonl as it finishes. Rerunning the same command skips what is "
            "recorded (resume after a crash or Ctrl-C); success is decided by the validator."
        ),
        epilog=(
            "examples:\n"
            "  nsplan bench --domains blocksworld-new,gripper-new --n 2..4 --problems 3 \\\n"
            "      --methods fd,symbolic:decomposer=agenda --out runs/small\n"
            "  nsplan bench --preset paper --llm openai:gpt-4o --out runs/paper --jobs 2\n"
            "  nsplan bench --preset paper --out runs/paper --scheduler tcp://10.0.0.5:8786\n"
            "  nsplan bench --suite planbench:LLMs-Planning/plan-bench/instances/blocksworld \\\n"
            "      --methods fd,symbolic --out runs/planbench\n"
            "  nsplan report runs/small"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--domains", help="comma-separated domain names (see `nsplan generate --list`)")
    p.add_argument(
        "--suite",
        metavar="KIND:DIR",
        help="problems from files instead of the generators: planbench:DIR (a PlanBench "
        "instance folder, fetched beforehand)",
    )
    p.add_argument("--n", dest="ns", help="sizes: 2..10, 3,5,7 or a mix (default: each domain's)")
    p.add_argument("--problems", type=int, help="problems per domain and size (preset: 30)")
    p.add_argument(
        "--methods", help="comma-separated methods, e.g. cot,fd,symbolic,mcts:ns=3,mcts-nodecomp"
    )
    p.add_argument("--preset", help="a whole configuration: 'paper' (the paper's Fig. 3 sweep)")
    p.add_argument("--llm", help="model spec for the language-model methods (default: embedded)")
    p.add_argument("--out", type=Path, required=True, metavar="RUNDIR", help="run directory")
    p.add_argument("--seed", type=int, default=0, help="problem and sampling seed (default 0)")
    p.add_argument(
        "--time-limit", type=float, default=120.0, help="wall seconds per run (default 120)"
    )
    p.add_argument(
        "--memory-limit", type=int, default=4096, help="MB per worker process (default 4096)"
    )
    p.add_argument("--jobs", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--scheduler", help="a Dask scheduler address, tcp://HOST:PORT")
    p.add_argument("--cache", help="model-call cache file (default: nsplan's)")
    p.add_argument("--cache-mode", default="rw", choices=("rw", "replay", "off"))
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--report", action="store_true", help="write the report into RUNDIR/report")
    p.set_defaults(run=run_bench)


def register_report(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``report`` command."""
    r = subparsers.add_parser(
        "report",
        help="figure (PNG/SVG) and tables (Markdown/CSV) from a run directory's records",
        description="Regenerate the figure and tables of a sweep from RUNDIR/results.jsonl alone.",
    )
    r.add_argument("run_dir", type=Path, metavar="RUNDIR")
    r.add_argument("--out", type=Path, help="report folder (default RUNDIR/report)")
    r.set_defaults(run=run_report)


def run_bench(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``nsplan bench``; SIGTERM and SIGHUP stop it as Ctrl-C does (workers killed, every
    finished record kept), said in one line, with exit code 128 + the signal."""
    from nsplan.cli.signals import until_signal

    kept = "; the records made so far are kept (rerun to resume)"
    return until_signal(lambda: _run_bench(args, out, err), err, kept)


def _run_bench(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run the sweep; exit 0 when every item has a record (successes or not)."""
    from nsplan.bench import BenchConfig, DaskExecutor, LocalExecutor, run_sweep
    from nsplan.bench.problems import distinct_problems
    from nsplan.bench.records import RESULTS_FILE, read_records
    from nsplan.bench.report import write_report

    config = BenchConfig.build(
        domains=args.domains,
        ns=args.ns,
        problems=args.problems,
        methods=args.methods,
        preset=args.preset,
        suite=args.suite,
        llm=args.llm,
        seed=args.seed,
        time_limit_s=args.time_limit,
        memory_mb=args.memory_limit,
        cache=args.cache,
        cache_mode=args.cache_mode,
    )
    config.check_cache()
    executor = DaskExecutor(args.scheduler) if args.scheduler else LocalExecutor(args.jobs)
    total = len(config.items())
    methods = f"{len(config.methods)} methods"
    if config.suite is not None:
        what = f"{config.suite.label}: {total // len(config.methods)} problem files, {methods}"
    else:
        what = f"{len(config.domains)} domains, {methods}, {config.problems} problems per size"
    print(f"sweep: {total} runs ({what}) -> {args.out}", file=out)
    distinct = distinct_problems(config)
    for count in distinct:
        if count.distinct < count.asked:
            print(f"note: {count.describe()} (compared by content)", file=out)
    if args.no_progress:
        summary = run_sweep(config, args.out, executor, distinct=distinct)
    else:
        summary = _with_progress(config, args.out, executor, err, distinct)
    pure = (
        f"; model-planned runs: {summary.pure_succeeded}/{summary.model_runs} pure successes"
        if summary.model_runs
        else ""
    )
    print(
        f"done: {summary.ran} run now, {summary.skipped} already recorded, "
        f"{summary.succeeded}/{summary.total} succeeded{pure}",
        file=out,
    )
    if summary.repaired_torn_line:
        print("note: a torn last record line was cut off and its run redone", file=out)
    if args.report:
        paths = write_report(read_records(args.out / RESULTS_FILE), args.out / "report")
        print("report: " + ", ".join(str(p) for p in paths), file=out)
    return ExitCode.OK


def _with_progress(
    config: BenchConfig,
    run_dir: Path,
    executor: Executor,
    err: TextIO,
    distinct: Sequence[DistinctCount],
) -> SweepSummary:
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from nsplan.bench import run_sweep
    from nsplan.bench.runner import Progress as SweepProgress

    console = Console(file=err, stderr=True)
    bar = Progress(
        TextColumn("[bold]bench"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[ok]}"),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
        console=console,
        transient=False,
    )
    with bar:
        task = bar.add_task("bench", total=None, ok="")

        def update(p: SweepProgress) -> None:
            ran = p.done - p.skipped
            ok = f"ok {p.succeeded}/{p.done}"
            # The ETA should count only runs made now: start the bar at the skipped ones.
            bar.update(task, total=p.total, completed=p.done, ok=ok)
            if ran == 0:
                bar.reset(task, total=p.total, completed=p.done, ok=ok)

        return run_sweep(config, run_dir, executor, update, distinct)


def run_report(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Write the report of a run directory."""
    from nsplan.bench.records import RESULTS_FILE, read_records
    from nsplan.bench.report import write_report

    records = read_records(args.run_dir / RESULTS_FILE)
    paths = write_report(records, args.out or args.run_dir / "report")
    for path in paths:
        print(path, file=out)
    return ExitCode.OK
