"""The bookkeeping of one pipeline run: what happened per subgoal, the stats and the trace.

A ``SolveRun`` is the mutable record of one ``NeuroSymbolicPlanner.solve`` call (never
shared between calls): the subgoal loop appends to it, and at the end it is turned into the
result's stats (``run_stats``, keys ``STATS_KEYS``) and its trace (``run_trace``, schema
``TRACE_SCHEMA``; see ``docs/pipeline.md``). Statuses stay ``Status`` values here; only the
trace writes their ``value``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from nsplan.planners.base import SolvedBy, Status

if TYPE_CHECKING:
    from nsplan.model import Plan, Task
    from nsplan.planners.base import ModelUsage

__all__ = [
    "STATS_KEYS",
    "TRACE_SCHEMA",
    "BudgetSplit",
    "SolveRun",
    "TraceHead",
    "jsonable",
    "run_stats",
    "run_trace",
]

TRACE_SCHEMA = "nsplan.pipeline.trace/1"
STATS_KEYS = (
    "subgoals",
    "time_decomposition_s",
    "time_planning_s",
    "time_validation_s",
    "llm_calls",
    "prompt_tokens",
    "completion_tokens",
    "llm_time_s",
    "model_subgoals",
    "symbolic_subgoals",
    "fallback_subgoals",
    "redecompositions",
)


@dataclass(frozen=True, slots=True)
class BudgetSplit:
    """How a run's time limit is shared: ``decomposition_share`` None means no share."""

    limit_s: float | None
    decomposition_share: float | None

    def to_record(self, decomposition_used_s: float, planning_used_s: float) -> dict[str, Any]:
        """Return the trace's ``budget`` entry."""
        share = self.decomposition_share
        return {
            "time_limit_s": self.limit_s,
            # None: the decomposition may use all the time left (no fallback).
            "decomposition_share": share,
            "decomposition_s": None
            if share is None or self.limit_s is None
            else share * self.limit_s,
            "decomposition_used_s": decomposition_used_s,
            "planning_used_s": planning_used_s,
        }


@dataclass
class SolveRun:
    """Mutable bookkeeping of one ``solve`` call (never shared between calls).

    ``subgoals`` are the trace's records of the sub-problems, by id; ``status_of`` holds the
    subgoal planner's status of each record that was planned, by the same id, so the loop
    reads statuses as values, not back from the trace's strings.
    """

    task: Task
    deadline: float | None
    limit_s: float | None
    memory_mb: int | None
    clock: Callable[[], float]
    subgoals: list[dict[str, Any]] = field(default_factory=list)
    status_of: dict[int, Status] = field(default_factory=dict)
    plans: list[Plan] = field(default_factory=list)
    statuses: list[Status] = field(default_factory=list)
    decompositions: list[dict[str, Any]] = field(default_factory=list)
    time_decomposition: float = 0.0
    time_planning: float = 0.0
    fallback_subgoals: int = 0
    #: Sub-plans made by the subgoal planner itself, by who made their actions.
    model_subgoals: int = 0
    symbolic_subgoals: int = 0
    redecompositions: int = 0
    backtracks: int = 0
    #: Times the goal was planned undivided after a dead end (``rescue``).
    rescues: int = 0
    fallbacks: list[str] = field(default_factory=list)
    failure_stage: str | None = None
    failure_reason: str | None = None
    #: Whether the failure recorded is running out of time (the result is then a TIMEOUT).
    failure_timed_out: bool = False
    #: Whether a subgoal planner proved part of the task's goal unreachable from its initial
    #: state: the task has no plan (the result is then UNSOLVABLE).
    proven_unsolvable: bool = False
    #: Failed model calls of this run (from the ledger), by stage.
    model_errors: list[dict[str, str]] = field(default_factory=list)

    def remaining(self) -> float | None:
        """Return the seconds left (None: no limit)."""
        return None if self.deadline is None else self.deadline - self.clock()

    def fail(self, stage: str, reason: str, *, timed_out: bool = False) -> None:
        """Record the first failure of the run (later ones follow from it)."""
        if self.failure_stage is None:
            self.failure_stage, self.failure_reason = stage, reason
            self.failure_timed_out = timed_out

    def clear_failure(self) -> None:
        """Forget the failure recorded: the loop recovered from it (skipped or backtracked)."""
        self.failure_stage = self.failure_reason = None
        self.failure_timed_out = False

    def solved_by(self) -> SolvedBy:
        """Return who made the sub-plans, counted by sub-problem."""
        return SolvedBy(
            model=self.model_subgoals,
            symbolic=self.symbolic_subgoals,
            fallback=self.fallback_subgoals,
            resplit=self.redecompositions,
        )

    def by_model(self) -> bool:
        """Tell whether every sub-plan's actions came from the model (the paper's pure success).

        None from a symbolic planner, no failed subgoal re-split or handed to a fallback.
        """
        return (
            self.model_subgoals > 0
            and self.symbolic_subgoals == 0
            and self.fallback_subgoals == 0
            and self.redecompositions == 0
        )


def run_stats(
    run: SolveRun, time_validation: float, usage: ModelUsage | None
) -> dict[str, int | float]:
    """Return the result's stats (``STATS_KEYS`` and ``backtracks``); usage from the ledger."""
    planned = sum(1 for r in run.subgoals if r.get("action") not in ("redecomposed", "backtracked"))
    return {
        "subgoals": planned,
        "time_decomposition_s": run.time_decomposition,
        "time_planning_s": run.time_planning,
        "time_validation_s": time_validation,
        "llm_calls": usage.calls if usage is not None else 0,
        "prompt_tokens": usage.prompt_tokens if usage is not None else 0,
        "completion_tokens": usage.completion_tokens if usage is not None else 0,
        "llm_time_s": usage.wall_time_s if usage is not None else 0.0,
        "model_subgoals": run.model_subgoals,
        "symbolic_subgoals": run.symbolic_subgoals,
        "fallback_subgoals": run.fallback_subgoals,
        "redecompositions": run.redecompositions,
        "backtracks": run.backtracks,
        "rescues": run.rescues,
    }


@dataclass(frozen=True, slots=True)
class TraceHead:
    """What a trace says about the method itself: its name, config, budget split, ledger."""

    method: str
    config: str
    split: BudgetSplit
    usage_record: dict[str, Any] | None


def run_trace(
    head: TraceHead,
    run: SolveRun,
    plan: Plan | None,
    raw_length: int,
    verdict: dict[str, Any] | None,
    stats: dict[str, int | float],
    improvement: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Return the run's trace (``TRACE_SCHEMA``); ``plan`` is the validated plan or None.

    ``improvement`` is the plan improver's record (None: no improver); the steps it saved
    are not counted as eliminated.
    """
    task = run.task
    improved = improvement["improved_steps"] if improvement is not None else 0
    return {
        "schema": TRACE_SCHEMA,
        "method": head.method,
        "config": head.config,
        "task": task.name,
        "domain": task.domain_name,
        "decompositions": run.decompositions,
        "subgoals": run.subgoals,
        "aggregation": {
            "joined_length": raw_length,
            "eliminated": raw_length - len(plan) - improved if plan is not None else None,
        },
        "improvement": improvement,
        "validation": verdict,
        "verdict": {
            "success": plan is not None,
            "plan_length": len(plan) if plan is not None else None,
            "plan": [str(s) for s in plan] if plan is not None else None,
            "failure_stage": None if plan is not None else run.failure_stage,
            "failure_reason": None if plan is not None else run.failure_reason,
        },
        "usage": head.usage_record,
        "model_errors": run.model_errors,
        "budget": head.split.to_record(run.time_decomposition, run.time_planning),
        "stats": dict(stats),
    }


def jsonable(value: Any) -> Any:
    """Return ``value`` with mappings and sequences turned into plain JSON types."""
    if isinstance(value, dict) or hasattr(value, "items"):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return str(value)
