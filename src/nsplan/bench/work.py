"""Run one work item: generate its problem, plan it with its method, validate, make the record.

This runs inside a worker process (``python -m nsplan.bench``). A ``WorkContext`` keeps what is
worth keeping between items of one worker: parsed domains, built planners and the model, so
that a worker loads the embedded model once, not once per problem.

Success is decided here, by nsplan's validator on the *original* task, never by the
planner's word: a planner that reports a plan which does not validate is a failure with
stage ``validation``.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from nsplan import __version__
from nsplan.bench.config import WorkItem
from nsplan.bench.methods import build_planner

if TYPE_CHECKING:
    from nsplan.llm import LanguageModel
    from nsplan.model import Domain
    from nsplan.planners import Planner

__all__ = ["WorkContext", "failure_record", "run_item"]

#: Stage-time keys of a pipeline PlanResult's stats, and their names in records.
_STAGE_STATS = {
    "time_formulation_s": "formulation",
    "time_decomposition_s": "decomposition",
    "time_planning_s": "planning",
}
_COUNT_STATS = ("subgoals", "llm_calls", "prompt_tokens", "completion_tokens", "llm_time_s")


@dataclass
class WorkContext:
    """What one worker keeps between items: the model and the planners, built on first use."""

    clock: Callable[[], float] = time.perf_counter
    _model: LanguageModel | None = None
    _model_spec: tuple[str | None, str | None, str] | None = None
    _planners: dict[str, Planner] = field(default_factory=dict)
    _domains: dict[str, Domain] = field(default_factory=dict)

    def domain(self, name: str, text: str) -> Domain:
        """Return the parsed domain ``name``: parsed once per worker, problems check against it."""
        if name not in self._domains:
            from nsplan.pddl import parse_domain

            self._domains[name] = parse_domain(text)
        return self._domains[name]

    def model(self, item: WorkItem) -> LanguageModel:
        """Return the item's model (cached wrapper when a cache file is given); not loaded yet."""
        spec = (item.llm, item.cache, item.cache_mode)
        if self._model is None or self._model_spec != spec:
            from nsplan.llm import CachedModel, CacheMode, LLMCache, make_model

            model = make_model(item.llm)
            if item.cache is not None and item.cache_mode != "off":
                model = CachedModel(model, LLMCache(item.cache), CacheMode(item.cache_mode))
            self._model, self._model_spec = model, spec
            self._planners.clear()
        return self._model

    def planner(self, item: WorkItem) -> Planner:
        """Return the planner of the item's method, built once per worker."""
        label = item.method.label
        if label not in self._planners:
            self._planners[label] = build_planner(item.method, self.model(item), item.seed)
        return self._planners[label]


def _base(item: WorkItem) -> dict[str, Any]:
    return {
        "key": item.key,
        "domain": item.domain,
        "n": item.n,
        "index": item.index,
        "seed": item.seed,
        "problem": f"{item.domain}-n{item.n:02d}-s{item.seed}-i{item.index:03d}",
        "method": item.method.label,
        "method_name": item.method.name,
        "params": dict(item.method.params),
        "llm": item.llm,
        "llm_adapter": item.llm_adapter,
        "time_limit_s": item.time_limit_s,
        "memory_mb": item.memory_mb,
        "nsplan_version": __version__,
        "config_hash": item.config_hash,
    }


def failure_record(
    item: WorkItem, stage: str, reason: str, status: str, time_total_s: float
) -> dict[str, Any]:
    """Return the record of an item that produced no plan (timeout, crash, error)."""
    return {
        **_base(item),
        "success": False,
        "pure_success": False,
        "status": status,
        "failure_stage": stage,
        "failure_reason": reason,
        "plan_length": None,
        "plan_cost": None,
        "optimal_length": None,
        "time_total_s": time_total_s,
        "time_stages": {"formulation": None, "decomposition": None, "planning": None},
        "time_validation_s": None,
        "planner_wall_s": None,
        "subgoals": None,
        "llm_calls": None,
        "prompt_tokens": None,
        "completion_tokens": None,
        "llm_time_s": None,
        "fallback": None,
        "plan": None,
    }


def run_item(item: WorkItem, ctx: WorkContext) -> dict[str, Any]:
    """Plan one item and return its record; every failure becomes a record, never a raise."""
    from nsplan.domains import get_domain
    from nsplan.model import validate
    from nsplan.pddl import parse_problem
    from nsplan.planners import Budget

    start = ctx.clock()
    try:
        domain = get_domain(item.domain)
        problem = domain.generate(item.n, item.seed, item.index)
        task = parse_problem(ctx.domain(item.domain, domain.domain_pddl), problem.problem_pddl)
        planner = ctx.planner(item)
        budget = Budget(time_s=item.time_limit_s, memory_mb=item.memory_mb)
        result = planner.solve(task, budget)
    except Exception as exc:  # a record says what went wrong; the sweep goes on
        tail = traceback.format_exc(limit=-4)
        record = failure_record(
            item, "error", f"{type(exc).__name__}: {exc}", "error", ctx.clock() - start
        )
        record["traceback"] = tail
        return record
    v_start = ctx.clock()
    report = validate(task, result.plan) if result.plan is not None else None
    v_time = ctx.clock() - v_start
    success = report is not None and report.valid
    details = dict(result.details)
    stage = details.get("failure_stage")
    reason = details.get("failure_reason") or result.message
    if result.plan is None:
        stage = stage or "planning"
        reason = reason or result.status.value
    elif not success:
        stage, reason = "validation", report.describe() if report else "no plan"
    stats = dict(result.stats)
    fallback = details.get("fallback")
    record = {
        **_base(item),
        "success": success,
        "pure_success": bool(success and details.get("pure_success", not fallback)),
        "status": result.status.value,
        "failure_stage": None if success else stage,
        "failure_reason": None if success else str(reason),
        "plan_length": len(result.plan) if result.plan is not None else None,
        "plan_cost": report.cost if success and report is not None else None,
        "optimal_length": len(result.plan)
        if success and result.plan is not None and result.status.value == "solved-optimal"
        else None,
        "time_total_s": ctx.clock() - start,
        "time_stages": {name: stats.get(key) for key, name in _STAGE_STATS.items()},
        "time_validation_s": v_time,
        "planner_wall_s": result.wall_time_s,
        **{k: stats.get(k) for k in _COUNT_STATS},
        "fallback": fallback,
        "plan": [str(s) for s in result.plan] if result.plan is not None else None,
    }
    if record["time_stages"]["planning"] is None and not stats.get("subgoals"):
        record["time_stages"]["planning"] = result.wall_time_s
    return record
