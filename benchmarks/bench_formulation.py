"""Measure the formulation stage and the CoT baseline with a model, with and without grammars.

For each paper domain and size, a few generated problems are formulated from their scene and
goal texts (``formulate``) and solved by the CoT baseline (``CoTPlanner``), once with the
grammar constraint and once without. Printed per domain and mode:

- formulation: how many answers (over all rounds) contain a problem that parses as PDDL
  (``parse``), how many check against the domain (``check``), how many problems the stage
  formulated within its repair rounds (``ok``), how many are exactly the generator's problem
  up to object renaming (``exact``) and the mean init/goal recall;
- cot: how many answers hold action lines (``parse``), how many of those steps all name real
  actions and objects (``ground``), how many plans are valid (``valid``).

``--oracle`` replaces the model by a scripted one that answers the generator's own problem
PDDL: it checks the stage's logic end to end (parsing, checking, scoring), it is not a model
result. Model answers are cached in ``--cache`` so an interrupted run resumes for free.
``max_tokens`` of a formulation call is the true problem's length in characters over 2.5
(room for the right answer; PDDL runs at about 3 characters a token with this tokenizer).

    python benchmarks/bench_formulation.py --per 1 --ns 2 --repair 1
    python benchmarks/bench_formulation.py --oracle --per 3 --ns 2 3
    python benchmarks/bench_formulation.py --heldout --per 3 --ns 2 4 6 --stages formulation

``--heldout`` picks problems by content instead of by seed (see ``_problems``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from nsplan.baselines import CoTPlanner
from nsplan.domains import get_domain
from nsplan.errors import GroundingError
from nsplan.formulation import formulate, formulation_accuracy
from nsplan.formulation.formulate import extract_problem
from nsplan.llm import (
    CachedModel,
    Completion,
    LanguageModel,
    LLMCache,
    LLMRequest,
    ModelIdentity,
    ModelInfo,
    make_model,
)
from nsplan.llm.types import FinishReason, Sample, Usage
from nsplan.pddl import parse_task
from nsplan.planners import Budget

PAPER = ("blocksworld-new", "gripper-new", "barman-new")


class _Oracle:
    """Answers every request with one fixed text (the true problem): a logic check only."""

    def __init__(self, text: str) -> None:
        self.text = text

    @property
    def identity(self) -> ModelIdentity:
        return ModelIdentity("oracle", "true-problem")

    def info(self) -> ModelInfo:
        return ModelInfo("oracle", "true-problem", None, False, False)

    def close(self) -> None:
        pass

    def complete(self, request: LLMRequest) -> Completion:
        s = Sample(0, self.text, (), FinishReason.STOP, Usage())
        return Completion((s,), Usage(), "oracle")


def _parses(answer: str) -> bool:
    text, _ = extract_problem(answer)
    if text is None:
        return False
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # test code
    from pddl_reference import parse_problem_text

    try:
        parse_problem_text(text)
    except Exception:  # noqa: BLE001 - any failure means "does not parse"
        return False
    return True


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Run the sweep and return per-(domain, mode, stage) counts."""
    base: LanguageModel | None = None
    if not args.oracle:
        base = CachedModel(make_model(args.llm), LLMCache(args.cache))
    rows: dict[str, dict[str, Any]] = {}
    exclude = _trained() if args.heldout else frozenset[str]()
    for domain in args.domains:
        dom = get_domain(domain)
        for n in args.ns:
            for seed, index in _problems(args, domain, n, exclude):
                p = dom.generate(n=n, seed=seed, index=index)
                truth = parse_task(dom.domain_pddl, p.problem_pddl)
                for constrain in (True, False):
                    mode = "grammar" if constrain else "free"
                    model: LanguageModel = base if base is not None else _Oracle(p.problem_pddl)
                    if "formulation" in args.stages:
                        r = rows.setdefault(f"{domain} formulation {mode}", _zero())
                        t = time.perf_counter()
                        res = formulate(
                            dom.domain_pddl,
                            p.scene_text,
                            p.goal_text,
                            model,
                            repair_rounds=args.repair,
                            constrain=constrain,
                            max_tokens=int(len(p.problem_pddl) / 2.5),
                        )
                        score = formulation_accuracy(res.task, truth)
                        answers = [a for a in res.attempts if a.kind == "problem"]
                        r["problems"] += 1
                        r["answers"] += len(answers)
                        r["parse"] += sum(_parses(a.answer) for a in answers)
                        r["check"] += sum(a.error is None for a in answers)
                        r["ok"] += res.ok
                        r["exact"] += score.exact
                        r["init_recall"] += score.init_recall
                        r["goal_recall"] += score.goal_recall
                        r["tokens"] += sum(a.completion_tokens for a in answers)
                        r["time_s"] += time.perf_counter() - t
                        r["errors"].append(res.errors[:1])
                        print(
                            f"{p.name} formulation {mode}: ok={res.ok} rounds={res.rounds} "
                            f"errors={[e[:70] for e in res.errors]}",
                            file=sys.stderr,
                            flush=True,
                        )
                    if "cot" in args.stages and not args.oracle:
                        r = rows.setdefault(f"{domain} cot {mode}", _zero())
                        t = time.perf_counter()
                        planner = CoTPlanner(
                            model,
                            n_examples=args.cot_examples,
                            constrain=constrain,
                            max_tokens=args.cot_tokens,
                            think_lines=2,
                        )
                        res2 = planner.solve(truth, Budget(time_s=600))
                        steps = res2.details.get("parsed_actions", [])
                        r["problems"] += 1
                        r["answers"] += 1
                        r["parse"] += bool(steps)
                        r["check"] += bool(steps) and _grounds(truth, steps)
                        r["ok"] += res2.solved
                        r["tokens"] += int(res2.stats["completion_tokens"])
                        r["time_s"] += time.perf_counter() - t
                        r["errors"].append([str(res2.details.get("failure_reason", ""))[:80]])
                        print(
                            f"{p.name} cot {mode}: {res2.status.value} "
                            f"{str(res2.details.get('failure_reason', ''))[:70]}",
                            file=sys.stderr,
                            flush=True,
                        )
    return rows


def _trained() -> frozenset[str]:
    """Return the hashes of every problem and sub-problem a shipped adapter trained on."""
    from nsplan.policy.heldout import all_shipped_training_hashes

    problems, contents = all_shipped_training_hashes()
    return problems | contents


def _problems(
    args: argparse.Namespace, domain: str, n: int, exclude: frozenset[str]
) -> list[tuple[int, int]]:
    """Return the (seed, index) pairs to run: ``--per`` of ``--seed``, or held out by content.

    ``--heldout``: the first ``--per`` seed-0 problems of distinct content that no shipped
    adapter trained on (``nsplan.policy.heldout.distinct_heldout``); how many there were is
    printed, since a small size may have fewer.
    """
    if not args.heldout:
        return [(args.seed, index) for index in range(args.per)]
    from nsplan.policy.heldout import EVAL_SEED, distinct_heldout

    picked = distinct_heldout(domain, n, args.per, exclude)
    print(
        f"{domain} n={n}: {len(picked)} distinct held-out problem(s) "
        f"(indices {[i for i, _ in picked]}, hashes {[h for _, h in picked]})",
        file=sys.stderr,
        flush=True,
    )
    return [(EVAL_SEED, index) for index, _ in picked]


def _grounds(task: Any, steps: Sequence[str]) -> bool:
    from nsplan.model import Plan

    try:
        for s in Plan.of(steps):
            task.ground(s.name, s.args)
    except GroundingError:
        return False
    return True


def _zero() -> dict[str, Any]:
    return {
        "problems": 0,
        "answers": 0,
        "parse": 0,
        "check": 0,
        "ok": 0,
        "exact": 0,
        "init_recall": 0.0,
        "goal_recall": 0.0,
        "tokens": 0,
        "time_s": 0.0,
        "errors": [],
    }


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--llm", default="embedded")
    ap.add_argument("--oracle", action="store_true", help="scripted true answers (logic check)")
    ap.add_argument("--domains", nargs="+", default=list(PAPER))
    ap.add_argument("--ns", nargs="+", type=int, default=[2, 3])
    ap.add_argument("--per", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--heldout",
        action="store_true",
        help="seed-0 problems of distinct content no shipped adapter trained on (not --seed)",
    )
    ap.add_argument("--repair", type=int, default=2)
    ap.add_argument("--stages", nargs="+", default=["formulation", "cot"])
    ap.add_argument("--cot-examples", type=int, default=1)
    ap.add_argument("--cot-tokens", type=int, default=200)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/nsplan-bench-formulation.sqlite3"))
    ap.add_argument("--json", type=Path, help="also write the rows here")
    args = ap.parse_args(argv)
    rows = run(args)
    print(
        "| domain / stage / mode | problems | answers | parse | check | ok | exact | "
        "init recall | goal recall | tokens | time s |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for key, r in rows.items():
        k = max(r["problems"], 1)
        cot = " cot " in key
        print(
            f"| {key} | {r['problems']} | {r['answers']} | {r['parse']}/{r['answers']} | "
            f"{r['check']}/{r['answers']} | {r['ok']}/{r['problems']} | "
            + (
                "- | - | - | "
                if cot
                else f"{r['exact']}/{r['problems']} | "
                f"{r['init_recall'] / k:.2f} | {r['goal_recall'] / k:.2f} | "
            )
            + f"{r['tokens']} | {r['time_s']:.0f} |"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
