"""Sampling rounds of the MCTS planner: sample plans, coalesce the tree, search it, repeat.

One round asks the model for ``ns`` plans in one request, adds them to the plans of earlier
rounds, rebuilds the precondition-checked tree and searches it. A round that finds no goal
is followed by another (up to ``resample_rounds`` more), whose prompt may name the model's
inapplicable actions. Rounds stop at the model's deadline: every request carries it, so a
slow model is stopped, not waited for. What the rounds did (the tree, the search, one record
per round) is returned as a value; the planner turns it into a result.
"""

from __future__ import annotations

import hashlib
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from nsplan.errors import LLMError
from nsplan.llm import Deadline, Fallback, LanguageModel, LLMRequest
from nsplan.mcts.sampling import PlanExample, SampledPlan, parse_samples, plan_prompt
from nsplan.mcts.search import SearchResult, mcts_search
from nsplan.mcts.stepwise import STEPWISE_MODES, StepRequest, StepTally, sample_stepwise
from nsplan.mcts.tree import DropReason, StateTree, build_tree
from nsplan.model import Task, atom_str

__all__ = ["RoundsConfig", "RoundsOutcome", "run_rounds", "task_digest"]

_FEEDBACK_LINES = 8


@dataclass(frozen=True, slots=True)
class RoundsConfig:
    """The planner's options that the rounds read (checked by the planner)."""

    examples: tuple[PlanExample, ...]
    ns: int
    iterations: int
    temperature: float
    seed: int
    max_tokens: int
    prompt: str
    resample_rounds: int
    tell_inapplicable: bool
    constrain: str
    max_steps: int = 40


@dataclass(slots=True)
class RoundsOutcome:
    """What the sampling rounds of one ``solve`` produced.

    ``tree`` and ``search`` are the last round's (None when no round ran); ``error`` is set
    when a sampling call failed; ``constrain`` is what was used (``grammar-dropped`` when the
    backend could not apply the grammar); ``weights`` is ``frequency`` when a backend gave no
    log-probabilities.
    """

    constrain: str
    plans: list[SampledPlan] = field(default_factory=list)
    rounds: list[dict[str, Any]] = field(default_factory=list)
    tree: StateTree | None = None
    search: SearchResult | None = None
    iterations: int = 0
    error: str = ""
    weights: str = "logprob"
    #: The step calls' costs with ``constrain="applicable"`` (None otherwise).
    steps: StepTally | None = None

    @property
    def found(self) -> bool:
        """Tell whether the last tree search reached the subgoal."""
        return self.tree is not None and self.search is not None and self.search.found

    def stats(self) -> dict[str, int | float]:
        """Return the planner's stats of the rounds (the tree and search counts)."""
        tree = self.tree
        return {
            "samples": len(self.plans),
            "tree_nodes": len(tree.nodes) if tree else 0,
            "tree_edges": len(tree.edges) if tree else 0,
            "dropped_actions": len(tree.dropped) if tree else 0,
            "mcts_iterations": self.iterations,
            "resample_rounds": max(len(self.rounds) - 1, 0),
            "applicable_share": tree.applicable_share if tree else 0.0,
            "checked_actions": tree.checked if tree else 0,
            "fallback_used": 0,
        } | (self.steps.stats() if self.steps else {})

    def tree_summary(self) -> dict[str, Any]:
        """Return the last tree's summary for ``details["tree"]`` (empty without a tree)."""
        tree, search = self.tree, self.search
        if tree is None:
            return {}
        summary = tree.summary()
        summary["solution_depth"] = len(search.path) - 1 if search and search.found else None
        summary["search_outcome"] = search.outcome.value if search else None
        summary["dropped_list"] = tree.to_record()["dropped_list"][:20]
        return summary


def task_digest(task: Task) -> str:
    """Return a short digest of a sub-problem's state and goal (seeds and file names)."""
    text = "\n".join(sorted(atom_str(a) for a in task.init)) + "\n--\n"
    text += "\n".join(str(lit) for lit in task.goal)
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def feedback(tree: StateTree) -> tuple[str, ...]:
    """Describe the model's dropped actions of a round, for the next round's prompt."""
    lines: list[str] = []
    for d in tree.dropped:
        if d.reason is DropReason.INAPPLICABLE:
            line = f"{d.text} was not applicable ({d.message})"
        elif d.reason in (DropReason.UNKNOWN_ACTION, DropReason.BAD_STEP):
            line = f"{d.text} is not a valid action here"
        else:
            continue
        if line not in lines:
            lines.append(line)
    return tuple(lines[:_FEEDBACK_LINES])


def _request(
    task: Task,
    config: RoundsConfig,
    rnd: int,
    notes: Sequence[str],
    grammar: str | None,
    deadline: Deadline | None,
) -> LLMRequest:
    return LLMRequest(
        messages=plan_prompt(
            task,
            config.examples,
            feedback=notes if config.tell_inapplicable else (),
            version=config.prompt,
        ),
        n=config.ns,
        temperature=config.temperature,
        seed=config.seed + rnd,
        max_tokens=config.max_tokens,
        grammar=grammar,
        deadline=deadline,
    )


def _sample(
    model: LanguageModel,
    task: Task,
    config: RoundsConfig,
    rnd: int,
    notes: Sequence[str],
    grammar: str | None,
    deadline: Deadline | None,
    out: RoundsOutcome,
) -> tuple[SampledPlan, ...]:
    """Sample one round's ``ns`` plans, in one request or line by line (``applicable``)."""
    request = _request(task, config, rnd, notes, grammar, deadline)
    if config.constrain in STEPWISE_MODES:
        tally = out.steps = out.steps or StepTally()
        spec = StepRequest(
            request.messages,
            config.ns,
            config.temperature,
            config.seed + rnd,
            config.max_steps,
            config.max_tokens,
            deadline,
            may_end=config.constrain == "applicable",
        )
        plans = sample_stepwise(model, task, spec, rnd * config.ns, tally)
        if tally.grammar_dropped:
            out.constrain = f"{config.constrain}-dropped"
        if not tally.logprobs:
            out.weights = "frequency"
        return plans
    completion = model.complete(request)
    if grammar is not None and Fallback.NO_GRAMMAR in completion.fallbacks:
        out.constrain = "grammar-dropped"
    new, kind = parse_samples(task, completion)
    if kind == "frequency":
        out.weights = "frequency"
    return tuple(replace(p, index=rnd * config.ns + p.index) for p in new)


def run_rounds(
    model: LanguageModel,
    task: Task,
    config: RoundsConfig,
    *,
    grammar: str | None,
    model_deadline: float | None,
    clock: Callable[[], float],
) -> RoundsOutcome:
    """Sample, build the tree and search it, round after round, until a goal or the deadline.

    The search's random generator is seeded from the planner's seed and the sub-problem, so
    a run is reproducible for a seed (with a backend that honours seeds).
    """
    rng = random.Random(f"nsplan-mcts:{config.seed}:{task_digest(task)}")
    out = RoundsOutcome(constrain=config.constrain)
    notes: tuple[str, ...] = ()
    for rnd in range(config.resample_rounds + 1):
        now = clock()
        if model_deadline is not None and now >= model_deadline:
            break
        deadline = (
            None if model_deadline is None else Deadline.after(max(model_deadline - now, 1e-3))
        )
        try:
            new = _sample(model, task, config, rnd, notes, grammar, deadline, out)
        except LLMError as exc:
            out.error = f"plan sampling failed: {exc}"
            break
        out.plans.extend(new)
        tree = out.tree = build_tree(task, out.plans)
        left = None if model_deadline is None else max(model_deadline - clock(), 1e-3)
        search = out.search = mcts_search(
            tree, rng, iterations=config.iterations, time_limit_s=left
        )
        out.iterations += search.iterations
        out.rounds.append(
            {
                "round": rnd,
                "samples": len(new),
                "texts": [p.text for p in new],
                "tree_nodes": len(tree.nodes),
                "tree_edges": len(tree.edges),
                "outcome": search.outcome.value,
                "iterations": search.iterations,
            }
        )
        if search.found:
            break
        notes = feedback(tree)
    return out
