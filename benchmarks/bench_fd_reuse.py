"""Benchmark translate-once against translate-each for Fast Downward subgoal calls.

Runs ``symbolic:decomposer=agenda,planner=fd,translate=each|once`` (``--planner auto``:
nsplan's default subgoal planner, an in-process probe before Fast Downward) end to end on
generated problems (the same problems for both) and reads the per-subgoal planner times
from each run's trace: the sub-problems the pipeline actually hands the subgoal planner.
Prints one Markdown row per (domain, translate): the subgoal calls' median and total time,
the end-to-end method time and the validated plan length (medians over the problems).

    PYTHONPATH=src python benchmarks/bench_fd_reuse.py --n 10 --problems 3
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from nsplan.domains import get_domain
from nsplan.model import Task, validate
from nsplan.pddl import parse_task
from nsplan.pipeline import make_method
from nsplan.planners import Budget

DOMAINS = ("barman-new", "gripper-new", "blocksworld-new")
MODES = ("each", "once")


def _run(spec: str, task: Task, time_limit: float) -> dict[str, Any]:
    """Solve ``task`` with ``spec``; return its wall time, plan length and subgoal times."""
    planner = make_method(spec)
    t0 = time.perf_counter()
    result = planner.solve(task, Budget(time_s=time_limit))
    wall = time.perf_counter() - t0
    valid = result.plan is not None and validate(task, result.plan).valid
    subgoals = result.details.get("trace", {}).get("subgoals", [])
    calls = [float(rec["time_s"]) for rec in subgoals if rec.get("time_s") is not None]
    return {
        "wall": wall,
        "length": len(result.plan) if valid and result.plan is not None else None,
        "calls": calls,
    }


def _row(domain: str, n: int, mode: str, runs: list[dict[str, Any]]) -> str:
    calls = [c for r in runs for c in r["calls"]]
    lengths = [r["length"] for r in runs if r["length"] is not None]
    median_call = statistics.median(calls) if calls else float("nan")
    total_calls = statistics.median([sum(r["calls"]) for r in runs])
    return (
        f"| {domain} | {n} | {mode} | {len(lengths)}/{len(runs)} | {len(calls)} | "
        f"{median_call:.3f} | {total_calls:.2f} | "
        f"{statistics.median(r['wall'] for r in runs):.2f} | "
        f"{statistics.median(lengths) if lengths else '-'} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--problems", type=int, default=3)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--domains", default=",".join(DOMAINS))
    ap.add_argument("--alias", default="lama-first")
    ap.add_argument("--planner", default="fd", choices=("fd", "auto"), help="subgoal planner")
    ap.add_argument("--time-limit", type=float, default=300.0)
    args = ap.parse_args()
    print(
        "| domain | n | translate | validated | subgoal calls | median call s "
        "| total calls s (median/problem) | median method s | median length |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for domain in args.domains.split(","):
        dom = get_domain(domain)
        tasks = [
            parse_task(dom.domain_pddl, dom.generate(args.n, args.seed, i).problem_pddl)
            for i in range(args.problems)
        ]
        for mode in MODES:
            spec = (
                f"symbolic:decomposer=agenda,planner={args.planner},alias={args.alias},"
                f"translate={mode}"
            )
            runs = [_run(spec, task, args.time_limit) for task in tasks]
            print(_row(domain, args.n, mode, runs), flush=True)


if __name__ == "__main__":
    main()
