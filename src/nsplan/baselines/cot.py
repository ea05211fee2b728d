"""The CoT baseline: few-shot chain-of-thought, the model writes the whole plan, we validate it.

The prompt holds the domain, two or three worked examples (a problem, a step-by-step
reasoning, its plan) and the problem; the model reasons and writes the plan after ``Plan:``.
Its answer is read leniently (every ``(name arg ...)`` line after ``Plan:``, or anywhere if
there is no ``Plan:``) and checked with ``nsplan.model.validate``: the planner succeeds only if
the plan is valid. Nothing is repaired or searched: that is what makes it the baseline.

The worked examples of the benchmark domains ship as package data
(``examples/<domain>/cot-<i>.json``): small generated problems solved optimally by the
in-process breadth-first search, with the reasoning written mechanically from the plan
(which facts each step makes true, which goal facts are done) by ``build_cot_example``, so
that every claim in an example is true. A user's domain has no shipped examples; pass some
(``build_cot_example`` over your own solved problems) or the prompt is zero-shot.

Reading of "grammar-constrained" (``constrain=True``, backends that honour grammars): the
answer is up to ``think_lines`` free lines of reasoning (no parentheses, so the reasoning
cannot smuggle in actions), then ``Plan:``, then one to ``max_lines`` action lines over the
task's action schemas with arguments of the right types. The model keeps room to think but
the plan part always parses; whether it is valid is still up to the model.

The model call cannot be interrupted: ``budget.time_s`` is compared after the call and an
over-budget answer is still validated and reported, with ``details["over_budget"]``.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from nsplan.errors import ConfigError, ContextOverflowError
from nsplan.grammars.plan import plan_grammar
from nsplan.llm import request_key
from nsplan.llm.accounting import UsageLedger
from nsplan.llm.backend import LanguageModel
from nsplan.llm.types import ChatMessage, Fallback, LLMRequest
from nsplan.model.atoms import atom_str
from nsplan.model.plan import Plan, PlanStep
from nsplan.model.task import Task
from nsplan.model.validate import validate
from nsplan.planners.base import Budget, PlanResult, Status, UsageMark
from nsplan.prompts import example_text, load_prompt, without_comments

__all__ = ["CoTExample", "CoTPlanner", "build_cot_example", "cot_plan_grammar", "load_cot_examples"]

STAGE = "cot"
_ACTION_LINE = re.compile(
    r"\(\s*([a-z][a-z0-9_-]*)((?:\s+[a-z0-9][a-z0-9_-]*)*)\s*\)", re.IGNORECASE
)
_PLAN_MARK = re.compile(r"^\s*plan\s*:", re.IGNORECASE | re.MULTILINE)


@dataclass(frozen=True, slots=True)
class CoTExample:
    """A worked example: a problem, a step-by-step reasoning and its (valid) plan."""

    domain: str
    problem_pddl: str
    reasoning: str
    plan: tuple[str, ...]
    source: str = ""

    def to_record(self) -> dict[str, Any]:
        """Return a JSON-able form (also the shipped file format)."""
        return {
            "domain": self.domain,
            "problem_pddl": self.problem_pddl,
            "reasoning": self.reasoning,
            "plan": list(self.plan),
            "source": self.source,
        }

    @classmethod
    def from_record(cls, data: Any, source: str = "") -> CoTExample:
        """Rebuild from ``to_record`` output; raises ConfigError if it is not that shape."""
        try:
            return cls(
                domain=str(data["domain"]),
                problem_pddl=str(data["problem_pddl"]),
                reasoning=str(data["reasoning"]),
                plan=tuple(str(s) for s in data["plan"]),
                source=str(data.get("source", "")) or source,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"not a CoT example ({source}): {exc}") from exc


def build_cot_example(task: Task, plan: Plan, source: str = "") -> CoTExample:
    """Write the reasoning of a solved problem from its plan: true by construction.

    Raises ConfigError if the plan is not valid for the task (an example must not lie).
    """
    report = validate(task, plan)
    if not report.valid:
        raise ConfigError(f"a CoT example needs a valid plan: {report.describe()}")
    goal = " ".join(str(g) for g in task.goal)
    unmet = " ".join(str(g) for g in task.unmet_goals(task.init))
    lines = [f"The goal is {goal}. Not yet true: {unmet}."]
    state = task.init
    for i, step in enumerate(plan, start=1):
        action = task.ground(step.name, step.args)
        nxt = action.apply(state)
        added = " ".join(atom_str(a) for a in sorted(nxt - state))
        done = [str(g) for g in task.goal if g.atom in nxt - state and g.positive]
        note = f"; goal fact {' '.join(done)} is now true" if done else ""
        lines.append(f"Step {i}: {step} makes {added or 'nothing new'} true{note}.")
        state = nxt
    lines.append("Now every goal fact holds.")
    return CoTExample(
        domain=task.domain_name,
        problem_pddl=task.problem_pddl().strip(),
        reasoning="\n".join(lines),
        plan=tuple(str(s) for s in plan),
        source=source,
    )


def load_cot_examples(domain_name: str) -> tuple[CoTExample, ...]:
    """Return the shipped worked examples of a benchmark domain (registry name), maybe none."""
    out: list[CoTExample] = []
    for i in range(1, 10):
        text = example_text(domain_name, f"cot-{i}.json")
        if text is None:
            break
        out.append(CoTExample.from_record(json.loads(text), f"examples/{domain_name}/cot-{i}.json"))
    return tuple(out)


def _examples_for(task: Task) -> tuple[CoTExample, ...]:
    """Shipped examples of the benchmark domain ``identify`` names, where they fit this domain.

    An example fits when its problem parses against the task's domain and its plan is valid
    there (checked once per domain).
    """
    from nsplan.domains import identify

    name = identify(task.domain)
    if name is None:
        return ()
    return task.domain.remember(
        "shipped-cot-examples", lambda: tuple(_fitting(task, load_cot_examples(name)))
    )


def _fitting(task: Task, examples: tuple[CoTExample, ...]) -> list[CoTExample]:
    from nsplan.errors import NsplanError
    from nsplan.pddl import parse_problem

    out = []
    for ex in examples:
        try:
            if validate(parse_problem(task.domain, ex.problem_pddl), Plan.of(ex.plan)).valid:
                out.append(ex)
        except NsplanError:
            continue
    return out


def cot_plan_grammar(task: Task, *, think_lines: int = 4, max_lines: int = 40) -> str:
    """Return the GBNF of a CoT answer: free reasoning lines, ``Plan:``, typed action lines.

    The plan part is ``nsplan.grammars.plan_grammar(task, ground=False)`` (one action per
    line over the schemas, arguments of the parameter's types), its root renamed.
    """
    head = [
        f'root ::= think{{0,{think_lines}}} "Plan:\\n" plan',
        'think ::= [^\\n()] [^\\n()]{0,160} "\\n"',
    ]
    plan = plan_grammar(task, ground=False, max_lines=max_lines)
    if not plan.startswith("root ::= "):
        raise ConfigError("the plan grammar has no root rule to embed")  # a bug, said plainly
    return "\n".join(head) + "\nplan ::= " + plan.removeprefix("root ::= ")


def parse_answer(answer: str) -> tuple[PlanStep, ...]:
    """Read the action lines of an answer: after the last ``Plan:`` if any, else anywhere."""
    marks = list(_PLAN_MARK.finditer(answer))
    body = answer[marks[-1].end() :] if marks else answer
    return tuple(
        PlanStep(m.group(1).lower(), tuple(m.group(2).lower().split()))
        for m in _ACTION_LINE.finditer(body)
    )


class CoTPlanner:
    """The CoT baseline as a ``Planner``: one model call, the plan parsed and validated."""

    def __init__(
        self,
        model: LanguageModel,
        *,
        examples: Sequence[CoTExample] | None = None,
        n_examples: int = 2,
        constrain: bool = True,
        max_tokens: int = 768,
        seed: int = 0,
        ledger: UsageLedger | None = None,
        max_lines: int = 40,
        think_lines: int = 4,
    ) -> None:
        if not 0 <= n_examples <= 3:
            raise ConfigError(
                f"n_examples must be 0..3 (the paper uses two or three), not {n_examples}"
            )
        self._model = model
        self._examples = tuple(examples) if examples is not None else None
        self._n_examples = n_examples
        self._constrain = constrain
        self._max_tokens = max_tokens
        self._seed = seed
        # Usage is read from one ledger: the method's, or this planner's own.
        self._ledger = ledger if ledger is not None else UsageLedger()
        self._metered = self._ledger.meter(model, STAGE)
        self._max_lines = max_lines
        self._think_lines = think_lines
        self._prompt = load_prompt("cot")

    @property
    def name(self) -> str:
        """Return the planner's record name."""
        return "cot"

    def _messages(self, task: Task, examples: Sequence[CoTExample]) -> tuple[ChatMessage, ...]:
        shown = "\n".join(
            self._prompt.fill(
                "example",
                problem=ex.problem_pddl.strip(),
                reasoning=ex.reasoning.strip(),
                plan="\n".join(ex.plan),
            )
            + "\n"
            for ex in examples
        )
        user = self._prompt.fill(
            "user",
            domain=without_comments(task.domain_pddl),
            examples=shown,
            problem=task.problem_pddl().strip(),
        )
        return (ChatMessage("system", self._prompt.fill("system")), ChatMessage("user", user))

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Ask for a plan with chain-of-thought and validate it; success only if valid."""
        start = time.perf_counter()
        mark = UsageMark.of(self._ledger)
        examples = list(self._examples if self._examples is not None else _examples_for(task))
        examples = examples[: self._n_examples]
        grammar = (
            cot_plan_grammar(task, think_lines=self._think_lines, max_lines=self._max_lines)
            if self._constrain
            else None
        )
        details: dict[str, Any] = {"prompt_version": self._prompt.version, "constrained": False}
        completion = None
        keys: list[str] = []
        while True:
            request = LLMRequest(
                messages=self._messages(task, examples),
                temperature=0.0,
                seed=self._seed,
                max_tokens=self._max_tokens,
                grammar=grammar,
            )
            keys.append(request_key(self._model.identity, request))
            try:
                completion = self._metered.complete(request)
                break
            except ContextOverflowError as exc:
                if not examples:
                    details["failure_reason"] = f"context overflow: {exc}"
                    break
                examples.pop()  # fewer examples rather than no answer; recorded below
        details["examples_used"] = [ex.source for ex in examples]
        details["request_keys"] = keys
        run = _Solve(start, mark, budget)
        if completion is None:
            return self._result(run, Status.ERROR, None, details)
        sample = completion.samples[0]
        details["constrained"] = (
            grammar is not None and Fallback.NO_GRAMMAR not in completion.fallbacks
        )
        details["raw_answer"] = sample.text
        details["finish_reason"] = sample.finish_reason.value
        steps = parse_answer(sample.text)
        details["parsed_actions"] = [str(s) for s in steps]
        if not steps:
            details["failure_reason"] = (
                "empty answer" if not sample.text.strip() else "no action line in the answer"
            )
            return self._result(run, Status.UNSOLVED_INCOMPLETE, None, details)
        plan = Plan(steps)
        report = validate(task, plan)
        details["validation"] = report.to_record()
        if report.valid:
            return self._result(run, Status.SOLVED_SATISFICING, plan, details)
        details["first_invalid_step"] = report.failure.index if report.failure is not None else None
        details["failure_reason"] = report.describe()
        return self._result(run, Status.UNSOLVED_INCOMPLETE, None, details)

    def _result(
        self, run: _Solve, status: Status, plan: Plan | None, details: dict[str, Any]
    ) -> PlanResult:
        """Build the result; its model usage is what the ledger booked during this solve."""
        wall = time.perf_counter() - run.start
        details["over_budget"] = run.budget.time_s is not None and wall > run.budget.time_s
        usage = run.mark.usage(self._ledger)
        stats: dict[str, int | float] = {
            # Calls made, answered or not: a prompt that overflowed the context was sent too.
            "llm_calls": usage.calls + usage.errors,
            "prompt_tokens": usage.prompt_tokens,
            "completion_tokens": usage.completion_tokens,
            "llm_time_s": usage.wall_time_s,
        }
        reason = details.get("failure_reason")
        return PlanResult(
            status=status,
            plan=plan,
            by_model=plan is not None,  # the model wrote every action; nothing else plans
            cost=float(len(plan)) if plan is not None else None,
            wall_time_s=wall,
            stats=stats,
            planner="cot",
            config=f"examples={len(details.get('examples_used', []))},constrain={self._constrain}",
            message=str(reason or ""),
            details=details,
            failure_reason=None if plan is not None else str(reason or status.value),
            usage=usage,
        )


@dataclass(frozen=True, slots=True)
class _Solve:
    """What one ``solve`` call knows from its start: the clock, the ledger mark, the budget."""

    start: float
    mark: UsageMark
    budget: Budget
