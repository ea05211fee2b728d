"""Benchmark anytime plan improvement: plan lengths and time with and without re-optimisation.

Runs ``symbolic:decomposer=agenda`` with ``reoptimize-time=0`` and with each budget given
(default 2 s) on generated problems of the three paper domains, validating every plan, and
prints one row per problem: the joined plan's length before improvement, after it, the
seconds the improvement spent, the whole run's wall time, and whole-problem Fast Downward
lama-first's length and time for reference.

    PYTHONPATH=src python benchmarks/bench_improve.py --ns 8,10 --problems 3
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from nsplan.domains import get_domain
from nsplan.model import validate
from nsplan.pddl import parse_task
from nsplan.pipeline import make_method
from nsplan.planners import Budget

DOMAINS = ("blocksworld-new", "gripper-new", "barman-new")


def _run(spec: str, task: Any, limit: float) -> tuple[int | None, float, float]:
    """Return (validated plan length or None, improvement seconds, wall seconds)."""
    t0 = time.perf_counter()
    result = make_method(spec).solve(task, Budget(time_s=limit))
    wall = time.perf_counter() - t0
    if result.plan is None or not validate(task, result.plan).valid:
        return None, 0.0, wall
    return len(result.plan), float(result.stats.get("time_improvement_s", 0.0)), wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", default="8,10")
    ap.add_argument("--problems", type=int, default=3)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--domains", default=",".join(DOMAINS))
    ap.add_argument("--budgets", default="2", help="improvement budgets (s), comma-separated")
    ap.add_argument("--time-limit", type=float, default=120.0)
    args = ap.parse_args()
    budgets = [float(b) for b in args.budgets.split(",")]
    base = "symbolic:decomposer=agenda"
    head = ["domain", "n", "i", "before", "wall s"]
    for b in budgets:
        head += [f"after {b:g}s", f"impr s {b:g}", f"wall s {b:g}"]
    head += ["lama-first", "lama s"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    totals: dict[str, list[float]] = {}
    for name in args.domains.split(","):
        dom = get_domain(name)
        for n in (int(x) for x in args.ns.split(",")):
            for i in range(args.problems):
                task = parse_task(dom.domain_pddl, dom.generate(n, args.seed, i).problem_pddl)
                before, _, wall = _run(f"{base},reoptimize-time=0", task, args.time_limit)
                row: list[str] = [name, str(n), str(i), str(before), f"{wall:.2f}"]
                for b in budgets:
                    after, spent, wall_b = _run(
                        f"{base},reoptimize-time={b:g}", task, args.time_limit
                    )
                    row += [str(after), f"{spent:.2f}", f"{wall_b:.2f}"]
                    if before is not None and after is not None:
                        totals.setdefault(f"{b:g}", []).append(after / before)
                lama, _, lama_wall = _run("fd:alias=lama-first", task, args.time_limit)
                row += [str(lama), f"{lama_wall:.2f}"]
                print("| " + " | ".join(row) + " |", flush=True)
    for b, ratios in totals.items():
        print(f"\nbudget {b} s: mean length ratio after/before {statistics.mean(ratios):.4f}")


if __name__ == "__main__":
    main()
