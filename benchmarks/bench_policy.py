"""The offline policy against the base model, on distinct held-out problems of seed 0.

Held out by content: per domain and size, the first ``--problems`` problems of seed 0 (the
sweep's) whose ``problem_hash`` is new and is not one of the shipped adapter's training
problems (``nsplan.policy.heldout``: regenerated from its recipe); seed numbers alone do
not separate them (Blocksworld-new at n = 2 has two problems in all, both trained on). At
the sub-problem level, sub-problems the shipped adapter was trained on (same content hash)
are skipped as well. Every record carries its problem's hash (and a sub-problem's its own);
a ``selection`` record per domain and size says how many held-out problems there were among
the first ``--scan`` indices, so a short size shows as short.

Two levels, both with the embedded SmolLM2 and Fast Downward nowhere in the loop:

- ``sub``: the sub-problems the pipeline hands its subgoal planner (goal agenda, states
  reached along shortest sub-plans; ``nsplan.policy.data.subproblems``), each given once to
  the MCTS planner with one round of ``ns`` samples and no fallback. Per sub-problem: the
  share of sampled actions that were applicable (``applicable_share``: accepted / checked
  by the state tree), whether the tree holds a goal node, and pure MCTS success.
- ``problem``: whole problems through the methods, every fallback off, so success is pure:
  ``mcts`` with the goal agenda (``agenda``), ``mcts`` with the paper's LLM decomposer
  (``llm``), ``mcts-nodecomp`` (``nodecomp``) and the CoT planner (``cot``); plus the LLM
  decomposer alone (``decompose``: its answer usable, with more than one subgoal).

Configurations: ``base-none`` (adapter off, no grammar), ``base-grammar`` (adapter off, plan
grammar), ``tuned`` (the shipped adapter, plan grammar), ``tuned-none`` (adapter, no grammar),
``v1`` and ``v2`` (each adapter by name, plan grammar) and ``v2-applicable`` (v2 with
``constrain=applicable``: each line sampled among the applicable actions, beyond the paper).
Results are JSON lines appended to ``--out`` (a rerun skips what is there); ``--summary``
prints the Markdown tables the README shows (``policy_summary.py``).

    python benchmarks/bench_policy.py --level sub --configs base-grammar,tuned --sizes 2,4,6 \\
        --out benchmarks/results/policy-sub-heldout.jsonl
    python benchmarks/bench_policy.py --level problem --configs tuned --methods agenda \\
        --sizes 2-6 --problems 3 --out benchmarks/results/policy-problem-heldout.jsonl
    python benchmarks/bench_policy.py --summary benchmarks/results/policy-*-heldout.jsonl
    python benchmarks/bench_policy.py --summary benchmarks/results/policy-problem.jsonl --recheck
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

CONFIGS = {
    "base-none": ("embedded?adapter=none", "none"),
    "base-grammar": ("embedded?adapter=none", "grammar"),
    "tuned": ("embedded", "grammar"),
    "tuned-none": ("embedded", "none"),
    "v1": ("embedded?adapter=smollm2-plan-v1", "grammar"),
    "v2": ("embedded?adapter=smollm2-plan-v2", "grammar"),
    # beyond the paper: every sampled line restricted to the actions applicable so far
    "v2-applicable": ("embedded?adapter=smollm2-plan-v2", "applicable"),
    # and no end of the plan before its subgoal holds
    "v2-to-goal": ("embedded?adapter=smollm2-plan-v2", "applicable-to-goal"),
}
METHODS = {
    "agenda": "mcts:decomposer=agenda,fallback=none",
    "landmarks": "mcts:decomposer=landmarks,fallback=none",
    "llm": "mcts:decomposer=llm,fallback=none",
    "nodecomp": "mcts-nodecomp:fallback=none",
    "cot": "cot",
}
DOMAINS = ("blocksworld-new", "gripper-new", "barman-new")
#: The MCTS settings the README's evaluation runs, named because the methods' defaults are
#: now the paper's (temperature 0, no re-sampling, no re-split, no elimination): these were
#: the defaults when the first figures were measured, so old and new figures compare.
NSPLAN_MCTS = "temperature=0.7,resample_rounds=1,max_depth=2,eliminate=true"


def _done(path: Path) -> set[str]:
    if not path.exists():
        return set()
    keys = set()
    for line in path.read_text().splitlines():
        try:
            keys.add(json.loads(line)["key"])
        except (ValueError, KeyError):
            continue  # a torn last line is redone
    return keys


def _append(path: Path, record: dict[str, Any]) -> None:
    with path.open("a") as fh:
        fh.write(json.dumps(record, sort_keys=True) + "\n")
        fh.flush()


def _selected(args: argparse.Namespace, domain: str, n: int) -> list[tuple[int, str]]:
    """Pick this size's distinct held-out problems and record how many there were."""
    from nsplan.policy.heldout import distinct_heldout

    exclude = args.trained | args.trained_contents  # a problem can equal a trained sub-problem
    picked = distinct_heldout(domain, n, args.problems, exclude, scan=args.scan)
    key = f"selection/{domain}/{n}/{args.problems}/{args.scan}"
    if key not in _done(args.out):
        record = {
            "key": key,
            "level": "selection",
            "domain": domain,
            "n": n,
            "wanted": args.problems,
            "scanned": args.scan,
            "found": len(picked),
            "indices": [i for i, _ in picked],
            "problem_hashes": [h for _, h in picked],
        }
        _append(args.out, record)
    if len(picked) < args.problems:
        print(
            f"{domain} n={n}: only {len(picked)} distinct held-out problem(s) among the "
            f"first {args.scan} indices of seed 0",
            file=sys.stderr,
            flush=True,
        )
    return picked


def _trained_subs(args: argparse.Namespace, domain: str, n: int) -> frozenset[str]:
    from nsplan.policy.heldout import shipped_training_subproblem_hashes

    return shipped_training_subproblem_hashes(domain, n) | args.trained_contents


def _model(config: str, threads: int) -> Any:
    from nsplan.llm import make_model

    spec, _ = CONFIGS[config]
    sep = "&" if "?" in spec else "?"
    return make_model(f"{spec}{sep}threads={threads}")


def run_sub(args: argparse.Namespace, config: str) -> None:
    from nsplan.mcts import MCTSPlanner, planning_examples
    from nsplan.model import content_hash
    from nsplan.planners import Budget
    from nsplan.policy.data import load_generated, subproblems

    model = _model(config, args.threads)
    constrain = CONFIGS[config][1]
    done = _done(args.out)
    for domain in args.domains:
        for n in args.sizes:
            trained_subs = _trained_subs(args, domain, n)
            seen: set[str] = set()
            for index, digest in _selected(args, domain, n):
                task = load_generated(domain, n, 0, index)
                subs = []  # the first --max-subs sub-problems not trained on, each once
                for sub, witness in subproblems(task, Budget(time_s=60), args.subgoals):
                    sub_digest = content_hash(sub.domain_name, sub.init, sub.goal)
                    if sub_digest not in trained_subs and sub_digest not in seen:
                        seen.add(sub_digest)
                        subs.append((sub, witness, sub_digest))
                for part, (sub, witness, sub_digest) in enumerate(subs[: args.max_subs]):
                    mode = "" if args.subgoals == "agenda" else f"{args.subgoals}/"
                    key = f"sub/{mode}{config}/{domain}/{n}/{index}/{part}"
                    if key in done:
                        continue
                    planner = MCTSPlanner(
                        model,
                        examples=planning_examples(task, 3, 0),
                        ns=args.ns,
                        constrain=constrain,
                        resample_rounds=0,
                        temperature=args.temperature,
                        fallback=None,
                        seed=0,
                    )
                    start = time.perf_counter()
                    result = planner.solve(sub, Budget(time_s=args.time_limit))
                    tree = result.details.get("tree") or {}
                    record = {
                        "key": key,
                        "level": "sub",
                        "config": config,
                        "domain": domain,
                        "n": n,
                        "index": index,
                        "problem_hash": digest,
                        "sub_hash": sub_digest,
                        "part": part,
                        "subgoals": args.subgoals,
                        "temperature": args.temperature,
                        "witness_length": len(witness),
                        "applicable_share": result.stats.get("applicable_share", 0.0),
                        "checked": result.stats.get("checked_actions", 0),
                        "tree_solution": bool(tree.get("goal_nodes")),
                        "pure": result.by_model and result.status.solved,
                        "plan_length": len(result.plan) if result.plan is not None else None,
                        "completion_tokens": result.stats.get("completion_tokens", 0),
                        "time_s": round(time.perf_counter() - start, 2),
                    }
                    _append(args.out, record)
                    print(json.dumps(record), flush=True)


def run_problem(args: argparse.Namespace, config: str) -> None:
    from nsplan.decomposition.llm import LLMDecomposer
    from nsplan.pipeline.methods import make_method
    from nsplan.planners import Budget
    from nsplan.policy.data import load_generated

    model = _model(config, args.threads)
    constrain = CONFIGS[config][1]
    done = _done(args.out)
    for method in args.methods:
        for domain in args.domains:
            for n in args.sizes:
                for index, digest in _selected(args, domain, n):
                    key = f"problem/{config}/{method}/{domain}/{n}/{index}"
                    if key in done:
                        continue
                    task = load_generated(domain, n, 0, index)
                    start = time.perf_counter()
                    budget = Budget(time_s=args.time_limit)
                    record: dict[str, Any] = {
                        "key": key,
                        "level": "problem",
                        "config": config,
                        "method": method,
                        "domain": domain,
                        "n": n,
                        "index": index,
                        "problem_hash": digest,
                    }
                    if method == "decompose":
                        dec = LLMDecomposer(model, constrain=constrain == "grammar").decompose(
                            task, task.init, task.goal, budget
                        )
                        record["pure"] = bool(dec.ok and len(dec.subgoals) > 1)
                        record["subgoals"] = len(dec.subgoals)
                    else:
                        spec = METHODS[method]
                        if method == "cot":
                            spec += f":grammar={'true' if constrain == 'grammar' else 'false'}"
                        else:
                            spec += f",constrain={constrain}{args.mcts_extra}"
                        record["spec"] = spec
                        planner = make_method(spec, model=model, seed=0)
                        result = planner.solve(task, budget)
                        record["pure"] = result.status.solved
                        record["status"] = result.status.value
                        record["plan_length"] = len(result.plan) if result.plan else None
                    record["time_s"] = round(time.perf_counter() - start, 2)
                    _append(args.out, record)
                    print(json.dumps(record), flush=True)


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--level", choices=("sub", "problem"), default="sub")
    p.add_argument("--configs", default="base-none,base-grammar,tuned")
    p.add_argument("--methods", default="agenda,llm,nodecomp,cot,decompose")
    p.add_argument("--domains", default=",".join(DOMAINS))
    p.add_argument("--sizes", default="2-6")
    p.add_argument("--problems", type=int, default=1, help="held-out problems per size")
    p.add_argument("--scan", type=int, default=200, help="seed-0 indices to look through")
    p.add_argument("--max-subs", type=int, default=4, help="sub-problems per problem")
    p.add_argument(
        "--subgoals",
        choices=("agenda", "landmarks", "literal"),
        default="agenda",
        help="sub level: the decomposer that hands out the sub-problems",
    )
    p.add_argument("--ns", type=int, default=5)
    p.add_argument("--temperature", type=float, default=0.7, help="sub level: sampling")
    p.add_argument("--time-limit", type=float, default=300.0)
    p.add_argument(
        "--mcts",
        default=NSPLAN_MCTS,
        metavar="K=V,...",
        help=f"MCTS method parameters (default {NSPLAN_MCTS}; '' for the method's defaults)",
    )
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("benchmarks/results/policy.jsonl"))
    p.add_argument(
        "--summary",
        nargs="*",
        type=Path,
        metavar="FILE",
        help="print the tables of these results files (default: --out) and stop",
    )
    p.add_argument("--parts", type=int, help="summary: only the first N sub-problems each")
    p.add_argument(
        "--recheck",
        action="store_true",
        help="summary: hash old problem rows, drop those the shipped adapter was trained on",
    )
    args = p.parse_args(argv)
    # The sibling module, however this script is run (as a file, with -m, or loaded by path).
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from policy_summary import summary

    if args.summary is not None:
        from nsplan.policy.heldout import shipped_training_hashes

        trained = shipped_training_hashes() if args.recheck else None
        print(summary(args.summary or [args.out], args.parts, trained))
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.domains = args.domains.split(",")
    from nsplan.bench.config import parse_n_range

    args.sizes = parse_n_range(args.sizes, "--sizes")
    args.methods = args.methods.split(",")
    args.mcts_extra = f",{args.mcts}" if args.mcts else ""
    from nsplan.policy.heldout import all_shipped_training_hashes

    args.trained, args.trained_contents = all_shipped_training_hashes()
    for config in args.configs.split(","):
        (run_sub if args.level == "sub" else run_problem)(args, config)
    print(summary([args.out]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
