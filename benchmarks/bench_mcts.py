"""Figures of the MCTS LLM planner: search speed, and what the embedded model's samples give.

Run (speed only, a second)::

    PYTHONPATH=src .venv/bin/python benchmarks/bench_mcts.py --speed-only

and with the embedded model (a few minutes on a busy 2-core machine)::

    PYTHONPATH=src .venv/bin/python benchmarks/bench_mcts.py --ns 3 --sizes 2 3

1. Speed: parse 5 sampled plans of 30 steps (token log-probabilities included), build the
   state tree and run MCTS on it until it returns the goal path; model time excluded. The
   samples come from a real Blocksworld-new task: one follows the witness plan to the
   sub-goal at depth 30, the others leave it at random points with random applicable (and
   sometimes inapplicable) actions.
2. Model: for each paper domain and size, the first ``--segment`` witness steps of a
   generated problem make a sub-problem (an agenda-like split: the subgoal is what those
   steps achieve); the embedded model samples ``--ns`` plans with and without the plan
   grammar. Printed: the share of checked sampled actions that were applicable, and how
   many sub-problems pure MCTS solved (no fallback; every plan validated). ``--whole``
   gives the model the whole problem instead (the paper's no-decomposition ablation).
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

from nsplan.domains import get_domain
from nsplan.llm import Completion, FinishReason, Sample, Token, Usage, make_model
from nsplan.mcts import (
    CONSTRAIN_MODES,
    MCTSPlanner,
    PlanExample,
    build_tree,
    mcts_search,
    parse_samples,
)
from nsplan.model import Literal, Plan, Task, validate
from nsplan.pddl import parse_task
from nsplan.planners import Budget

DOMAINS = ("blocksworld-new", "gripper-new", "barman-new")


def generated(domain: str, n: int, seed: int = 0, index: int = 0) -> tuple[Task, Plan]:
    """Return a generated problem and its validated witness plan."""
    d = get_domain(domain)
    problem = d.generate(n=n, seed=seed, index=index)
    task = parse_task(d.domain_pddl, problem.problem_pddl)
    plan = Plan.of(d.witness(problem))
    if not validate(task, plan).valid:
        raise RuntimeError(f"witness of {problem.name} does not validate")
    return task, plan


def segment(task: Task, plan: Plan, start: int, length: int) -> tuple[Task, Plan]:
    """Return the sub-problem that ``plan.steps[start:start+length]`` solves."""
    state = task.init
    for step in plan.steps[:start]:
        state = task.ground(step.name, step.args).apply(state)
    first = state
    steps = plan.steps[start : start + length]
    for step in steps:
        state = task.ground(step.name, step.args).apply(state)
    goal = tuple(Literal(a) for a in sorted(state - first))
    return task.with_problem(init=first, goal=goal, name=f"{task.name}-seg{start}"), Plan(steps)


def _sample(index: int, lines: list[str], rng: random.Random) -> Sample:
    text = "\n".join(lines)
    pieces, pos = [], 0
    while pos < len(text):  # tokens of 1..4 characters, like a real tokenizer's pieces
        size = rng.randint(1, 4)
        pieces.append(Token(text[pos : pos + size], -rng.random(), pos))
        pos += size
    return Sample(index, text, tuple(pieces), FinishReason.STOP)


def speed(repeats: int) -> None:
    """Time parse + tree + search for 5 sampled plans of 30 steps."""
    task, plan = generated("blocksworld-new", 5)
    sub, seg = segment(task, plan, 0, 30)
    rng = random.Random(0)
    actions = sub.ground_all()
    samples = [_sample(0, [str(s) for s in seg.steps], rng)]
    for k in range(1, 5):
        lines, state = [], sub.init
        leave = rng.randint(3, 25)
        for i in range(30):
            if i < leave:
                act = sub.ground(seg.steps[i].name, seg.steps[i].args)
            elif rng.random() < 0.05:
                act = rng.choice(actions)  # maybe inapplicable: prunes the rest
            else:
                act = rng.choice([a for a in actions if a.applicable(state)])
            lines.append(str(act))
            if act.applicable(state):
                state = act.apply_unchecked(state)
        samples.append(_sample(k, lines, rng))
    completion = Completion(tuple(samples), Usage(), "synthetic")
    times: dict[str, list[float]] = {"parse": [], "tree": [], "search": [], "total": [], "cpu": []}
    tree = None
    result = None
    for r in range(repeats):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        plans, _ = parse_samples(sub, completion)
        t1 = time.perf_counter()
        # A new Task value per run, sharing single-action groundings as sub-problems do.
        tree = build_tree(sub.with_problem(), plans)
        t2 = time.perf_counter()
        result = mcts_search(tree, random.Random(r), iterations=1000)
        t3 = time.perf_counter()
        cpu = time.thread_time() - c0
        parts = (t1 - t0, t2 - t1, t3 - t2, t3 - t0, cpu)
        for key, value in zip(times, parts, strict=True):
            value_ms = value * 1000
            times[key].append(value_ms)
    assert tree is not None and result is not None
    print(
        f"speed: ns=5 plans x 30 steps -> {len(tree.nodes)} nodes, {len(tree.dropped)} dropped; "
        f"MCTS {result.outcome.value} after {result.iterations} iterations"
    )
    print("  (wall-clock per stage and in total; cpu = the thread's CPU time for all three)")
    for key, values in times.items():
        print(
            f"  {key:6} median {statistics.median(values):7.2f} ms   "
            f"max {max(values):7.2f} ms   ({repeats} runs)"
        )


def with_model(
    spec: str,
    sizes: list[int],
    ns: int,
    seg_len: int,
    max_tokens: int,
    modes: list[str],
    whole: bool = False,
) -> None:
    """Print applicable share and pure-MCTS success per domain, size and constraint."""
    model = make_model(spec)
    what = "the whole problem (no decomposition)" if whole else f"first {seg_len} witness steps"
    print(f"model: {spec}; ns={ns}; sub-problem = {what}; max_tokens={max_tokens}")
    print(
        f"{'domain':16} {'n':>2} {'constrain':9} {'applicable':>10} {'checked':>7} "
        f"{'pure':>5} {'nodes':>5} {'llm_s':>6}"
    )
    pooled: dict[tuple[str, str], list[int]] = {}
    for domain in DOMAINS:
        for constrain in modes:
            pooled[(domain, constrain)] = [0, 0, 0, 0]
        task, plan = generated(domain, sizes[0], seed=99)
        sub_ex, seg_ex = segment(task, plan, 0, seg_len)
        examples = [PlanExample(sub_ex.init, sub_ex.goal, seg_ex)]
        for n in sizes:
            task, plan = generated(domain, n)
            sub = task if whole else segment(task, plan, 0, seg_len)[0]
            for constrain in modes:
                planner = MCTSPlanner(
                    model,
                    examples=examples,
                    ns=ns,
                    constrain=constrain,
                    resample_rounds=0,
                    max_tokens=max_tokens,
                )
                result = planner.solve(sub, Budget(600))
                tree = result.details["tree"]
                checked = int(result.stats["checked_actions"])
                pure = result.by_model
                pooled[(domain, constrain)][0] += tree.get("accepted_actions", 0)
                pooled[(domain, constrain)][1] += checked
                pooled[(domain, constrain)][2] += int(pure)
                pooled[(domain, constrain)][3] += 1
                if result.solved:
                    assert result.plan is not None and validate(sub, result.plan).valid
                print(
                    f"{domain:16} {n:2d} {constrain:13} "
                    f"{result.stats['applicable_share'] if checked else float('nan'):10.2f} "
                    f"{checked:7d} {int(pure):5d} {result.stats['tree_nodes']:5d} "
                    f"{result.stats['llm_time_s']:6.1f}",
                    flush=True,
                )
    model.close()
    print("pooled over sizes: applicable = accepted / checked action lines; pure = solved by MCTS")
    for (domain, constrain), (acc, chk, pure, runs) in pooled.items():
        share = f"{acc / chk:.2f}" if chk else "-"
        print(
            f"  {domain:16} {constrain:8} applicable {share:>4} ({acc}/{chk})  pure {pure}/{runs}"
        )


def main() -> None:
    """Parse the options and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--speed-only", action="store_true")
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--llm", default="embedded?threads=1")
    parser.add_argument("--sizes", type=int, nargs="+", default=[2, 3])
    parser.add_argument("--ns", type=int, default=3)
    parser.add_argument("--segment", type=int, default=3)
    parser.add_argument("--max-tokens", type=int, default=64)
    parser.add_argument("--whole", action="store_true", help="whole problems (the ablation)")
    parser.add_argument("--modes", nargs="+", default=["grammar", "none"], choices=CONSTRAIN_MODES)
    args = parser.parse_args()
    speed(args.repeats)
    if not args.speed_only:
        with_model(
            args.llm, args.sizes, args.ns, args.segment, args.max_tokens, args.modes, args.whole
        )


if __name__ == "__main__":
    main()
