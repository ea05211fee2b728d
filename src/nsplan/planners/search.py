"""Pure-Python reference planners over nsplan's own grounded model.

Breadth-first search and greedy best-first search with the FF heuristic. They are small
and slow on purpose: a test oracle (breadth-first plans are shortest, so they check the
optimal configurations of Fast Downward) and a fallback for small tasks where the Fast
Downward binary is unavailable.

Both search ``task.ground_all()``, which holds every action reachable in the delete
relaxation, so running out of states is a proof that the goal is unreachable: both report
``UNSOLVABLE`` then (greedy search prunes only states whose relaxed goal distance is
infinite, which are dead ends in the real task too). The budget's time is checked once per
expansion against an injected clock; the memory limit cannot be enforced in-process, so
``max_states`` caps the number of stored states instead and reports ``OUT_OF_MEMORY``.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections import deque
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

from nsplan.errors import ConfigError
from nsplan.model import GroundAction, Plan, PlanStep, State
from nsplan.planners.base import Budget, PlanResult, Status

if TYPE_CHECKING:
    from nsplan.model import Task
    from nsplan.model.grounding import SuccessorGenerator

_INF = float("inf")
_Parents = dict[State, tuple[State, GroundAction] | None]


class _StateSearch:
    """Shared set-up of the two searches: clock, deadline, limits and result building."""

    name = "search"

    def __init__(
        self, *, max_states: int | None = None, clock: Callable[[], float] = time.perf_counter
    ) -> None:
        if max_states is not None and max_states < 1:
            raise ConfigError(f"max_states must be positive, got {max_states}")
        self._max_states = max_states
        self._clock = clock

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Search for a plan of ``task`` within ``budget``'s time."""
        start = self._clock()
        deadline = _INF if budget.time_s is None else start + budget.time_s
        actions = task.ground_all()
        stats: dict[str, int | float] = {"ground_actions": len(actions)}
        stats["grounding_time_s"] = self._clock() - start
        status, plan, message = self._search(task, deadline, stats)
        cost: float | None = None
        if plan is not None:
            cost = float(sum(task.ground(s.name, s.args).cost for s in plan))
            if status is Status.SOLVED_OPTIMAL and not _uniform_costs(actions):
                status = Status.SOLVED_SATISFICING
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
            config=self.name,
            message=message,
        )

    def _search(
        self, task: Task, deadline: float, stats: dict[str, int | float]
    ) -> tuple[Status, Plan | None, str]:
        raise NotImplementedError

    def _over_budget(self, deadline: float, stored: int) -> tuple[Status, str] | None:
        if self._clock() >= deadline:
            return Status.TIMEOUT, "time limit reached"
        if self._max_states is not None and stored > self._max_states:
            return Status.OUT_OF_MEMORY, f"state limit of {self._max_states} reached"
        return None


class BreadthFirstSearch(_StateSearch):
    """Breadth-first search: shortest plans, optimal when every action costs the same."""

    name = "bfs"

    def _search(
        self, task: Task, deadline: float, stats: dict[str, int | float]
    ) -> tuple[Status, Plan | None, str]:
        succ = task.successor_generator()
        init = task.init
        expanded = generated = 0
        parents: _Parents = {init: None}
        try:
            if task.is_goal(init):
                return Status.SOLVED_OPTIMAL, Plan(), ""
            frontier: deque[State] = deque([init])
            while frontier:
                stop = self._over_budget(deadline, len(parents))
                if stop is not None:
                    return stop[0], None, stop[1]
                state = frontier.popleft()
                expanded += 1
                for action, child in _successors(task, succ, state):
                    generated += 1
                    if child in parents:
                        continue
                    parents[child] = (state, action)
                    # Testing at generation keeps plans shortest: all of this layer's
                    # states come before any of the next one's.
                    if task.is_goal(child):
                        return Status.SOLVED_OPTIMAL, _extract(parents, child), ""
                    frontier.append(child)
            return Status.UNSOLVABLE, None, "the reachable state space holds no goal state"
        finally:
            stats.update(expanded=expanded, generated=generated, states=len(parents))


class GreedyBestFirstSearch(_StateSearch):
    """Eager greedy best-first search guided by the FF (relaxed plan) heuristic."""

    name = "gbfs"

    def _search(
        self, task: Task, deadline: float, stats: dict[str, int | float]
    ) -> tuple[Status, Plan | None, str]:
        succ = task.successor_generator()
        heuristic = FFHeuristic(task)
        init = task.init
        expanded = generated = evaluated = 0
        parents: _Parents = {init: None}
        try:
            if task.is_goal(init):
                return Status.SOLVED_SATISFICING, Plan(), ""
            h0 = heuristic(init)
            evaluated += 1
            if h0 == _INF:
                return Status.UNSOLVABLE, None, "the goal is unreachable even ignoring deletes"
            tie = itertools.count()  # FIFO among equal h: reproducible, no state comparison
            open_list: list[tuple[float, int, State]] = [(h0, next(tie), init)]
            while open_list:
                stop = self._over_budget(deadline, len(parents))
                if stop is not None:
                    return stop[0], None, stop[1]
                _, _, state = heapq.heappop(open_list)
                expanded += 1
                for action, child in _successors(task, succ, state):
                    generated += 1
                    if child in parents:
                        continue
                    parents[child] = (state, action)
                    if task.is_goal(child):
                        return Status.SOLVED_SATISFICING, _extract(parents, child), ""
                    h = heuristic(child)
                    evaluated += 1
                    if h < _INF:  # an infinite relaxed distance is a real dead end
                        heapq.heappush(open_list, (h, next(tie), child))
            return Status.UNSOLVABLE, None, "the reachable state space holds no goal state"
        finally:
            stats.update(
                expanded=expanded, generated=generated, evaluated=evaluated, states=len(parents)
            )


class FFHeuristic:
    """The FF heuristic: the size of a relaxed plan read off the h_add best supporters.

    Negative preconditions and deletes are ignored (the delete relaxation); each conditional
    effect becomes a relaxed operator of its own whose precondition joins the action's and
    the effect's. Atoms are numbered once per task so each evaluation works on ints.

    Derived predicates are approximated: each conjunction of a ground rule's body (see
    ``nsplan.model.axioms``) is a free relaxed operator needing its positive atoms
    (negations ignored), so a derived goal costs what its basic support costs. Plans are
    still exact: the search tests goals and applicability on derived states.
    """

    def __init__(self, task: Task) -> None:
        ids: dict[tuple[str, tuple[str, ...]], int] = {}

        def num(atom: tuple[str, tuple[str, ...]]) -> int:
            return ids.setdefault(atom, len(ids))

        pres: list[tuple[int, ...]] = []
        adds: list[tuple[int, ...]] = []
        for action in task.ground_all():
            parts = [(action.pre_pos, action.add)]
            parts += [(action.pre_pos | e.pre_pos, e.add) for e in action.conditional]
            for condition, added in parts:
                if added:
                    pres.append(tuple(sorted(num(a) for a in condition)))
                    adds.append(tuple(sorted(num(a) for a in added)))
        self._steps = len(pres)  # operators from here on are derived-predicate rules
        if task.axioms is not None:
            for needed, head in task.axioms.relaxed_rules():
                pres.append(tuple(sorted(num(a) for a in needed)))
                adds.append((num(head),))
        self._goal = tuple(sorted({num(lit.atom) for lit in task.goal if lit.positive}))
        self._negative_goal = tuple(lit.atom for lit in task.goal if not lit.positive)
        self._ids: Mapping[tuple[str, tuple[str, ...]], int] = ids
        self._pres = pres
        self._adds = adds
        self._pre_of: list[list[int]] = [[] for _ in ids]
        for op, pre in enumerate(pres):
            for p in pre:
                self._pre_of[p].append(op)
        self._no_pre = [op for op, pre in enumerate(pres) if not pre]

    def __call__(self, state: State) -> float:
        """Return the relaxed plan length from ``state``, or infinity if the goal is unreachable."""
        ids = self._ids
        cost: dict[int, float] = {}
        supporter: dict[int, int] = {}
        heap: list[tuple[float, int]] = []
        for atom in state:
            i = ids.get(atom)
            if i is not None:
                cost[i] = 0.0
                heap.append((0.0, i))
        missing = [len(p) for p in self._pres]
        op_cost = [0.0] * len(self._pres)

        steps = self._steps

        def fire(op: int) -> None:
            c = op_cost[op] + (1.0 if op < steps else 0.0)  # a rule is free, not a step
            for a in self._adds[op]:
                if c < cost.get(a, _INF):
                    cost[a] = c
                    supporter[a] = op
                    heapq.heappush(heap, (c, a))

        for op in self._no_pre:
            fire(op)
        goals_left = {g for g in self._goal if g not in cost or cost[g] > 0}
        done: set[int] = set()
        while heap and goals_left:
            c, a = heapq.heappop(heap)
            if a in done or c > cost[a]:
                continue
            done.add(a)
            goals_left.discard(a)
            for op in self._pre_of[a]:
                op_cost[op] += c
                missing[op] -= 1
                if missing[op] == 0:
                    fire(op)
        if goals_left:
            return _INF
        relaxed_plan: set[int] = set()
        stack = [g for g in self._goal if cost[g] > 0]
        marked: set[int] = set(stack)
        while stack:
            op = supporter[stack.pop()]
            if op in relaxed_plan:
                continue
            relaxed_plan.add(op)
            for p in self._pres[op]:
                if p not in marked and cost[p] > 0:
                    marked.add(p)
                    stack.append(p)
        h = float(sum(1 for op in relaxed_plan if op < steps))
        if h == 0 and any(a in state for a in self._negative_goal):
            return 1.0  # only negative goals are unmet: at least one step is needed
        return h


def _successors(
    task: Task, succ: SuccessorGenerator, state: State
) -> list[tuple[GroundAction, State]]:
    """Return each applicable action of ``state`` with its successor, in grounding order.

    States hold basic atoms only; with derived predicates, applicability and conditional
    effects are judged on the derived state and the successor drops the derived atoms
    again, so equal basic states are one state.
    """
    if task.axioms is None:
        return [(a, a.apply_unchecked(state)) for a in succ.applicable(state)]
    full = task.derive(state)
    return [(a, task.basic(a.apply_unchecked(full))) for a in succ.applicable(full)]


def _extract(parents: _Parents, state: State) -> Plan:
    steps: list[PlanStep] = []
    link = parents[state]
    while link is not None:
        state, action = link
        steps.append(PlanStep(action.name, action.args))
        link = parents[state]
    return Plan(tuple(reversed(steps)))


def _uniform_costs(actions: tuple[GroundAction, ...]) -> bool:
    return len({a.cost for a in actions}) <= 1
