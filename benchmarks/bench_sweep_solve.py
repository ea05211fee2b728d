"""Solve the whole paper sweep with Fast Downward lama-first and validate every plan.

For each paper domain and n, generates the sweep's problems (30 per n, seed 0), solves each
with ``lama-first`` under a 10 s budget, checks the plan with nsplan's validator, and prints
solved counts, mean plan length and the slowest solve (wall time, translator included).

Usage: python benchmarks/bench_sweep_solve.py [--count 30] [--time-limit 10] [--workers 2]
"""

from __future__ import annotations

import argparse
import statistics
import time
from concurrent.futures import ThreadPoolExecutor

from nsplan.domains import PAPER_COUNT, paper_domains
from nsplan.domains.base import BenchmarkDomain, GeneratedProblem
from nsplan.model import validate
from nsplan.pddl import parse_task
from nsplan.planners import Budget, make_planner


def _solve(
    domain: BenchmarkDomain, problem: GeneratedProblem, budget: Budget
) -> tuple[bool, int, float]:
    task = parse_task(domain.domain_pddl, problem.problem_pddl)
    planner = make_planner("fd", alias="lama-first")
    t0 = time.perf_counter()
    result = planner.solve(task, budget)
    wall = time.perf_counter() - t0
    ok = result.plan is not None and validate(task, result.plan).valid
    return ok, len(result.plan) if result.plan is not None else 0, wall


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=PAPER_COUNT)
    parser.add_argument("--time-limit", type=float, default=10.0)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    budget = Budget(time_s=args.time_limit)
    print(
        f"lama-first, {args.time_limit:g} s per problem, {args.count} problems per n, "
        f"{args.workers} at a time"
    )
    print("| domain | n | solved+valid | mean length | slowest |")
    print("| --- | --- | --- | --- | --- |")
    total = solved = 0
    with ThreadPoolExecutor(max_workers=args.workers) as pool:
        for domain in paper_domains():
            for n in domain.sweep_ns:
                problems = [domain.generate(n, 0, i) for i in range(args.count)]
                results = list(
                    pool.map(_solve, [domain] * len(problems), problems, [budget] * len(problems))
                )
                good = [r for r in results if r[0]]
                total += len(results)
                solved += len(good)
                mean = statistics.mean(r[1] for r in good) if good else float("nan")
                slowest = max(r[2] for r in results)
                print(
                    f"| {domain.name} | {n} | {len(good)}/{len(results)} | {mean:.1f} | "
                    f"{slowest:.2f} s |",
                    flush=True,
                )
    print(f"total: {solved}/{total} solved within {args.time_limit:g} s with valid plans")
    return 0 if solved == total else 1


if __name__ == "__main__":
    raise SystemExit(main())
