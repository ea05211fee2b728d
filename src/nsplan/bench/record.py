"""One record of a sweep, as one dataclass: what ran, on what, and what came of it.

Every record in RUNDIR/results.jsonl is a ``RunRecord.to_record()``: a finished run
(``RunRecord.of_result``) and a run that produced no plan because something outside the
planner went wrong (``RunRecord.lost``: a time-out of the worker, a crash, an error) have
the same fields, so a report never meets a key that only some records carry. Success is
the validator's verdict; for a method that plans with the model (``plans_with_model``) it
splits into pure (every action from the model: ``PlanResult.by_model``) and assisted,
and for the others both are None.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from nsplan import __version__

if TYPE_CHECKING:
    from nsplan.bench.config import WorkItem
    from nsplan.model import ValidationReport
    from nsplan.planners import ModelUsage, PlanResult

__all__ = ["RunRecord"]

#: Stage-time keys of a pipeline PlanResult's stats, and their names in records.
_STAGE_STATS = {
    "time_formulation_s": "formulation",
    "time_decomposition_s": "decomposition",
    "time_planning_s": "planning",
}


@dataclass(frozen=True, slots=True)
class RunRecord:
    """A run's record; ``to_record`` is the JSON line written for it."""

    item: WorkItem
    status: str
    success: bool
    failure_stage: str | None
    failure_reason: str | None
    time_total_s: float
    problem_hash: str | None = None
    llm_identity: dict[str, Any] | None = None
    pure: bool | None = None
    #: The model calls the run booked to the worker's ledger (None: the run was lost).
    usage: ModelUsage | None = None
    plan: tuple[str, ...] | None = None
    plan_cost: float | None = None
    optimal: bool = False
    time_stages: dict[str, float | None] = field(
        default_factory=lambda: dict.fromkeys(_STAGE_STATS.values())
    )
    time_validation_s: float | None = None
    planner_wall_s: float | None = None
    subgoals: int | None = None
    solved_by: dict[str, int] | None = None
    fallback: str | None = None
    traceback: str | None = None

    @classmethod
    def lost(
        cls,
        item: WorkItem,
        stage: str,
        reason: str,
        status: str,
        time_total_s: float,
        **known: Any,
    ) -> RunRecord:
        """Return the record of a run that produced no plan (time-out, crash, error)."""
        return cls(item, status, False, stage, reason, time_total_s, **known)

    @classmethod
    def of_result(
        cls,
        item: WorkItem,
        result: PlanResult,
        report: ValidationReport | None,
        *,
        time_total_s: float,
        time_validation_s: float,
        **known: Any,
    ) -> RunRecord:
        """Return the record of a finished ``solve``; success is the validator's ``report``."""
        success = report is not None and report.valid
        stage, reason = result.failure_stage, result.failure_reason
        if result.plan is not None and not success:
            stage, reason = "validation", report.describe() if report else "no plan"
        stats = dict(result.stats)
        times: dict[str, float | None] = {
            name: stats.get(key) for key, name in _STAGE_STATS.items()
        }
        if times["planning"] is None and not stats.get("subgoals"):
            times["planning"] = result.wall_time_s
        subgoals = stats.get("subgoals")
        return cls(
            item,
            result.status.value,
            success,
            None if success else stage or "planning",
            None if success else str(reason or result.message or result.status.value),
            time_total_s,
            pure=bool(success and result.by_model),
            plan=tuple(str(s) for s in result.plan) if result.plan is not None else None,
            plan_cost=report.cost if success and report is not None else None,
            optimal=success and result.status.value == "solved-optimal",
            time_stages=times,
            time_validation_s=time_validation_s,
            planner_wall_s=result.wall_time_s,
            subgoals=int(subgoals) if subgoals is not None else None,
            solved_by=result.solved_by.to_record() if result.solved_by is not None else None,
            fallback=result.fallback,
            **known,
        )

    def to_record(self) -> dict[str, Any]:
        """Return the JSON-able record (the keys reports read)."""
        item, method = self.item, self.item.method
        model_plans = method.plans_with_model
        pure = bool(self.pure) if model_plans else None
        usage = self.usage
        record: dict[str, Any] = {
            "key": item.key,
            "domain": item.domain,
            "n": item.n,
            "index": item.index,
            "seed": item.seed,
            "problem": _problem_name(item),
            "problem_file": item.problem_file,
            "method": method.label,
            "method_name": method.name,
            "params": dict(method.raw),
            "llm": item.llm,
            "llm_adapter": item.llm_adapter,
            "llm_identity": self.llm_identity,
            "time_limit_s": item.time_limit_s,
            "memory_mb": item.memory_mb,
            "nsplan_version": __version__,
            "config_hash": item.config_hash,
            "method_params": dict(method.params),
            "plans_with_model": model_plans,
            "problem_hash": self.problem_hash,
            "success": self.success,
            "pure_success": pure,
            "assisted_success": bool(self.success and not pure) if model_plans else None,
            "status": self.status,
            "failure_stage": self.failure_stage,
            "failure_reason": self.failure_reason,
            "plan_length": len(self.plan) if self.plan is not None else None,
            "plan_cost": self.plan_cost,
            "optimal_length": len(self.plan) if self.optimal and self.plan is not None else None,
            "time_total_s": self.time_total_s,
            "time_stages": dict(self.time_stages),
            "time_validation_s": self.time_validation_s,
            "planner_wall_s": self.planner_wall_s,
            "subgoals": self.subgoals,
            "solved_by": self.solved_by,
            "llm_calls": usage.calls if usage else None,
            "prompt_tokens": usage.prompt_tokens if usage else None,
            "completion_tokens": usage.completion_tokens if usage else None,
            "llm_time_s": usage.wall_time_s if usage else None,
            "llm_stages": {name: _stage(u) for name, u in usage.stages} if usage else None,
            "fallback": self.fallback,
            "plan": list(self.plan) if self.plan is not None else None,
        }
        if self.traceback is not None:
            record["traceback"] = self.traceback
        return record


def _problem_name(item: WorkItem) -> str:
    """Name the problem: a generated one by its seed and index, a suite's by its file."""
    if item.problem_file is not None:
        return f"{item.domain}/instance-{item.index}"
    return f"{item.domain}-n{item.n:02d}-s{item.seed}-i{item.index:03d}"


def _stage(usage: ModelUsage) -> dict[str, Any]:
    """Return one ledger stage's counts as records hold them."""
    return {
        "calls": usage.calls,
        "samples": usage.samples,
        "cached_samples": usage.cached_samples,
        "prompt_tokens": usage.prompt_tokens,
        "completion_tokens": usage.completion_tokens,
        "wall_time_s": usage.wall_time_s,
    }
