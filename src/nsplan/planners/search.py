"""In-process planners: one best-first loop over bitset states, the ordering passed in.

Breadth-first search, greedy best-first search and weighted A* differ only in how the open
list is ordered and when states are evaluated (pyperplan's ``astar_search`` with its
``make_open_entry``), so they are one loop (``best_first``) and an ``Ordering`` each:

- ``BREADTH_FIRST``: by depth, first in first out, goal test at generation: shortest plans,
  optimal when every action costs the same. The test oracle for Fast Downward's optimal
  configurations, and the policy data's teacher.
- ``GREEDY``: lazy greedy best-first search with h_FF and FF's helpful actions in a second,
  alternating open list, as in LAMA. A successor enters the open lists with its *parent's*
  heuristic value and is evaluated only when popped, so h_FF runs once per expanded state
  rather than once per generated one (successors outnumber expansions ten to one on the
  sub-problems of a decomposed task, what the pipeline uses it for). Each new best h_FF
  *boosts* the helpful list: the next ``boost`` (1000) picks take it while it holds
  entries, as Fast Downward's lazy search does in lama-first. Measured on Barman-new n = 10
  (30 problems, seed 2026), boosting made the goal agenda's plans a quarter shorter
  (median 138 steps against 180.5) in the same time, and its probes stopped timing out.
- ``weighted(w)``: eager weighted A* (``f = g + w * h_FF``, ties by lower h), reopening a
  state reached more cheaply: slower than greedy search, with shorter plans.

Every search runs on ``task.ground_all()``, which holds every action reachable in the
delete relaxation, so running out of states proves the goal unreachable (``UNSOLVABLE``;
only states with an infinite relaxed distance are pruned, and those are dead ends). The
time budget is checked once per expansion against an injected clock; the memory limit
cannot be enforced in-process, so ``max_states`` caps stored states (``OUT_OF_MEMORY``).

``WeightedAStar`` is the pipeline's sub-problem search: it refuses (``UNSUPPORTED``, at
once) a task that is not mask-exact (see ``nsplan.planners.bitset``), since each state then
costs a decoding and an axiom fixpoint in Python and Fast Downward, its caller's fallback,
handles such tasks natively; ``BreadthFirstSearch`` and ``GreedyBestFirstSearch`` search them.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from nsplan.errors import ConfigError
from nsplan.model import Plan, PlanStep
from nsplan.planners.base import Budget, PlanResult, Status
from nsplan.planners.bitset import BitsetTask
from nsplan.planners.heuristics import FFHeuristic

if TYPE_CHECKING:
    from nsplan.model import Task

__all__ = [
    "BREADTH_FIRST",
    "GREEDY",
    "BreadthFirstSearch",
    "GreedyBestFirstSearch",
    "Ordering",
    "WeightedAStar",
    "best_first",
    "weighted",
]

_INF = float("inf")
_Outcome = tuple[Status, Plan | None, str]
#: Open-list entry: (key, tie-break, insertion count, state, parent, action index).
_Entry = tuple[float, float, int, int, int, int]


@dataclass(frozen=True, slots=True)
class Ordering:
    """How the one loop orders its open list (key ``g_weight * g + h_weight * h``) and evaluates.

    ``lazy`` evaluates a state when it is popped (its parent's h as its key), else when it is
    generated; ``preferred`` alternates with a second list of helpful-action successors;
    ``reopen`` expands a state again when it is reached more cheaply; ``boost`` is how many
    picks in a row the preferred list gets after each new best heuristic value.
    """

    g_weight: float
    h_weight: float
    lazy: bool = False
    preferred: bool = False
    reopen: bool = False
    boost: int = 0

    @property
    def informed(self) -> bool:
        """Tell whether the ordering needs a heuristic."""
        return self.h_weight > 0 or self.preferred


BREADTH_FIRST = Ordering(1.0, 0.0)
GREEDY = Ordering(0.0, 1.0, lazy=True, preferred=True, boost=1000)


def weighted(weight: float) -> Ordering:
    """Return weighted A*'s ordering; ``weight = inf`` is greedy search (``GREEDY``)."""
    return GREEDY if weight == _INF else Ordering(1.0, weight, reopen=True)


def best_first(
    bt: BitsetTask,
    order: Ordering,
    *,
    deadline: float,
    clock: Callable[[], float],
    max_states: int | None,
    stats: dict[str, int | float],
) -> _Outcome:
    """Search ``bt`` in ``order`` until a goal, exhaustion, the deadline or ``max_states``."""
    return _Loop(bt, order, FFHeuristic(bt) if order.informed else None, stats).run(
        deadline, clock, max_states
    )


class _Loop:
    """The open lists, parent links and counters of one run of the best-first loop."""

    def __init__(
        self,
        bt: BitsetTask,
        order: Ordering,
        heuristic: FFHeuristic | None,
        stats: dict[str, int | float],
    ) -> None:
        self.bt, self.order, self.heuristic, self.stats = bt, order, heuristic, stats
        # State -> (parent, action index, g); the initial state's action index is -1.
        self.parent: dict[int, tuple[int, int, int]] = {bt.init: (bt.init, -1, 0)}
        self.main: list[_Entry] = []
        self.preferred: list[_Entry] = []
        self.closed: set[int] = set()
        self.tie = itertools.count()  # first in, first out among equal keys: reproducible
        self.expanded = self.generated = self.evaluated = 0
        self.best = _INF
        self.boost = 0

    def evaluate(self, state: int) -> tuple[float, tuple[int, ...]]:
        if self.heuristic is None:
            return 0.0, ()
        self.evaluated += 1
        return self.heuristic.evaluate(state)

    def run(self, deadline: float, clock: Callable[[], float], max_states: int | None) -> _Outcome:
        bt = self.bt
        try:
            if bt.is_goal(bt.init):
                return Status.SOLVED_SATISFICING, Plan(), ""
            h, helpful = self.evaluate(bt.init)
            if h == _INF:
                return Status.UNSOLVABLE, None, "the goal is unreachable even ignoring deletes"
            self.best = h
            found = self.expand(bt.init, h, helpful)
            turn = 0
            while found is None and (self.main or self.preferred):
                if clock() >= deadline:
                    return Status.TIMEOUT, None, "time limit reached"
                if max_states is not None and len(self.parent) > max_states:
                    return Status.OUT_OF_MEMORY, None, f"state limit of {max_states} reached"
                turn ^= 1
                if self.boost > 0 and self.preferred:
                    self.boost -= 1
                    turn = 1
                use_preferred = (turn and self.preferred) or not self.main
                entry = heapq.heappop(self.preferred if use_preferred else self.main)
                found = self.pop(entry)
            if found is None:
                return Status.UNSOLVABLE, None, "the reachable state space holds no goal state"
            return Status.SOLVED_SATISFICING, self.plan(found), ""
        finally:
            self.stats.update(
                expanded=self.expanded,
                generated=self.generated,
                evaluated=self.evaluated,
                states=len(self.parent),
            )

    def pop(self, entry: _Entry) -> int | None:
        """Expand a popped entry's state; return a goal state if one is found."""
        _, h, _, state, par, i = entry
        if self.order.lazy:
            if state in self.parent:
                return None
            self.parent[state] = (par, i, self.parent[par][2] + 1)
            if self.bt.is_goal(state):
                return state
            h, helpful = self.evaluate(state)
            if h == _INF:
                return None
            if h < self.best:
                self.best = h
                self.boost += self.order.boost
            return self.expand(state, h, helpful)
        if self.order.reopen:
            if state in self.closed:
                return None
            self.closed.add(state)
        return self.expand(state, h, ())

    def expand(self, state: int, h: float, helpful: tuple[int, ...]) -> int | None:
        """Push the successors of ``state``; eagerly, return one that is a goal."""
        self.expanded += 1
        order, parent = self.order, self.parent
        g = parent[state][2] + 1
        successors = self.bt.successors(state)
        self.generated += len(successors)
        if order.lazy:
            good = set(helpful)
            key = order.g_weight * g + order.h_weight * h
            for i, child in successors:
                entry = (key, 0 if i in good else 1, next(self.tie), child, state, i)
                heapq.heappush(self.main, entry)
                if i in good and order.preferred:
                    heapq.heappush(self.preferred, entry)
            return None
        for i, child in successors:
            old = parent.get(child)
            if old is not None and (not order.reopen or old[2] <= g):
                continue
            parent[child] = (state, i, g)
            # Testing at generation keeps breadth-first plans shortest: all of this
            # layer's states come before any of the next one's.
            if self.bt.is_goal(child):
                return child
            self.closed.discard(child)
            hc, _ = self.evaluate(child)
            if hc < _INF:  # an infinite relaxed distance is a real dead end
                key = order.g_weight * g + order.h_weight * hc
                heapq.heappush(self.main, (key, hc, next(self.tie), child, state, i))
        return None

    def plan(self, state: int) -> Plan:
        steps: list[PlanStep] = []
        state, i, _ = self.parent[state]
        while i >= 0:
            act = self.bt.actions[i]
            steps.append(PlanStep(act.name, act.args))
            state, i, _ = self.parent[state]
        return Plan(tuple(reversed(steps)))


class _BestFirstPlanner:
    """A planner over ``best_first``: limits, refusals and the result record."""

    name = "search"

    def __init__(
        self,
        order: Ordering,
        *,
        max_states: int | None,
        clock: Callable[[], float],
        exact_only: bool = False,
        optimal: bool = False,
        config: str | None = None,
    ) -> None:
        if max_states is not None and max_states < 1:
            raise ConfigError(f"max_states must be positive, got {max_states}")
        self._order = order
        self._max_states = max_states
        self._clock = clock
        self._exact_only = exact_only
        self._optimal = optimal
        self._config = config or self.name

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Search for a plan of ``task`` within ``budget``'s time (and the state limit)."""
        start = self._clock()
        deadline = _INF if budget.time_s is None else start + budget.time_s
        if self._exact_only and task.domain.axioms:
            return self._refuse("derived predicates", start)  # refused before grounding
        bt = BitsetTask(task)
        stats: dict[str, int | float] = {"ground_actions": len(bt.actions)}
        stats["grounding_time_s"] = self._clock() - start
        refused = bt.unsupported() if self._exact_only else None
        if refused is not None:
            return self._refuse(refused, start)
        status, plan, message = best_first(
            bt,
            self._order,
            deadline=deadline,
            clock=self._clock,
            max_states=self._max_states,
            stats=stats,
        )
        cost: float | None = None
        if plan is not None:
            costs = {a.cost for a in bt.actions}
            cost = float(sum(task.ground(s.name, s.args).cost for s in plan))
            if self._optimal and status is Status.SOLVED_SATISFICING:
                if len(costs) <= 1:
                    status = Status.SOLVED_OPTIMAL
                else:
                    message = "shortest plan; actions have different costs, so maybe not cheapest"
        wall = self._clock() - start
        return PlanResult(
            status,
            plan=plan,
            cost=cost,
            wall_time_s=wall,
            planner_time_s=wall,
            stats=stats,
            planner=self.name,
            config=self._config,
            message=message,
        )

    def _refuse(self, what: str, start: float) -> PlanResult:
        return PlanResult(
            Status.UNSUPPORTED,
            wall_time_s=self._clock() - start,
            planner=self.name,
            config=self._config,
            message=f"{what} are not supported by the in-process search",
        )


class BreadthFirstSearch(_BestFirstPlanner):
    """Breadth-first search: shortest plans, optimal when every action costs the same."""

    name = "bfs"

    def __init__(
        self, *, max_states: int | None = None, clock: Callable[[], float] = time.perf_counter
    ) -> None:
        super().__init__(BREADTH_FIRST, max_states=max_states, clock=clock, optimal=True)


class GreedyBestFirstSearch(_BestFirstPlanner):
    """Lazy greedy best-first search with h_FF and helpful actions (``GREEDY``), any task."""

    name = "gbfs"

    def __init__(
        self, *, max_states: int | None = None, clock: Callable[[], float] = time.perf_counter
    ) -> None:
        super().__init__(GREEDY, max_states=max_states, clock=clock)


class WeightedAStar(_BestFirstPlanner):
    """The pipeline's search: ``weighted(weight)`` on mask-exact tasks, others refused.

    ``weight = inf`` (what the pipeline uses) is ``GREEDY``; a finite weight is eager
    weighted A*. ``max_states`` caps stored states (``OUT_OF_MEMORY``), which is how tests
    give a sub-problem a budget too small for it without depending on the machine's speed.
    """

    name = "wastar"

    def __init__(
        self,
        *,
        weight: float = 1.0,
        max_states: int | None = 200_000,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if not weight >= 1.0:
            raise ConfigError(f"search weight must be >= 1, got {weight}")
        config = (
            "gbfs(h=ff,preferred=helpful,boost=1000)"
            if weight == _INF
            else f"wastar(w={weight:g},h=ff)"
        )
        super().__init__(
            weighted(weight), max_states=max_states, clock=clock, exact_only=True, config=config
        )
