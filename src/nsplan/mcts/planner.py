"""The MCTS LLM subgoal planner (paper sec. IV-B) behind the one ``Planner`` interface.

``solve(task, budget)`` takes a sub-problem (``task.init`` is s_i, ``task.goal`` the subgoal)
and runs the paper's method: sample ``ns`` plans with the model, coalesce them into a
precondition-checked state tree, search the tree with MCTS. When the tree holds no goal it
re-samples (``resample_rounds`` more rounds, optionally telling the model which of its actions
were inapplicable), and then fails or hands the sub-problem to ``fallback`` (e.g. Fast
Downward). The result always says which: ``PlanResult.by_model`` is True only when MCTS on
the sampled tree found the plan, and ``PlanResult.fallback`` (also ``stats["fallback_used"]``)
says when the fallback was asked. ``PlanResult.usage`` is what the usage ledger booked during
the call (the method's ledger, or the planner's own when none is given).

Every returned plan is re-validated against the task (``nsplan.model.validate``) before it is
reported as solved, so a bug in the tree can never turn into a reported success.

Budget. Every sampling call carries a ``Deadline`` (``LLMRequest.deadline``), so a slow model
is stopped, not waited for. Without a fallback the model stages (sampling and the tree search)
may use the whole budget. With a fallback they may use ``model_share`` of it (``MODEL_SHARE``
when a method builds it with a symbolic fallback, or with a symbolic planner after it in a
chain): the rest is the fallback's reserve, so a model that is slow under load cannot leave the
fallback without time. ``details["budget"]`` records the split.

``constrain="applicable"`` (beyond the paper, ``nsplan.mcts.stepwise``) samples each plan
line by line, every line under a grammar of the actions applicable in the state reached, one
short model call per line; ``stats["step_calls"]`` and ``details["stepwise"]`` count them.

Defaults are the paper's: temperature 0.0 (it ran GPT-4o at 0.0), one round of ``ns``
samples, no fallback. With a deterministic backend all ``ns`` samples are then identical and
the tree is a single path (the embedded backend draws one greedy sample and reuses it for
every index); ``temperature=0.7`` and ``resample_rounds=1`` are nsplan's variations, named
as such wherever they are used (method parameters, record labels).
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nsplan.errors import ConfigError
from nsplan.grammars import plan_grammar
from nsplan.llm import LanguageModel, UsageLedger
from nsplan.mcts.render import write_tree
from nsplan.mcts.rounds import RoundsConfig, RoundsOutcome, run_rounds, task_digest
from nsplan.mcts.sampling import PROMPT_VERSION, PlanExample, adapter_prompt
from nsplan.mcts.search import SearchOutcome
from nsplan.mcts.stepwise import STEPWISE_MODES
from nsplan.model import Plan, PlanStep, Task, validate
from nsplan.planners.base import Budget, Planner, PlanResult, Status, UsageMark

__all__ = [
    "CONSTRAIN_MODES",
    "DEFAULT_TEMPERATURE",
    "FALLBACK",
    "MODEL_SHARE",
    "SAMPLING_STAGE",
    "MCTSPlanner",
]

#: Sampling temperature by default: the paper's 0.0.
DEFAULT_TEMPERATURE = 0.0
#: What ``constrain`` may be: the plan grammar, the plan grammar whose first line must be
#: applicable in s_i (an extension beyond the paper, see ``nsplan.grammars.plan``), every
#: line sampled alone under the actions applicable in its state (``applicable``, beyond the
#: paper too, see ``nsplan.mcts.stepwise``; ``applicable-to-goal``: with no end before the
#: subgoal holds), or none.
CONSTRAIN_MODES = ("grammar", "grammar-first", *STEPWISE_MODES, "none")
#: The share of a sub-problem's time the model stages may use when a symbolic planner follows
#: (the planner's own fallback, or the next planner of an ``auto`` chain). Half: a symbolic
#: planner solves these sub-problems in well under a second when it can at all, but a model
#: on a loaded machine can take minutes for the same samples, so the reserve must be a share
#: of the budget, not a fixed number of seconds that a short --time-limit would not hold.
MODEL_SHARE = 0.5
#: The ledger stage plan-sampling calls are booked to.
SAMPLING_STAGE = "mcts-sampling"
#: ``PlanResult.fallback`` of a result the fallback planner was asked for.
FALLBACK = "symbolic"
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
    "step_calls",
    "step_prompt_tokens",
    "step_completion_tokens",
)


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
            raise ConfigError(
                f"constrain must be one of {', '.join(CONSTRAIN_MODES)}, not {constrain!r}"
            )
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
        # Usage is read from one ledger: the method's, or this planner's own.
        self._ledger = ledger if ledger is not None else UsageLedger()
        self._model: LanguageModel = self._ledger.meter(model, SAMPLING_STAGE)
        self._rounds_config = RoundsConfig(
            examples=tuple(examples),
            ns=ns,
            iterations=iterations,
            temperature=temperature,
            seed=seed,
            max_tokens=max_tokens,
            prompt=self._prompt,
            resample_rounds=resample_rounds,
            tell_inapplicable=tell_inapplicable,
            constrain=constrain,
            max_steps=max_lines,
        )
        self._constrain = constrain
        self._fallback = fallback
        self._tree_dir = tree_dir
        self._max_lines = max_lines
        self._clock = clock

    @property
    def name(self) -> str:
        """Return "mcts"."""
        return "mcts"

    def _config(self) -> str:
        c = self._rounds_config
        return (
            f"ns={c.ns} iterations={c.iterations} T={c.temperature} "
            f"constrain={c.constrain} rounds=1+{c.resample_rounds}"
        )

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Plan the sub-problem ``task`` within ``budget`` (see the module docstring)."""
        start = self._clock()
        run = _Solve(
            task,
            budget,
            start,
            UsageMark.of(self._ledger),
            None if budget.time_s is None else start + budget.time_s,
            # The model stages stop here; with model_share < 1 the rest is the fallback's.
            None if budget.time_s is None else start + budget.time_s * self._model_share,
        )
        empty: dict[str, Any] = {"tree": {}, "rounds": [], "fallback": None}
        empty |= {"constrain": self._constrain, "weights": None}
        if task.is_goal(task.init):
            holds = empty | {"tree_dot": None}
            msg = "the subgoal holds already"
            return self._result(run, Status.SOLVED_OPTIMAL, Plan(), {}, holds, msg, by_model=True)
        if not task.ground_all():  # nothing is reachable even in the delete relaxation
            msg = "no action applies in the initial state and the subgoal does not hold"
            return self._result(run, Status.UNSOLVABLE, None, {}, empty, msg)
        outcome = run_rounds(
            self._model,
            task,
            self._rounds_config,
            grammar=self._grammar(task),
            model_deadline=run.model_deadline,
            clock=self._clock,
        )
        stats = outcome.stats()
        details = self._details(run, outcome)
        if outcome.tree is not None and self._tree_dir is not None:
            details |= self._write_tree(task, outcome, self._tree_dir)
        if outcome.found:
            return self._found(run, outcome, stats, details)
        return self._not_found(run, outcome, stats, details)

    def _grammar(self, task: Task) -> str | None:
        """Return the plan grammar the requests carry, or None without one."""
        if self._constrain not in ("grammar", "grammar-first"):
            return None
        first = self._constrain == "grammar-first" and any(
            a.applicable(task.init) for a in task.ground_all()
        )
        return plan_grammar(task, ground=True, max_lines=self._max_lines, first_applicable=first)

    def _details(self, run: _Solve, outcome: RoundsOutcome) -> dict[str, Any]:
        time_s = run.budget.time_s
        details: dict[str, Any] = {
            "tree": outcome.tree_summary(),
            "rounds": outcome.rounds,
            "fallback": None,
            "constrain": outcome.constrain,
            "weights": outcome.weights,
            "prompt": self._prompt,
            "tree_dot": None,
            "budget": {
                "time_s": time_s,
                "model_share": self._model_share,
                "model_s": None if time_s is None else time_s * self._model_share,
                "model_used_s": self._clock() - run.start,
            },
        }
        if outcome.steps is not None:
            details["stepwise"] = outcome.steps.to_record()
        if outcome.error:
            details["error"] = outcome.error
        return details

    def _write_tree(self, task: Task, outcome: RoundsOutcome, tree_dir: Path) -> dict[str, Any]:
        """Write the last tree's pictures; return the details keys that name them."""
        assert outcome.tree is not None  # noqa: S101 - checked by the caller
        written = write_tree(
            tree_dir,
            f"{re.sub(r'[^A-Za-z0-9_.-]+', '_', task.name)}-{task_digest(task)}",
            outcome.tree,
            outcome.search,
            title=f"{task.name}: {' '.join(str(g) for g in task.goal)}",
        )
        return {"tree_dot": str(written[0]), "tree_images": [str(p) for p in written[1:]]}

    def _found(
        self,
        run: _Solve,
        outcome: RoundsOutcome,
        stats: dict[str, int | float],
        details: dict[str, Any],
    ) -> PlanResult:
        """Report the plan MCTS found on the tree, once it validates."""
        assert outcome.tree is not None and outcome.search is not None  # noqa: S101
        path = outcome.tree.actions_to(outcome.search.path[-1])
        plan = Plan(tuple(PlanStep(a.name, a.args) for a in path))
        report = validate(run.task, plan)
        if not report.valid:  # cannot happen unless the tree is wrong: never report it
            msg = f"internal error: the MCTS path does not validate: {report.describe()}"
            return self._result(run, Status.ERROR, None, stats, details, msg)
        status = Status.SOLVED_SATISFICING
        msg = "MCTS found a plan"
        return self._result(run, status, plan, stats, details, msg, by_model=True)

    def _not_found(
        self,
        run: _Solve,
        outcome: RoundsOutcome,
        stats: dict[str, int | float],
        details: dict[str, Any],
    ) -> PlanResult:
        """Fall back, or say why the tree held no plan and how the rounds ended."""
        search = outcome.search
        why = outcome.error or (
            f"no plan in the sampled tree after {len(outcome.rounds)} round(s)"
            + (f" ({search.outcome.value})" if search else "")
        )
        now = self._clock()
        timed_out = run.deadline is not None and now >= run.deadline
        model_out = run.model_deadline is not None and now >= run.model_deadline
        if model_out and not outcome.rounds and not outcome.error:
            why = "the model's time share ran out before a plan was sampled"
        if self._fallback is not None and not timed_out:
            return self._fall_back(run, stats, details, why)
        status = (
            Status.TIMEOUT
            if timed_out
            or model_out
            or (search is not None and search.outcome is SearchOutcome.TIMEOUT)
            else Status.UNSOLVED_INCOMPLETE
        )
        if outcome.error and not timed_out:
            status = Status.ERROR
        return self._result(run, status, None, stats, details, why)

    def _fall_back(
        self,
        run: _Solve,
        stats: dict[str, int | float],
        details: dict[str, Any],
        why: str,
    ) -> PlanResult:
        assert self._fallback is not None  # noqa: S101 - checked by the caller
        left = None if run.deadline is None else max(run.deadline - self._clock(), 1e-3)
        budget = Budget(time_s=left, memory_mb=run.budget.memory_mb)
        result = self._fallback.solve(run.task, budget)
        details["fallback"] = FALLBACK
        details["fallback_planner"] = self._fallback.name
        details["fallback_status"] = result.status.value
        stats["fallback_used"] = 1
        name = self._fallback.name
        if result.solved and result.plan is not None:
            report = validate(run.task, result.plan)
            if report.valid:
                msg = f"{why}; the fallback planner {name} solved it"
                return self._result(
                    run, result.status, result.plan, stats, details, msg, fallback=True
                )
            why = f"{why}; the fallback's plan does not validate: {report.describe()}"
            return self._result(run, Status.ERROR, None, stats, details, why, fallback=True)
        msg = f"{why}; the fallback planner {name}: {result.status.value}"
        return self._result(run, result.status, None, stats, details, msg, fallback=True)

    def _result(
        self,
        run: _Solve,
        status: Status,
        plan: Plan | None,
        stats: dict[str, int | float],
        details: dict[str, Any],
        message: str,
        *,
        by_model: bool = False,
        fallback: bool = False,
    ) -> PlanResult:
        """Build the result; its model usage is what the ledger booked during this solve."""
        usage = run.mark.usage(self._ledger)
        counted: dict[str, int | float] = dict.fromkeys(_STAT_KEYS, 0)
        counted |= stats
        counted |= {
            "llm_calls": usage.calls,
            "prompt_tokens": usage.prompt_tokens,
            "completion_tokens": usage.completion_tokens,
            "llm_time_s": usage.wall_time_s,
        }
        return PlanResult(
            by_model=by_model,
            status=status,
            plan=plan,
            cost=float(validate(run.task, plan).cost) if plan is not None else None,
            wall_time_s=self._clock() - run.start,
            planner_time_s=None,
            stats=counted,
            planner=self.name,
            config=self._config(),
            message=message,
            details=details,
            fallback=FALLBACK if fallback else None,
            usage=usage,
        )


@dataclass(frozen=True, slots=True)
class _Solve:
    """What one ``solve`` call knows from its start: the task, the budget and the clocks."""

    task: Task
    budget: Budget
    start: float
    mark: UsageMark
    deadline: float | None
    model_deadline: float | None
