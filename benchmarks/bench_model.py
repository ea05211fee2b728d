"""Speed of the grounded model: applicable+apply per action, and plan validation.

Prints, for 4-operator blocksworld with 10 and 50 blocks:
- the time per ``applicable(state)`` + ``apply(state)`` pair, replaying a 100,000-step random
  walk (the walk itself is generated first with the successor generator, untimed);
- the time to validate a 1,000-step plan (parsing excluded), cold (a fresh task: every
  distinct action is ground on first use) and warm (ground actions memoised).

Usage: python benchmarks/bench_model.py [--steps 100000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import random
import sys
import time

from nsplan.domains import get_domain
from nsplan.model import Plan, PlanStep, validate
from nsplan.pddl import parse_task


def blocks_task(n: int) -> tuple[str, str]:
    """Return the domain and a random n-block problem of the classic IPC-2000 blocksworld."""
    domain = get_domain("blocksworld")
    return domain.domain_pddl, domain.generate(n, seed=n).problem_pddl


def random_walk(task, steps: int, seed: int):  # type: ignore[no-untyped-def]
    rng = random.Random(seed)
    gen = task.successor_generator()
    state = task.init
    walk = []
    for _ in range(steps):
        action = rng.choice(gen.applicable(state))
        walk.append(action)
        state = action.apply(state)
    return walk


def bench_apply(n: int, steps: int, repeat: int) -> float:
    task = parse_task(*blocks_task(n))
    walk = random_walk(task, steps, seed=1)
    best = float("inf")
    for _ in range(repeat):
        state = task.init
        t0 = time.perf_counter()
        for action in walk:
            if action.applicable(state):
                state = action.apply(state)
        best = min(best, time.perf_counter() - t0)
    return best / steps * 1e6


def bench_validate(n: int, length: int, repeat: int) -> tuple[float, float]:
    domain, problem = blocks_task(n)
    task = parse_task(domain, problem)
    plan = Plan(tuple(PlanStep(a.name, a.args) for a in random_walk(task, length, seed=2)))
    cold = warm = float("inf")
    for _ in range(repeat):
        fresh = parse_task(domain, problem)
        t0 = time.perf_counter()
        report = validate(fresh, plan)
        cold = min(cold, time.perf_counter() - t0)
        t0 = time.perf_counter()
        validate(fresh, plan)
        warm = min(warm, time.perf_counter() - t0)
        assert report.steps_applied == length, report.describe()
    return cold * 1e3, warm * 1e3


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    print(f"python {sys.version.split()[0]}, best of {args.repeat}")
    for n in (10, 50):
        us = bench_apply(n, args.steps, args.repeat)
        print(
            f"blocksworld {n:>2} blocks: applicable+apply {us:.2f} us/action "
            f"({args.steps} random-walk steps)"
        )
    for n in (10, 50):
        cold, warm = bench_validate(n, 1000, args.repeat)
        print(
            f"blocksworld {n:>2} blocks: validate 1000-step plan {cold:.1f} ms cold, "
            f"{warm:.1f} ms warm (parsing excluded)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
