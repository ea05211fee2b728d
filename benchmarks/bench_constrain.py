"""Pure MCTS with ``constrain=applicable`` (step-wise sampling) against the default grammar.

Held-out sub-problems: per domain and size, the first ``--problems`` distinct seed-0
problems not among the shipped adapter's training problems (``nsplan.policy.heldout``, by
content), and of each the first ``--subs`` agenda sub-problems (``nsplan.policy.data.
subproblems``) whose content hash is not one the adapter was trained on. Each sub-problem is
given once to the MCTS planner per mode, with the shipped adapter (``embedded``: its prompt,
no in-context examples), one round of ``ns`` samples, no fallback, so success is pure.

Per row: pure success, wall time, model calls (for ``applicable``: step calls, the mean time
of a step with no prefix and of one that continues a prefix, i.e. the prompt cache's
effect), completion tokens, the applicable share of checked lines, and how the step-wise
samples ended. ``--probe`` first reads llama.cpp's own prompt-cache counters (``cache_n``,
``prompt_n``) for one step prompt and its continuation, through the embedded model's HTTP
server.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_constrain.py --sizes 2 3 4 --problems 1 \\
        --subs 1 --max-lines 20 --temperatures 0 0.7 --probe
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import urllib.request
from typing import Any


def _subproblems(domain: str, n: int, problems: int, subs: int) -> list[tuple[str, Any, int]]:
    """Return (label, sub-problem, witness length) of the held-out sub-problems of a size."""
    from nsplan.model import content_hash
    from nsplan.planners import Budget
    from nsplan.policy.data import load_generated, subproblems
    from nsplan.policy.heldout import (
        distinct_heldout,
        shipped_training_hashes,
        shipped_training_subproblem_hashes,
    )

    trained = shipped_training_subproblem_hashes(domain, n)
    out = []
    seen: set[str] = set()
    for index, _ in distinct_heldout(domain, n, problems, shipped_training_hashes()):
        task = load_generated(domain, n, 0, index)
        kept = 0
        for part, (sub, witness) in enumerate(subproblems(task, Budget(time_s=60))):
            digest = content_hash(sub.domain_name, sub.init, sub.goal)
            if digest in trained or digest in seen or kept >= subs:
                continue
            seen.add(digest)
            kept += 1
            out.append((f"i{index}/s{part}", sub, len(witness)))
    return out


def _probe(model: Any, sub: Any) -> str:
    """Read llama.cpp's prompt-cache counters for a step prompt and its one-line continuation."""
    from nsplan.grammars import action_text
    from nsplan.mcts.sampling import plan_prompt

    user = plan_prompt(sub, (), version=model.identity.plan_prompt or "plan_v1")[0].content
    first = action_text(sorted((a for a in sub.ground_all() if a.applicable(sub.init)), key=str)[0])
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    lines = []
    for msgs in (
        [{"role": "user", "content": user}],
        [{"role": "user", "content": user}, {"role": "assistant", "content": first}],
    ):
        body = {"messages": msgs, "max_tokens": 4, "temperature": 0, "cache_prompt": True}
        req = urllib.request.Request(
            model.http_address + "/v1/chat/completions",
            json.dumps(body).encode(),
            {"Authorization": f"Bearer {model.http_api_key}", "Content-Type": "application/json"},
        )
        start = time.perf_counter()
        with opener.open(req, timeout=300) as resp:
            reply = json.loads(resp.read())
        t = reply.get("timings", {})
        lines.append(
            f"  prompt {reply['usage']['prompt_tokens']:4d} tokens: cached {t.get('cache_n')}, "
            f"read {t.get('prompt_n')}, {time.perf_counter() - start:.2f} s"
        )
    return "prompt cache (a step prompt, then it continued by one line):\n" + "\n".join(lines)


def _row(label: str, domain: str, n: int, wlen: int, mode: str, result: Any, secs: float) -> str:
    st, sw = result.stats, result.details.get("stepwise") or {}
    ends = ",".join(f"{k}:{v}" for k, v in (sw.get("ends") or {}).items() if v) or "-"
    first, later = sw.get("first_call_mean_s"), sw.get("later_call_mean_s")
    step_s = (
        f"{first:5.2f}/{later:5.2f}" if first is not None and later is not None else "   -/-   "
    )
    pure = int(bool(result.by_model and result.status.solved))
    return (
        f"{domain:15s} {n:2d} {label:8s} {wlen:2d} {mode:10s} {pure:4d} {secs:7.1f} "
        f"{int(st['llm_calls']):5d} {step_s:11s} {int(st['completion_tokens']):6d} "
        f"{st['applicable_share']:5.2f} {ends}"
    )


def main(argv: list[str]) -> int:
    """Run the comparison and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--domains", nargs="+", default=["blocksworld-new", "gripper-new", "barman-new"]
    )
    parser.add_argument("--sizes", nargs="+", type=int, default=[2, 3])
    parser.add_argument("--problems", type=int, default=1)
    parser.add_argument("--subs", type=int, default=2)
    parser.add_argument("--modes", nargs="+", default=["grammar", "applicable"])
    parser.add_argument("--ns", type=int, default=5)
    parser.add_argument("--temperatures", nargs="+", type=float, default=[0.0])
    parser.add_argument("--max-lines", type=int, default=12)
    parser.add_argument("--time-limit", type=float, default=120.0)
    parser.add_argument("--llm", default="embedded?threads=1")
    parser.add_argument("--probe", action="store_true")
    args = parser.parse_args(argv)

    from nsplan.llm import make_model

    model = make_model(args.llm)
    subs = [
        (d, n, *s)
        for d in args.domains
        for n in args.sizes
        for s in _subproblems(d, n, args.problems, args.subs)
    ]
    if args.probe and subs:
        print(_probe(model, subs[0][3]), flush=True)
    for temperature in args.temperatures:
        _table(args, model, subs, temperature)
    return 0


def _table(args: argparse.Namespace, model: Any, subs: list[Any], temperature: float) -> None:
    """Print one temperature's table: every sub-problem under every mode, then the totals."""
    from nsplan.mcts import MCTSPlanner
    from nsplan.planners import Budget

    print(
        f"model: {args.llm} (adapter prompt {model.identity.plan_prompt}); ns={args.ns} "
        f"T={temperature} max_lines={args.max_lines}; one round, no fallback"
    )
    print(
        "domain           n sub      wl mode       pure  time_s calls first/later"
        "_s tokens  appl ends"
    )
    totals: dict[str, list[float]] = {m: [0, 0, 0.0] for m in args.modes}
    for domain, n, label, sub, wlen in subs:
        for mode in args.modes:
            planner = MCTSPlanner(
                model,
                examples=(),
                ns=args.ns,
                temperature=temperature,
                constrain=mode,
                max_lines=args.max_lines,
                seed=0,
            )
            start = time.perf_counter()
            result = planner.solve(sub, Budget(time_s=args.time_limit))
            secs = time.perf_counter() - start
            print(_row(label, domain, n, wlen, mode, result, secs), flush=True)
            t = totals[mode]
            t[0] += 1
            t[1] += int(bool(result.by_model and result.status.solved))
            t[2] += secs
    for mode, (count, solved, secs) in totals.items():
        print(f"  {mode:10s} pure {int(solved)}/{int(count)}  time {secs:7.1f} s in all")


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
