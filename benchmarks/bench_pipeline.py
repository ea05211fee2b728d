"""Benchmark the pipeline: success, median wall time and plan length per domain and size.

Runs ``symbolic:decomposer=agenda`` next to Fast Downward alone (lama-first, and
seq-opt-fdss-1 unless ``--no-fdss``) on generated problems, validating every plan, and
prints one Markdown table row per (domain, n, method). ``--llm SPEC`` adds the LLM
decomposer's parse rate with and without the literal grammar on small problems.

    PYTHONPATH=src python benchmarks/bench_pipeline.py --ns 6,8,10 --problems 10
"""

from __future__ import annotations

import argparse
import statistics
import time

from nsplan.domains import get_domain
from nsplan.model import validate
from nsplan.pddl import parse_task
from nsplan.pipeline import make_method
from nsplan.planners import Budget

DOMAINS = ("blocksworld-new", "gripper-new", "barman-new")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", default="6,8,10")
    ap.add_argument("--problems", type=int, default=10)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--domains", default=",".join(DOMAINS))
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--no-fdss", action="store_true")
    ap.add_argument("--no-lama", action="store_true")
    ap.add_argument("--no-symbolic", action="store_true")
    ap.add_argument("--llm", default=None, help="also measure the LLM decomposer's parse rate")
    ap.add_argument("--llm-problems", type=int, default=3, help="problems per domain and mode")
    ap.add_argument("--llm-n", type=int, default=3, help="problem size for the LLM runs")
    args = ap.parse_args()
    methods = [] if args.no_symbolic else ["symbolic:decomposer=agenda"]
    if not args.no_lama:
        methods.append("fd:alias=lama-first")
    if not args.no_fdss:
        methods.append("fd:alias=seq-opt-fdss-1")
    print("| domain | n | method | success | median time s | median length | max length / best |")
    print("|---|---|---|---|---|---|---|")
    for dname in args.domains.split(","):
        dom = get_domain(dname)
        for n in (int(x) for x in args.ns.split(",")):
            tasks = [
                parse_task(dom.domain_pddl, dom.generate(n, args.seed, i).problem_pddl)
                for i in range(args.problems)
            ]
            lengths: dict[str, list[int | None]] = {}
            times: dict[str, list[float]] = {}
            for spec in methods:
                planner = make_method(spec)
                for task in tasks:
                    t0 = time.perf_counter()
                    r = planner.solve(task, Budget(time_s=args.time_limit))
                    times.setdefault(spec, []).append(time.perf_counter() - t0)
                    ok = r.plan is not None and validate(task, r.plan).valid
                    lengths.setdefault(spec, []).append(len(r.plan) if ok and r.plan else None)
            best = [
                min((lengths[m][i] for m in methods if lengths[m][i] is not None), default=None)
                for i in range(len(tasks))
            ]
            for spec in methods:
                got = lengths[spec]
                solved = [x for x in got if x is not None]
                ratios = [x / b for x, b in zip(got, best, strict=True) if x and b]
                worst = f"{max(ratios):.2f}" if ratios else "-"
                median_length = statistics.median(solved) if solved else "-"
                print(
                    f"| {dname} | {n} | {spec} | {len(solved)}/{len(got)} | "
                    f"{statistics.median(times[spec]):.2f} | {median_length} | {worst} |",
                    flush=True,
                )
    if args.llm:
        _llm_parse_rates(args.llm, args.seed, args.llm_problems, args.llm_n)


def _llm_parse_rates(spec: str, seed: int, total: int, n: int) -> None:
    """Count answers with at least one usable subgoal, with and without the grammar."""
    from nsplan.decomposition import LLMDecomposer
    from nsplan.llm import UsageLedger, make_model
    from nsplan.pipeline import AutoPlanner, NeuroSymbolicPlanner
    from nsplan.planners import make_planner

    model = make_model(spec)
    print(
        "\n| domain | grammar | answers with a usable subgoal | literals dropped "
        "| validated plans (assisted by the search) | model s per call |"
    )
    print("|---|---|---|---|---|---|")
    try:
        for dname in DOMAINS:
            dom = get_domain(dname)
            for grammar in (True, False):
                usable = dropped = solved = 0
                calls = 0
                model_s = 0.0
                for i in range(total):
                    task = parse_task(dom.domain_pddl, dom.generate(n, seed, i).problem_pddl)
                    ledger = UsageLedger()
                    dec = LLMDecomposer(
                        model, constrain=grammar, reask=0, max_tokens=96, ledger=ledger
                    )
                    planner = NeuroSymbolicPlanner(
                        dec, AutoPlanner([make_planner("fd", alias="lama-first")]), ledger=ledger
                    )
                    r = planner.solve(task, Budget(time_s=120))
                    d = r.details["trace"]["decompositions"][0]
                    usable += bool(d["ok"])
                    dropped += sum(1 for x in d["notes"] if x.get("action") == "dropped")
                    solved += r.plan is not None
                    calls += int(r.stats["llm_calls"])
                    model_s += float(r.stats["llm_time_s"])
                print(
                    f"| {dname} | {grammar} | {usable}/{total} | {dropped} | {solved}/{total} "
                    f"| {model_s / max(calls, 1):.1f} |",
                    flush=True,
                )
    finally:
        model.close()


if __name__ == "__main__":
    main()
