"""Run one work item: generate its problem, plan it with its method, validate, make the record.

This runs inside a worker process (``python -m nsplan.bench``). A ``WorkContext`` keeps what is
worth keeping between items of one worker: parsed domains, built planners and the model, so
that a worker loads the embedded model once, not once per problem.

Success is decided here, by nsplan's validator on the *original* task, never by the
planner's word: a planner that reports a plan which does not validate is a failure with
stage ``validation``. For the methods whose actions are meant to come from the model (CoT,
MCTS) a success is *pure* when every action did (``PlanResult.by_model``: no symbolic
fallback, no re-split subgoal) and *assisted* otherwise; other methods have neither.

Model use is counted by one ``UsageLedger`` per worker, which every model call of every
method goes through; a record holds the difference the run made to it.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from nsplan.bench.config import WorkItem
from nsplan.bench.record import RunRecord
from nsplan.llm import UsageLedger, WatchedModel
from nsplan.planners.base import UsageMark

if TYPE_CHECKING:
    from nsplan.llm import LanguageModel
    from nsplan.model import Domain
    from nsplan.planners import Planner

__all__ = ["WorkContext", "failure_record", "run_item"]


@dataclass
class WorkContext:
    """What one worker keeps between items: the model and the planners, built on first use."""

    clock: Callable[[], float] = time.perf_counter
    ledger: UsageLedger = field(default_factory=UsageLedger)
    #: The worker's model with the deadline of the item it runs (set per item), so that a
    #: generation past an item's limit is stopped, not run until the worker is killed.
    _model: WatchedModel | None = None
    _model_spec: tuple[str | None, str | None, str] | None = None
    _planners: dict[str, Planner] = field(default_factory=dict)
    _domains: dict[str, Domain] = field(default_factory=dict)

    def domain(self, name: str, text: str) -> Domain:
        """Return the parsed domain ``name``: parsed once per worker, problems check against it."""
        if name not in self._domains:
            from nsplan.pddl import parse_domain

            self._domains[name] = parse_domain(text)
        return self._domains[name]

    def model(self, item: WorkItem) -> LanguageModel | None:
        """Return the item's model (cached wrapper when a cache file is given), not loaded
        yet; None for a method that asks no model."""
        if item.llm is None:
            return None
        spec = (item.llm, item.cache, item.cache_mode)
        if self._model is None or self._model_spec != spec:
            from nsplan.llm import CachedModel, CacheMode, LLMCache, make_model

            model = make_model(item.llm)
            if item.cache is not None and item.cache_mode != "off":
                model = CachedModel(model, LLMCache(item.cache), CacheMode(item.cache_mode))
            self._model, self._model_spec = WatchedModel(model), spec
            self._planners.clear()
        return self._model

    def set_deadline(self, time_s: float | None) -> None:
        """Bound every model call from now by ``time_s`` seconds (None: no bound)."""
        if self._model is not None:
            from nsplan.llm import Deadline

            self._model.deadline = Deadline.after(time_s) if time_s is not None else None

    def planner(self, item: WorkItem) -> Planner:
        """Return the planner of the item's method, built once per worker."""
        label = item.method.label
        if label not in self._planners:
            from nsplan.pipeline import make_method

            self._planners[label] = make_method(
                item.method, model=self.model(item), seed=item.seed, ledger=self.ledger
            )
        return self._planners[label]


def _problem_hash(item: WorkItem) -> str | None:
    """Hash the item's problem (a few ms), so that a lost run still names what it planned."""
    from nsplan.bench.problems import item_problem_hash

    try:
        return item_problem_hash(item)
    except Exception:  # the record says the run was lost; a missing hash is no second error
        return None


def failure_record(
    item: WorkItem, stage: str, reason: str, status: str, time_total_s: float
) -> dict[str, Any]:
    """Return the record of an item that produced no plan (timeout, crash, error)."""
    lost = RunRecord.lost(
        item, stage, reason, status, time_total_s, problem_hash=_problem_hash(item)
    )
    return lost.to_record()


def run_item(item: WorkItem, ctx: WorkContext) -> dict[str, Any]:
    """Plan one item and return its record; every failure becomes a record, never a raise."""
    from nsplan.bench.problems import item_texts
    from nsplan.model import problem_hash, validate
    from nsplan.pddl import parse_problem
    from nsplan.planners import Budget

    start = ctx.clock()
    mark = UsageMark.of(ctx.ledger)
    identity: dict[str, Any] | None = None
    digest: str | None = None
    try:
        domain_pddl, problem_pddl = item_texts(item)
        task = parse_problem(ctx.domain(item.domain, domain_pddl), problem_pddl)
        digest = problem_hash(task)
        planner = ctx.planner(item)
        model = ctx.model(item)
        identity = model.identity.to_record() if model is not None else None
        ctx.set_deadline(item.time_limit_s)
        try:
            result = planner.solve(task, Budget(time_s=item.time_limit_s, memory_mb=item.memory_mb))
        finally:
            ctx.set_deadline(None)
    except Exception as exc:  # a record says what went wrong; the sweep goes on
        return RunRecord.lost(
            item,
            "error",
            f"{type(exc).__name__}: {exc}",
            "error",
            ctx.clock() - start,
            problem_hash=digest or _problem_hash(item),
            llm_identity=identity,
            usage=mark.usage(ctx.ledger),
            traceback=traceback.format_exc(limit=-4),
        ).to_record()
    v_start = ctx.clock()
    report = validate(task, result.plan) if result.plan is not None else None
    v_time = ctx.clock() - v_start
    return RunRecord.of_result(
        item,
        result,
        report,
        time_total_s=ctx.clock() - start,
        time_validation_s=v_time,
        problem_hash=digest,
        llm_identity=identity,
        usage=mark.usage(ctx.ledger),
    ).to_record()
