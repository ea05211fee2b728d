"""The language model as world model (L-Model): ask it for ordered subgoals, check them.

Paper III-B: the model sees the domain, a one-shot example explaining step by step how the
example problem is solved, and the problem, and answers with a sequence of subgoals. Every
literal it writes is parsed and checked here: literals over unknown predicates, unknown
objects, wrong arity or wrong types are dropped; literals over static predicates that are
false, and literals unreachable in the delete relaxation from the state, are dropped as
unreachable; subgoals that hold already, repeat the previous one or contradict themselves
are skipped or merged (``finish_subgoals``). An answer with no usable subgoal is re-asked
(``reask`` rounds, telling the model what was wrong) and then replaced by the undivided goal
with ``Decomposition.ok = False``. Every step is noted in the record, so a trace shows what
the model said and what became of it. A model that cannot be reached is an ``LLMError``,
which the pipeline reports as a failed decomposition stage (or, for a method with a symbolic
fallback, replaces by the undivided goal).

Every call carries a ``Deadline`` made from the budget's time, so a slow model is stopped at
it. An answer cut by the deadline is not used or re-asked: the decomposition ends with the
undivided goal and ``timed_out`` set, and the pipeline decides what that means.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from nsplan.decomposition.base import Decomposition, finish_subgoals
from nsplan.llm import ChatMessage, Deadline, FinishReason, LLMRequest
from nsplan.model import Literal
from nsplan.planners.bitset import relaxed_atoms
from nsplan.prompts import prompt_text, without_comments

if TYPE_CHECKING:
    from nsplan.decomposition.examples import DecompositionExample
    from nsplan.llm import LanguageModel, UsageLedger
    from nsplan.model import State, Task
    from nsplan.planners import Budget

__all__ = ["DECOMPOSITION_STAGE", "LLMDecomposer", "decomposition_prompt", "parse_subgoal_lines"]

DECOMPOSITION_STAGE = "decomposition"
_LITERAL = re.compile(r"\(\s*not\s*\(\s*([^()\s]+)([^()]*)\)\s*\)|\(\s*([^()\s]+)([^()]*)\)")


def parse_subgoal_lines(
    text: str, task: Task, notes: list[dict[str, Any]]
) -> list[tuple[Literal, ...]]:
    """Read one subgoal per non-empty line; keep only literals the task can express.

    Dropped literals are noted with the reason. Lines without any literal are ignored.
    """
    out: list[tuple[Literal, ...]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        lits: list[Literal] = []
        for m in _LITERAL.finditer(line):
            negated = m.group(1) is not None
            pred = (m.group(1) if negated else m.group(3)).lower()
            args = tuple((m.group(2) if negated else m.group(4)).lower().split())
            problem = _check(task, pred, args)
            shown = m.group(0)
            if problem is not None:
                notes.append(
                    {"line": number, "literal": shown, "action": "dropped", "reason": problem}
                )
                continue
            lits.append(Literal((pred, args), positive=not negated))
        if lits:
            out.append(tuple(lits))
    return out


def _check(task: Task, pred: str, args: tuple[str, ...]) -> str | None:
    types = task.predicates.get(pred)
    if types is None:
        return f"unknown predicate {pred!r}"
    if len(types) != len(args):
        return f"{pred} takes {len(types)} argument(s), got {len(args)}"
    for arg, allowed in zip(args, types, strict=True):
        if arg not in task.objects:
            return f"unknown object {arg!r}"
        if not task.is_of_type(arg, allowed):
            return f"object {arg!r} is not of type {' or '.join(allowed)}"
    return None


class LLMDecomposer:
    """Decompose with a language model (paper III-B), checking everything it writes."""

    def __init__(
        self,
        model: LanguageModel,
        *,
        example: DecompositionExample | None = None,
        constrain: bool = True,
        reask: int = 1,
        max_tokens: int = 256,
        max_subgoals: int = 12,
        seed: int = 0,
        ledger: UsageLedger | None = None,
    ) -> None:
        self._model = ledger.meter(model, DECOMPOSITION_STAGE) if ledger is not None else model
        self._example = example
        self._constrain = constrain
        self._reask = reask
        self._max_tokens = max_tokens
        self._max_subgoals = max_subgoals
        self._seed = seed

    @property
    def name(self) -> str:
        """Return the record name."""
        return "llm"

    def decompose(
        self, task: Task, state: State, goal: Sequence[Literal], budget: Budget
    ) -> Decomposition:
        """Ask the model, parse and check its subgoals; fall back to the goal if none is usable."""
        from nsplan.decomposition.examples import decomposition_example
        from nsplan.grammars.literals import literal_list_grammar

        goal = tuple(goal)
        example = self._example or decomposition_example(task)
        sub = task.with_problem(init=state, goal=goal)
        messages = [ChatMessage("user", decomposition_prompt(sub, example))]
        grammar = (
            literal_list_grammar(task, max_subgoals=self._max_subgoals) if self._constrain else None
        )
        notes: list[dict[str, Any]] = []
        calls: list[dict[str, Any]] = []
        record: dict[str, Any] = {
            "decomposer": self.name,
            "grammar": grammar is not None,
            "example": example.source,
            "calls": calls,
            "notes": notes,
        }
        reach = relaxed_atoms(sub)
        deadline = None if budget.time_s is None else Deadline.after(budget.time_s)
        if deadline is not None:
            record["time_s"] = budget.time_s
        for attempt in range(self._reask + 1):
            if deadline is not None and deadline.passed():
                return self._timed_out(goal, record, notes)
            request = LLMRequest(
                messages=tuple(messages),
                temperature=0.0,
                max_tokens=self._max_tokens,
                seed=self._seed + attempt,
                grammar=grammar,
                deadline=deadline,
            )
            completion = self._model.complete(request)
            answer = completion.samples[0].text if completion.samples else ""
            calls.append(
                {
                    "attempt": attempt,
                    "prompt_chars": sum(len(m.content) for m in messages),
                    # The whole conversation once, then only what each re-ask added.
                    "messages": [
                        {"role": m.role, "content": m.content}
                        for m in (messages if attempt == 0 else messages[-2:])
                    ],
                    "answer": answer,
                    "finish_reason": completion.samples[0].finish_reason.value
                    if completion.samples
                    else None,
                }
            )
            if any(s.finish_reason is FinishReason.TIME for s in completion.samples):
                return self._timed_out(goal, record, notes)
            raw = parse_subgoal_lines(answer, task, notes)
            kept = [self._reachable(sg, state, reach, task, notes) for sg in raw]
            usable = [sg for sg in kept if sg]
            record["parsed_subgoals"] = len(raw)
            if usable:
                subgoals = finish_subgoals(_carry_goal_literals(usable, goal), goal, state, notes)
                record["ok_attempt"] = attempt
                return Decomposition(subgoals, record)
            problem = "it was empty" if not answer.strip() else "no line held a usable literal"
            notes.append({"attempt": attempt, "action": "re-asked", "reason": problem})
            messages += [
                ChatMessage("assistant", answer or "(empty)"),
                ChatMessage(
                    "user",
                    f"That answer could not be used: {problem}. Write numbered lines of literals "
                    "such as (pred obj1 obj2), using only the predicates and objects above.",
                ),
            ]
        notes.append(
            {"action": "fallback", "reason": "no usable subgoal: using the undivided goal"}
        )
        return Decomposition((goal,), record, ok=False)

    def _timed_out(
        self, goal: tuple[Literal, ...], record: dict[str, Any], notes: list[dict[str, Any]]
    ) -> Decomposition:
        """End with the undivided goal: the time ran out (a cut answer is not used)."""
        notes.append({"action": "fallback", "reason": "time limit reached: the undivided goal"})
        return Decomposition((goal,), record, ok=False, timed_out=True)

    def _reachable(
        self,
        subgoal: tuple[Literal, ...],
        state: State,
        reach: frozenset[tuple[str, tuple[str, ...]]],
        task: Task,
        notes: list[dict[str, Any]],
    ) -> tuple[Literal, ...]:
        kept = []
        for lit in subgoal:
            if lit.positive and lit.atom not in reach:
                notes.append({"literal": str(lit), "action": "dropped", "reason": "unreachable"})
            elif not lit.positive and lit.atom[0] in task.static_predicates and lit.atom in state:
                notes.append({"literal": str(lit), "action": "dropped", "reason": "unreachable"})
            else:
                kept.append(lit)
        return tuple(kept)


def decomposition_prompt(sub: Task, example: DecompositionExample) -> str:
    """Return the decomposition prompt for ``sub`` (also the policy's training prompt)."""
    template = prompt_text("decompose")
    return template.format(
        domain=without_comments(sub.domain_pddl),
        example_problem=example.problem_pddl.strip(),
        example_explanation=example.explanation.strip(),
        example_subgoals="\n".join(
            f"{i}. {' '.join(sg)}" for i, sg in enumerate(example.subgoals, start=1)
        ),
        problem=sub.problem_pddl().strip(),
    )


def _carry_goal_literals(
    subgoals: Sequence[tuple[Literal, ...]], goal: tuple[Literal, ...]
) -> list[tuple[Literal, ...]]:
    """Keep goal literals required once a subgoal asked for them (as the agenda does).

    Intermediate literals (a block cleared on the way) are not carried over: they are
    meant to be undone later. Goal literals are, so a later sub-plan cannot silently
    destroy a part of the goal an earlier subgoal reached.
    """
    goal_set = set(goal)
    carried: list[Literal] = []
    out: list[tuple[Literal, ...]] = []
    for sg in subgoals:
        out.append(tuple(dict.fromkeys([*carried, *sg])))
        carried.extend(lit for lit in sg if lit in goal_set and lit not in carried)
    return out
