"""The MCTS LLM subgoal planner (paper sec. IV-B) behind the one ``Planner`` interface.

``solve(task, budget)`` takes a sub-problem (``task.init`` is s_i, ``task.goal`` the subgoal)
and runs the paper's method: sample ``ns`` plans with the model, coalesce them into a
precondition-checked state tree, search the tree with MCTS. When the tree holds no goal it
re-samples (``resample_rounds`` more rounds, optionally telling the model which of its actions
were inapplicable), and then fails or hands the sub-problem to ``fallback`` (e.g. Fast
Downward). The result always says which: ``details["pure_success"]`` is True only when MCTS on
the sampled tree found the plan, and ``stats["fallback_used"]`` is 1 when the fallback did.

Every returned plan is re-validated against the task (``nsplan.model.validate``) before it is
reported as solved, so a bug in the tree can never turn into a reported success.

Budget. Every sampling call carries a ``Deadline`` (``LLMRequest.deadline``), so a slow model
is stopped, not waited for. Without a fallback the model stages (sampling and the tree search)
may use the whole budget. With a fallback they may use ``model_share`` of it (``MODEL_SHARE``
when a method builds it with a symbolic fallback, or with a symbolic planner after it in a
chain): the rest is the fallback's reserve, so a model that is slow under load cannot leave the
fallback without time. ``details["budget"]`` records the split.

Defaults are the paper's: temperature 0.0 (it ran GPT-4o at 0.0), one round of ``ns``
samples, no fallback. With a deterministic backend all ``ns`` samples are then identical and
the tree is a single path (the embedded backend draws one greedy sample and reuses it for
every index); ``temperature=0.7`` and ``resample_rounds=1`` are nsplan's variations, named
as such wherever they are used (method parameters, record labels).
"""

from __future__ import annotations

import hashlib
import math
import random
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from nsplan.errors import ConfigError, LLMError
from nsplan.grammars import plan_grammar
from nsplan.llm import Deadline, Fallback, LanguageModel, LLMRequest, UsageLedger
from nsplan.mcts.render import write_tree
from nsplan.mcts.sampling import (
    PROMPT_VERSION,
    PlanExample,
    SampledPlan,
    adapter_prompt,
    parse_samples,
    plan_prompt,
)
from nsplan.mcts.search import SearchOutcome, SearchResult, mcts_search
from nsplan.mcts.tree import DropReason, StateTree, build_tree
from nsplan.model import Plan, PlanStep, Task, atom_str, validate
from nsplan.planners import Budget, Planner, PlanResult, Status

__all__ = [
    "CONSTRAIN_MODES",
    "DEFAULT_TEMPERATURE",
    "MODEL_SHARE",
    "SAMPLING_STAGE",
    "MCTSPlanner",
]

#: Sampling temperature by default: the paper's 0.0.
DEFAULT_TEMPERATURE = 0.0
#: What ``constrain`` may be: the plan grammar, the plan grammar whose first line must be
#: applicable in s_i (an extension beyond the paper, see ``nsplan.grammars.plan``), or none.
CONSTRAIN_MODES = ("grammar", "grammar-first", "none")
#: The share of a sub-problem's time the model stages may use when a symbolic planner follows
#: (the planner's own fallback, or the next planner of an ``auto`` chain). Half: a symbolic
#: planner solves these sub-problems in well under a second when it can at all, but a model
#: on a loaded machine can take minutes for the same samples, so the reserve must be a share
#: of the budget, not a fixed number of seconds that a short --time-limit would not hold.
MODEL_SHARE = 0.5
#: The ledger stage plan-sampling calls are booked to.
SAMPLING_STAGE = "mcts-sampling"
_FEEDBACK_LINES = 8
_STAT_KEYS = (
    "samples",
    "tree_nodes",
    "tree_edges",
    "dropped_actions",
    "mcts_iterations",
    "resample_rounds",
    "llm_calls",
    "prompt_tokens",
    "completion_tokens",
    "llm_time_s",
    "applicable_share",
    "checked_actions",
    "fallback_used",
)


def _task_digest(task: Task) -> str:
    text = "\n".join(sorted(atom_str(a) for a in task.init)) + "\n--\n"
    text += "\n".join(str(lit) for lit in task.goal)
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def _feedback(tree: StateTree) -> tuple[str, ...]:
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


class MCTSPlanner:
    """Sample plans, build the state tree, search it with MCTS; re-sample or fall back.

    ``iterations`` bounds the MCTS iterations per round; ``max_tokens`` bounds each sample.
    ``seed`` drives both the model's sampling seeds and the search's random generator, so a
    run is reproducible for a seed (with a backend that honours seeds). ``model_share`` (in
    (0, 1]) is the share of each ``solve`` budget that sampling and search may use; the rest
    is kept for what comes after (see the module docstring).
    """

    def __init__(
        self,
        model: LanguageModel,
        *,
        examples: Sequence[PlanExample],
        ns: int = 5,
        iterations: int = 1000,
        temperature: float = DEFAULT_TEMPERATURE,
        constrain: str = "grammar",
        resample_rounds: int = 0,
        tell_inapplicable: bool = True,
        fallback: Planner | None = None,
        seed: int = 0,
        tree_dir: Path | None = None,
        ledger: UsageLedger | None = None,
        max_tokens: int | None = None,
        max_lines: int = 40,
        prompt: str | None = None,
        model_share: float = 1.0,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if ns < 1:
            raise ConfigError(f"ns (plans sampled per round) must be at least 1, not {ns}")
        if iterations < 1:
            raise ConfigError(f"MCTS iterations must be at least 1, not {iterations}")
        if resample_rounds < 0:
            raise ConfigError(f"resample rounds must be >= 0, not {resample_rounds}")
        if constrain not in CONSTRAIN_MODES:
            raise ConfigError(f"constrain must be one of {', '.join(CONSTRAIN_MODES)}")
        if not (math.isfinite(temperature) and 0.0 <= temperature <= 10.0):
            raise ConfigError(f"temperature must be in [0, 10], not {temperature}")
        if not (math.isfinite(model_share) and 0.0 < model_share <= 1.0):
            raise ConfigError(f"model_share must be in (0, 1], not {model_share}")
        self._model_share = model_share
        self._prompt = prompt or adapter_prompt(model) or PROMPT_VERSION
        if max_tokens is None:  # a tuned policy writes whole sub-plans and then stops
            max_tokens = 256 if self._prompt == PROMPT_VERSION else 512
        if max_tokens < 1 or max_lines < 1:
            raise ConfigError("max_tokens and max_lines must be at least 1")
        self._model: LanguageModel = ledger.meter(model, SAMPLING_STAGE) if ledger else model
        self._examples = tuple(examples)
        self._ns = ns
        self._iterations = iterations
        self._temperature = temperature
        self._constrain = constrain
        self._rounds = resample_rounds
        self._tell = tell_inapplicable
        self._fallback = fallback
        self._seed = seed
        self._tree_dir = tree_dir
        self._max_tokens = max_tokens
        self._max_lines = max_lines
        self._clock = clock

    @property
    def name(self) -> str:
        """Return "mcts"."""
        return "mcts"

    def _config(self) -> str:
        return (
            f"ns={self._ns} iterations={self._iterations} T={self._temperature} "
            f"constrain={self._constrain} rounds=1+{self._rounds}"
        )

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Plan the sub-problem ``task`` within ``budget`` (see the module docstring)."""
        start = self._clock()
        deadline = None if budget.time_s is None else start + budget.time_s
        # The model stages stop here; with model_share < 1 the rest is the fallback's.
        model_deadline = (
            None if budget.time_s is None else start + budget.time_s * self._model_share
        )
        split = {
            "time_s": budget.time_s,
            "model_share": self._model_share,
            "model_s": None if budget.time_s is None else budget.time_s * self._model_share,
        }
        if task.is_goal(task.init):
            zero: dict[str, int | float] = dict.fromkeys(_STAT_KEYS, 0)
            holds: dict[str, Any] = {
                "tree": {},
                "rounds": [],
                "fallback": None,
                "pure_success": True,
                "constrain": self._constrain,
                "weights": None,
                "tree_dot": None,
            }
            return self._result(
                task,
                start,
                Status.SOLVED_OPTIMAL,
                Plan(),
                zero,
                holds,
                "the subgoal holds already",
                by_model=True,
            )
        if not task.ground_all():  # nothing is reachable even in the delete relaxation
            zero = dict.fromkeys(_STAT_KEYS, 0)
            none: dict[str, Any] = {"tree": {}, "rounds": [], "fallback": None}
            none |= {"pure_success": False, "constrain": self._constrain, "weights": None}
            msg = "no action applies in the initial state and the subgoal does not hold"
            return self._result(task, start, Status.UNSOLVABLE, None, zero, none, msg)
        grammar = None
        if self._constrain in ("grammar", "grammar-first"):
            first = self._constrain == "grammar-first" and any(
                a.applicable(task.init) for a in task.ground_all()
            )
            grammar = plan_grammar(
                task, ground=True, max_lines=self._max_lines, first_applicable=first
            )
        rng = random.Random(f"nsplan-mcts:{self._seed}:{_task_digest(task)}")
        plans: list[SampledPlan] = []
        rounds: list[dict[str, Any]] = []
        feedback: tuple[str, ...] = ()
        usage = {"llm_calls": 0, "prompt_tokens": 0, "completion_tokens": 0, "llm_time_s": 0.0}
        constrain_used = self._constrain
        weights = "logprob"
        tree: StateTree | None = None
        search: SearchResult | None = None
        iterations = 0
        error = ""
        for rnd in range(self._rounds + 1):
            now = self._clock()
            if model_deadline is not None and now >= model_deadline:
                break
            request = LLMRequest(
                messages=plan_prompt(
                    task,
                    self._examples,
                    feedback=feedback if self._tell else (),
                    version=self._prompt,
                ),
                n=self._ns,
                temperature=self._temperature,
                seed=self._seed + rnd,
                max_tokens=self._max_tokens,
                grammar=grammar,
                deadline=None
                if model_deadline is None
                else Deadline.after(max(model_deadline - now, 1e-3)),
            )
            try:
                completion = self._model.complete(request)
            except LLMError as exc:
                error = f"plan sampling failed: {exc}"
                break
            usage["llm_calls"] += 1
            usage["prompt_tokens"] += completion.usage.prompt_tokens
            usage["completion_tokens"] += completion.usage.completion_tokens
            usage["llm_time_s"] += completion.usage.wall_time_s
            if grammar is not None and Fallback.NO_GRAMMAR in completion.fallbacks:
                constrain_used = "grammar-dropped"
            new, kind = parse_samples(task, completion)
            if kind == "frequency":
                weights = "frequency"
            plans.extend(replace(p, index=rnd * self._ns + p.index) for p in new)
            tree = build_tree(task, plans)
            left = None if model_deadline is None else max(model_deadline - self._clock(), 1e-3)
            search = mcts_search(tree, rng, iterations=self._iterations, time_limit_s=left)
            iterations += search.iterations
            rounds.append(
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
            feedback = _feedback(tree)
        stats: dict[str, int | float] = dict(usage)
        stats.update(
            samples=len(plans),
            tree_nodes=len(tree.nodes) if tree else 0,
            tree_edges=len(tree.edges) if tree else 0,
            dropped_actions=len(tree.dropped) if tree else 0,
            mcts_iterations=iterations,
            resample_rounds=max(len(rounds) - 1, 0),
            applicable_share=tree.applicable_share if tree else 0.0,
            checked_actions=tree.checked if tree else 0,
            fallback_used=0,
        )
        details: dict[str, Any] = {
            "tree": self._tree_summary(tree, search),
            "rounds": rounds,
            "fallback": None,
            "pure_success": False,
            "constrain": constrain_used,
            "weights": weights,
            "prompt": self._prompt,
            "tree_dot": None,
            "budget": split | {"model_used_s": self._clock() - start},
        }
        if error:
            details["error"] = error
        if tree is not None and self._tree_dir is not None:
            written = write_tree(
                self._tree_dir,
                f"{re.sub(r'[^A-Za-z0-9_.-]+', '_', task.name)}-{_task_digest(task)}",
                tree,
                search,
                title=f"{task.name}: {' '.join(str(g) for g in task.goal)}",
            )
            details["tree_dot"] = str(written[0])
            details["tree_images"] = [str(p) for p in written[1:]]
        if tree is not None and search is not None and search.found:
            plan = Plan(tuple(PlanStep(a.name, a.args) for a in tree.actions_to(search.path[-1])))
            report = validate(task, plan)
            if not report.valid:  # cannot happen unless the tree is wrong: never report it
                msg = f"internal error: the MCTS path does not validate: {report.describe()}"
                return self._result(task, start, Status.ERROR, None, stats, details, msg)
            details["pure_success"] = True
            return self._result(
                task,
                start,
                Status.SOLVED_SATISFICING,
                plan,
                stats,
                details,
                "MCTS found a plan",
                by_model=True,
            )
        why = error or (
            f"no plan in the sampled tree after {len(rounds)} round(s)"
            + (f" ({search.outcome.value})" if search else "")
        )
        now = self._clock()
        timed_out = deadline is not None and now >= deadline
        model_out = model_deadline is not None and now >= model_deadline
        if model_out and not rounds and not error:
            why = "the model's time share ran out before a plan was sampled"
        if self._fallback is not None and not timed_out:
            return self._fall_back(task, budget, start, deadline, stats, details, why)
        status = (
            Status.TIMEOUT
            if timed_out
            or model_out
            or (search is not None and search.outcome is SearchOutcome.TIMEOUT)
            else Status.UNSOLVED_INCOMPLETE
        )
        if error and not timed_out:
            status = Status.ERROR
        return self._result(task, start, status, None, stats, details, why)

    def _fall_back(
        self,
        task: Task,
        budget: Budget,
        start: float,
        deadline: float | None,
        stats: dict[str, int | float],
        details: dict[str, Any],
        why: str,
    ) -> PlanResult:
        assert self._fallback is not None  # noqa: S101 - checked by the caller
        left = None if deadline is None else max(deadline - self._clock(), 1e-3)
        result = self._fallback.solve(task, Budget(time_s=left, memory_mb=budget.memory_mb))
        details["fallback"] = "symbolic"
        details["fallback_planner"] = self._fallback.name
        details["fallback_status"] = result.status.value
        stats["fallback_used"] = 1
        if result.solved and result.plan is not None:
            report = validate(task, result.plan)
            if report.valid:
                msg = f"{why}; the fallback planner {self._fallback.name} solved it"
                return self._result(task, start, result.status, result.plan, stats, details, msg)
            why = f"{why}; the fallback's plan does not validate: {report.describe()}"
            return self._result(task, start, Status.ERROR, None, stats, details, why)
        msg = f"{why}; the fallback planner {self._fallback.name}: {result.status.value}"
        return self._result(task, start, result.status, None, stats, details, msg)

    def _tree_summary(self, tree: StateTree | None, search: SearchResult | None) -> dict[str, Any]:
        if tree is None:
            return {}
        summary = tree.summary()
        summary["solution_depth"] = len(search.path) - 1 if search and search.found else None
        summary["search_outcome"] = search.outcome.value if search else None
        summary["dropped_list"] = tree.to_record()["dropped_list"][:20]
        return summary

    def _result(
        self,
        task: Task,
        start: float,
        status: Status,
        plan: Plan | None,
        stats: dict[str, int | float],
        details: dict[str, Any],
        message: str,
        *,
        by_model: bool = False,
    ) -> PlanResult:
        return PlanResult(
            by_model=by_model,
            status=status,
            plan=plan,
            cost=float(validate(task, plan).cost) if plan is not None else None,
            wall_time_s=self._clock() - start,
            planner_time_s=None,
            stats=stats,
            planner=self.name,
            config=self._config(),
            message=message,
            details=details,
        )
