"""``NsplanPlanner``: any nsplan method as a unified-planning ``OneshotPlanner``.

UP builds the engine with the user's ``params`` as keyword arguments
(``OneshotPlanner(name="nsplan", params={"method": "fd"})``), so a bad method spec or model
spec is refused there, before any problem is given. Each ``solve`` writes the problem as
PDDL (``nsplan.up.convert``), builds the method afresh with the engine's seed (so two
solves of one problem give the same plan), runs it under UP's ``timeout`` and maps nsplan's
status onto UP's: the harness's statuses and UP's say the same things, so nothing is
guessed. A language model is built only for a method that asks one, once per engine (its
weights load at its first call), and closed when the engine is (``with OneshotPlanner(...)
as planner``).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from unified_planning.engines import (
    Engine,
    LogLevel,
    LogMessage,
    OptimalityGuarantee,
    PlanGenerationResult,
    PlanGenerationResultStatus,
)
from unified_planning.engines.mixins import OneshotPlannerMixin
from unified_planning.exceptions import UPException
from unified_planning.model import Problem

from nsplan.errors import ConfigError, NsplanError, UnsupportedPDDLError
from nsplan.pipeline.methods import make_method, resolve_method
from nsplan.planners.base import Budget, PlanResult, Status
from nsplan.up.capabilities import NsplanKinds, unsupported_features
from nsplan.up.convert import translate

if TYPE_CHECKING:
    from nsplan.llm import LanguageModel, WatchedModel

__all__ = ["DEFAULT_METHOD", "NsplanPlanner"]

#: The method a plain ``OneshotPlanner(name="nsplan")`` runs: the agenda decomposition with
#: nsplan's symbolic subgoal planner, which needs no language model.
DEFAULT_METHOD = "symbolic:decomposer=agenda"

_UP = PlanGenerationResultStatus
#: nsplan's status -> UP's. Both keep "proved unsolvable" apart from "gave up".
_STATUS: Mapping[Status, Any] = {
    Status.SOLVED_OPTIMAL: _UP.SOLVED_OPTIMALLY,
    Status.SOLVED_SATISFICING: _UP.SOLVED_SATISFICING,
    Status.UNSOLVABLE: _UP.UNSOLVABLE_PROVEN,
    Status.UNSOLVED_INCOMPLETE: _UP.UNSOLVABLE_INCOMPLETELY,
    Status.TIMEOUT: _UP.TIMEOUT,
    Status.OUT_OF_MEMORY: _UP.MEMOUT,
    Status.UNSUPPORTED: _UP.UNSUPPORTED_PROBLEM,
    Status.ERROR: _UP.INTERNAL_ERROR,
}
_PARAMS = ("method", "llm", "seed", "memory_mb")
#: nsplan's methods plan towards goal literals; a goal with a quantified or disjunctive part
#: (read by nsplan, and judged by its validator) would come back as a plan that misses it.
_GOAL_CONDITION = (
    "nsplan's methods plan for goals that are conjunctions of literals, and this goal has "
    "a quantified or disjunctive part (forall, exists, or, imply)"
)


class NsplanPlanner(NsplanKinds, Engine, OneshotPlannerMixin):  # type: ignore[misc]  # UP is untyped
    """Plan a UP problem with one nsplan method.

    Parameters (UP's ``params``): ``method``, an nsplan method spec (default
    ``DEFAULT_METHOD``; ``"fd"``, ``"mcts:ns=3"``, ... as ``nsplan plan --method``);
    ``llm``, the model spec for a method that uses one (default: ``$NSPLAN_LLM``, else the
    embedded model), or a ``LanguageModel`` the caller owns; ``seed`` (default 0);
    ``memory_mb``, the memory limit of Fast Downward's process (default none).
    """

    def __init__(
        self,
        method: str = DEFAULT_METHOD,
        llm: str | LanguageModel | None = None,
        seed: int = 0,
        memory_mb: int | None = None,
        **unknown: Any,
    ) -> None:
        Engine.__init__(self)
        OneshotPlannerMixin.__init__(self)
        if unknown:
            names = ", ".join(sorted(unknown))
            raise ConfigError(f"nsplan engine: unknown parameter {names}; known: {_PARAMS}")
        if not isinstance(method, str):
            raise ConfigError(f"nsplan engine: method must be a spec string, not {method!r}")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise ConfigError(f"nsplan engine: seed must be an integer, not {seed!r}")
        self._method = resolve_method(method)
        self._seed = seed
        self._memory_mb = Budget(memory_mb=memory_mb).memory_mb  # checked now
        spec = _model_spec(llm, self._method.uses_model)  # a bad spec is refused for any method
        self._owns_model = False
        self._model: WatchedModel | None = None
        if self._method.uses_model:  # built now (a missing file is refused here), loaded later
            from nsplan.llm import LanguageModel, WatchedModel, make_model

            self._owns_model = not isinstance(llm, LanguageModel)
            self._model = WatchedModel(llm if isinstance(llm, LanguageModel) else make_model(spec))

    @property
    def name(self) -> str:
        """Return the engine's name with its method, as results and credits show it."""
        return f"nsplan ({self._method.label})"

    @staticmethod
    def satisfies(optimality_guarantee: Any) -> bool:
        """Promise satisficing plans only: only some methods (``fd``'s default) are optimal."""
        return bool(optimality_guarantee == OptimalityGuarantee.SATISFICING)

    def destroy(self) -> None:
        """Close the model this engine built (UP calls this at the end of ``with``)."""
        if self._model is not None:
            model, self._model = self._model, None
            if self._owns_model:  # a caller's own model is the caller's to close
                model.close()

    def _solve(
        self,
        problem: Any,
        heuristic: Any = None,
        timeout: float | None = None,
        output_stream: Any = None,
    ) -> Any:
        return self._solve_with_params(problem, heuristic, timeout, output_stream)

    def _solve_with_params(
        self,
        problem: Any,
        heuristic: Any = None,
        timeout: float | None = None,
        output_stream: Any = None,
        warm_start_plan: Any = None,
        **kwargs: Any,
    ) -> Any:
        """Solve ``problem`` within ``timeout`` seconds (None: no limit)."""
        ignored = {"heuristic": heuristic, "output_stream": output_stream}
        ignored |= {"warm_start_plan": warm_start_plan, **kwargs}
        for key in sorted(k for k, v in ignored.items() if v is not None):
            warnings.warn(f"nsplan ignores {key}", UserWarning, stacklevel=3)
        # UP only warns about an unsupported kind when the engine was named; nsplan then
        # refuses it here, so nothing is written or planned for a problem it cannot take.
        refused = _refusal(problem)
        if refused is not None:
            return self._result(_UP.UNSUPPORTED_PROBLEM, [_error(refused)])
        if timeout is not None and not timeout > 0:
            return self._result(_UP.TIMEOUT, [_error(f"time limit {timeout!r} s: nothing ran")])
        budget = Budget(time_s=timeout, memory_mb=self._memory_mb)  # inf is no limit
        try:
            translation = translate(problem)
        except UnsupportedPDDLError as exc:
            return self._result(_UP.UNSUPPORTED_PROBLEM, [_error(f"nsplan refuses it: {exc}")])
        except (NsplanError, UPException) as exc:
            message = f"cannot convert the problem to PDDL: {exc}"
            return self._result(_UP.INTERNAL_ERROR, [_error(message)])
        if translation.task.goal_condition is not None:
            return self._result(_UP.UNSUPPORTED_PROBLEM, [_error(_GOAL_CONDITION)])
        try:
            model = self._watched(budget.time_s)
            planner = make_method(self._method, model=model, seed=self._seed)
            result = planner.solve(translation.task, budget)
        except NsplanError as exc:  # no planning attempted: a missing binary, a model error
            return self._result(_UP.INTERNAL_ERROR, [_error(f"{type(exc).__name__}: {exc}")])
        metrics = _metrics(result, self._method.label)
        if result.plan is None:
            reason = f"{result.failure_stage}: {result.failure_reason}"
            return self._result(_STATUS[result.status], [_error(reason)], metrics)
        try:
            plan = translation.plan_to_up(result.plan)
        except NsplanError as exc:
            return self._result(_UP.INTERNAL_ERROR, [_error(str(exc))], metrics)
        info = LogMessage(LogLevel.INFO, f"{result.planner}: {len(result.plan)} steps")
        return self._result(_STATUS[result.status], [info], metrics, plan)

    def _result(
        self,
        status: Any,
        logs: list[Any],
        metrics: dict[str, str] | None = None,
        plan: Any = None,
    ) -> Any:
        return PlanGenerationResult(status, plan, self.name, metrics=metrics, log_messages=logs)

    def _watched(self, limit: float | None) -> WatchedModel | None:
        """Return the method's model with this solve's deadline on every call (None: none).

        One model per engine, so its weights load once (at its first call) for every solve.
        """
        if self._model is None:
            return None
        from nsplan.llm import Deadline

        self._model.deadline = Deadline.after(limit) if limit is not None else None
        return self._model


def _model_spec(llm: object, needed: bool) -> Any:
    """Check the ``llm`` parameter now, loading nothing; return its parsed spec.

    None for a caller's own model, or when none is given and the method needs none; the
    default (``$NSPLAN_LLM``, else the embedded model) when none is given and it does.
    """
    from nsplan.llm import LanguageModel, default_spec, parse_spec

    if isinstance(llm, LanguageModel):
        return None
    if llm is not None and not isinstance(llm, str):
        raise ConfigError(f"nsplan engine: llm must be a model spec string, not {llm!r}")
    if llm is None and not needed:
        return None
    return parse_spec(llm or default_spec())


def _refusal(problem: Any) -> str | None:
    """Say why nsplan cannot take ``problem`` (None: it can)."""
    if not isinstance(problem, Problem):
        return f"nsplan plans classical problems, not a {type(problem).__name__}"
    features = unsupported_features(problem.kind)
    if features:
        return f"nsplan does not support problems with {', '.join(features)}"
    return None


def _error(text: str) -> Any:
    return LogMessage(LogLevel.ERROR, text)


def _metrics(result: PlanResult, label: str) -> dict[str, str]:
    """Return UP's string metrics: the engine time, as UP's PDDL engines name it, and more."""
    metrics = {
        "engine_internal_time": f"{result.wall_time_s:.6f}",
        "nsplan_method": label,
        "nsplan_status": result.status.value,
    }
    if result.plan is not None:
        metrics["nsplan_plan_length"] = str(len(result.plan))
    if result.usage is not None and (result.usage.calls or result.usage.errors):
        metrics["nsplan_model_calls"] = str(result.usage.calls)
        metrics["nsplan_model_errors"] = str(result.usage.errors)
    return metrics
