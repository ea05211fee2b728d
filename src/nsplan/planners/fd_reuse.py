"""Fast Downward for subgoals: translate once per problem, then run only the search per call.

The subgoal planner asks Fast Downward once per subgoal, and a whole driver run spends most
of its time in the translator (Barman-new n = 10: about 1 s of 1.6 s, the search 0.05-0.8 s).
A sub-problem differs from its problem only in its init and goal, so ``FastDownwardReuse``
translates the first sub-problem of a problem (with ``--keep-unimportant-variables``, so that
subgoal facts outside that call's goal keep their variables), keeps the translation, and
answers every later sub-problem by writing its init and goal into the kept task
(``nsplan.planners.fd_sas``) and running the driver on that ``.sas`` file: the search alone,
with the same alias, process runner, limits, statuses and plan reading as ``FastDownward``
(whose code it calls). The translation runs under the runner and the budget too: its time
counts against the call that made it.

A sub-problem the kept translation cannot stand for (a state atom with no SAS fact, two true
atoms of one variable, a goal literal no (variable, value) pair says) is planned the
translate-every-time way for that call, and ``details["translate"]`` says why.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from nsplan.errors import ConfigError
from nsplan.planners.base import Budget, PlanResult
from nsplan.planners.fast_downward import FastDownward
from nsplan.planners.fd_output import classify_exit, parse_log
from nsplan.planners.fd_sas import SASEncodingError, SASTask

if TYPE_CHECKING:
    from nsplan.model import Atom, Task

__all__ = ["TRANSLATE_OPTIONS", "FastDownwardReuse", "translation_key"]

#: Translator options of a kept translation: keep every variable, not only those the
#: translated call's goal depends on, since later subgoals ask for others.
TRANSLATE_OPTIONS = ("--keep-unimportant-variables",)

_Key = tuple[Any, ...]


@dataclass(frozen=True, slots=True)
class _Translation:
    sas: SASTask
    constants: frozenset[Atom]


def translation_key(task: Task) -> _Key:
    """Return what a translation of ``task`` depends on, apart from its init and goal.

    The domain text, the objects (and their types), the static facts, and the numeric
    values and metric (action costs). These fix the grounding: which actions exist, with
    which preconditions, effects and costs. The rest of the init only decides which facts
    and actions are reachable, and the goal is rewritten per call. Sub-problems of one
    problem share this key (no action changes a static fact). So may two problems that
    differ only in their fluent init; that is safe because each call checks that its state
    is one the kept translation stands for (``nsplan.planners.fd_sas``: every atom a SAS
    fact or a constant of the translation, one value per variable, the mutex groups kept),
    which places it within the translation's reach, and plans it afresh otherwise.
    """
    return (
        task.domain_pddl,
        tuple(sorted(task.objects.items())),
        task.static_facts,
        tuple(sorted(task.numeric.items())),
        task.metric,
    )


class FastDownwardReuse:
    """Fast Downward with one translation per problem and a search-only run per call.

    Takes ``FastDownward``'s arguments (an ``alias`` or a free-form ``search``, the driver,
    the temp-dir root, the clock, the environment). ``cache_size`` bounds how many
    translations are kept (least recently used dropped first); the cache lives in this
    object and is safe to share between threads.
    """

    name = "fd"

    def __init__(self, *args: Any, cache_size: int = 4, **kwargs: Any) -> None:
        if cache_size < 1:
            raise ConfigError(f"cache_size must be at least 1, got {cache_size}")
        self._fd = FastDownward(*args, **kwargs)
        self.config = self._fd.config
        self.driver = self._fd.driver
        self._cache: OrderedDict[_Key, _Translation] = OrderedDict()
        self._cache_size = cache_size
        self._lock = threading.Lock()
        self._clock = self._fd.clock

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Solve ``task`` within ``budget`` on the kept translation of its problem."""
        fd = self._fd
        fd.check_budget(budget)
        start = self._clock()
        if task.goal_condition is not None:
            return self._fallback(task, budget, start, "the goal is not a conjunction of literals")
        key = translation_key(task)
        with self._lock:
            kept = self._cache.get(key)
            if kept is not None:
                self._cache.move_to_end(key)
        if kept is None:
            return self._translate_and_solve(task, budget, key, start)
        try:
            text = kept.sas.encode(task.init, task.goal, kept.constants)
        except SASEncodingError as exc:
            return self._fallback(task, budget, start, str(exc))
        with fd.workspace() as ws:
            ws.write("output.sas", text)
            result = fd.run_in(ws, ("output.sas",), budget, start)
        return _with_details(result, {"mode": "once", "translation": "kept"})

    def _translate_and_solve(
        self, task: Task, budget: Budget, key: _Key, start: float
    ) -> PlanResult:
        """Translate ``task``, keep the translation if it can stand for others, search it."""
        fd = self._fd
        with fd.workspace() as ws:
            ws.write("domain.pddl", task.domain_pddl)
            ws.write("problem.pddl", task.problem_pddl())
            run = fd.translate_in(ws, budget, TRANSLATE_OPTIONS)
            translate_stats = parse_log(run.stdout)
            if run.returncode != 0 or run.timed_out:
                return _with_details(
                    fd.result_of(run, budget, ws.path, start),
                    {"mode": "once", "translation": "failed"},
                )
            text = (ws.path / "output.sas").read_text(encoding="utf-8")
            kept = _keepable(text, task)
            if kept is not None:
                with self._lock:
                    self._cache[key] = kept
                    while len(self._cache) > self._cache_size:
                        self._cache.popitem(last=False)
            left = _left(budget, self._clock() - start)
            if left is None:
                return self._out_of_time(start, {"mode": "once", "translation": "fresh"})
            # This call's own translation, as the translator wrote it: search it unchanged.
            result = fd.run_in(ws, ("output.sas",), left, start)
        stats = {**result.stats, "translate_time_s": translate_stats.get("translate_time_s", 0.0)}
        planner_time = translate_stats.get("planner_time_s")
        if result.planner_time_s is not None and planner_time is not None:
            result = replace(result, planner_time_s=result.planner_time_s + planner_time)
        details = {"mode": "once", "translation": "fresh", "kept": kept is not None}
        return _with_details(replace(result, stats=stats), details)

    def _fallback(self, task: Task, budget: Budget, start: float, why: str) -> PlanResult:
        """Plan ``task`` the translate-every-time way (``FastDownward.solve``)."""
        details = {"mode": "once", "translation": "fallback", "why": why}
        left = _left(budget, self._clock() - start)
        if left is None:
            return self._out_of_time(start, details)
        return _with_details(self._fd.solve_pddl(task, left, start), details)

    def _out_of_time(self, start: float, translate: dict[str, Any]) -> PlanResult:
        """Return a timeout for a call whose budget ran out between two driver runs."""
        status, message = classify_exit(None, True)
        return PlanResult(
            status,
            wall_time_s=self._clock() - start,
            planner=self.name,
            config=self.config.name,
            message=message,
            details={"translate": translate},
        )


def _keepable(text: str, task: Task) -> _Translation | None:
    """Return the translation of ``task`` if its own init and goal read back through it.

    The translator writes a trivial task when it finds the goal unreachable or already
    reached; such a translation stands for no other sub-problem and is not kept.
    """
    try:
        sas = SASTask.read(text)
        constants = sas.constants(task.init)
        sas.encode(task.init, task.goal, constants)
    except SASEncodingError:
        return None
    return _Translation(sas, constants)


def _left(budget: Budget, used_s: float) -> Budget | None:
    """Return the budget left after ``used_s`` seconds; None when the time is up."""
    if budget.time_s is None:
        return budget
    left = budget.time_s - used_s
    if left <= 0:
        return None
    return Budget(time_s=left, memory_mb=budget.memory_mb)


def _with_details(result: PlanResult, translate: dict[str, Any]) -> PlanResult:
    return replace(result, details={**result.details, "translate": translate})
