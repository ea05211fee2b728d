"""Benchmark the landmark decomposer against the goal agenda it refines.

For generated problems of the three paper domains, prints per problem and configuration
(``agenda``; ``lm1``: landmarks at the default depth 1; ``lm3``: ``landmark-depth=3``): how
many subgoals the decomposition gives and how long it takes (from the initial state, as
the pipeline calls it), then the whole ``symbolic:decomposer=...`` run's wall time and
validated plan length (``-`` when no valid plan). Medians per domain close each block.

    PYTHONPATH=src python benchmarks/bench_landmarks.py --n 10 --problems 3 --seed 11
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

from nsplan.decomposition import AgendaDecomposer, LandmarkDecomposer
from nsplan.domains import get_domain
from nsplan.model import validate
from nsplan.pddl import parse_task
from nsplan.pipeline import make_method
from nsplan.planners import Budget

DOMAINS = ("blocksworld-new", "gripper-new", "barman-new")
#: Name -> (decomposer, the method spec that runs it).
CONFIGS: dict[str, tuple[Any, str]] = {
    "agenda": (AgendaDecomposer(), "symbolic:decomposer=agenda"),
    "lm1": (LandmarkDecomposer(), "symbolic:decomposer=landmarks"),
    "lm3": (LandmarkDecomposer(depth=3), "symbolic:decomposer=landmarks,landmark-depth=3"),
}


def _decompose(decomposer: Any, task: Any) -> tuple[int, float]:
    """Return (number of subgoals, seconds) of one decomposition from the initial state."""
    t0 = time.perf_counter()
    dec = decomposer.decompose(task, task.init, task.goal, Budget(60))
    return len(dec.subgoals), time.perf_counter() - t0


def _solve(spec: str, task: Any, limit: float) -> tuple[int | None, float]:
    """Return (validated plan length or None, wall seconds) of the whole method run."""
    t0 = time.perf_counter()
    result = make_method(spec).solve(task, Budget(limit))
    wall = time.perf_counter() - t0
    if result.plan is None or not validate(task, result.plan).valid:
        return None, wall
    return len(result.plan), wall


def _row(domain: str, index: int, n: int, seed: int, limit: float) -> dict[str, Any]:
    dom = get_domain(domain)
    task = parse_task(dom.domain_pddl, dom.generate(n, seed, index).problem_pddl)
    row: dict[str, Any] = {}
    for name, (dec, spec) in CONFIGS.items():
        row[f"{name}_sg"], row[f"{name}_dec_s"] = _decompose(dec, task)
        row[f"{name}_len"], row[f"{name}_s"] = _solve(spec, task, limit)
    return row


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    return f"{value:.2f}" if isinstance(value, float) else str(value)


def _median(rows: list[dict[str, Any]], key: str) -> Any:
    values = [r[key] for r in rows if r[key] is not None]
    return statistics.median(values) if values else None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--problems", type=int, default=3)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--domains", default=",".join(DOMAINS))
    args = ap.parse_args()
    keys = [f"{name}_{what}" for what in ("sg", "dec_s", "s", "len") for name in CONFIGS]
    print(f"n = {args.n}, seed {args.seed}, {args.problems} problems per domain")
    print(f"{'domain':16} {'i':>3} " + " ".join(f"{k:>11}" for k in keys))
    for domain in args.domains.split(","):
        rows = []
        for index in range(args.problems):
            row = _row(domain, index, args.n, args.seed, args.time_limit)
            rows.append(row)
            print(f"{domain:16} {index:>3} " + " ".join(f"{_fmt(row[k]):>11}" for k in keys))
        medians = " ".join(f"{_fmt(_median(rows, k)):>11}" for k in keys)
        print(f"{domain:16} {'med':>3} {medians}", flush=True)


if __name__ == "__main__":
    main()
