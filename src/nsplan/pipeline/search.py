"""Fast in-process search for small sub-problems: weighted A* with h_FF over bitset states.

A sub-problem of a decomposed task is small (a few literals from a nearby state), so the
130 ms a Fast Downward process needs just to start dominates its cost. This search works on
the task's own grounding with states as Python ints (one bit per atom): applicability is two
mask tests and a transition two bit operations, and the FF heuristic runs over a layered
relaxed planning graph on the same masks. ``weight`` trades plan length for speed
(``f = g + weight * h``); the default 1.0 keeps plans close to shortest on the benchmark
sub-problems while staying fast, because h_FF is usually exact or nearly so on them.

Conditional effects are not supported (the bitset transition has none): such a task gets
``Status.UNSUPPORTED`` at once, so a caller can fall back to Fast Downward.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from nsplan.errors import ConfigError
from nsplan.model import Plan, PlanStep
from nsplan.planners.base import Budget, PlanResult, Status

if TYPE_CHECKING:
    from nsplan.model import Atom, GroundAction, Task

_INF = float("inf")
__all__ = ["BitsetTask", "WeightedAStar"]


class BitsetTask:
    """A task's ground actions and goal as bit masks over its numbered atoms."""

    def __init__(self, task: Task) -> None:
        actions = task.ground_all()
        ids: dict[Atom, int] = {}
        for a in sorted(task.init):
            ids.setdefault(a, len(ids))
        for act in actions:
            for group in (act.pre_pos, act.pre_neg, act.add, act.delete):
                for a in sorted(group):
                    ids.setdefault(a, len(ids))
        for lit in task.goal:
            ids.setdefault(lit.atom, len(ids))
        self.ids = ids
        self.actions: tuple[GroundAction, ...] = actions
        self.conditional = any(act.conditional for act in actions)
        self.pre = [self.mask(act.pre_pos) for act in actions]
        self.pre_neg = [self.mask(act.pre_neg) for act in actions]
        self.add = [self.mask(act.add) for act in actions]
        self.keep = [~self.mask(act.delete) for act in actions]
        self.goal_pos = self.mask(lit.atom for lit in task.goal if lit.positive)
        self.goal_neg = self.mask(lit.atom for lit in task.goal if not lit.positive)
        self.init = self.mask(task.init)
        # Atom bit -> the actions that add it, for relaxed plan extraction.
        self.achievers: dict[int, list[int]] = {}
        for i, act in enumerate(actions):
            for a in act.add:
                self.achievers.setdefault(ids[a], []).append(i)

    def mask(self, atoms: object) -> int:
        """Return the bit mask of ``atoms`` (an iterable of atoms known to this task)."""
        m = 0
        for a in atoms:  # type: ignore[attr-defined]
            m |= 1 << self.ids[a]
        return m

    def is_goal(self, state: int) -> bool:
        """Tell whether ``state`` satisfies the goal."""
        return state & self.goal_pos == self.goal_pos and not state & self.goal_neg

    def h_ff(self, state: int) -> tuple[float, tuple[int, ...]]:
        """Return the FF relaxed-plan length and the relaxed plan's first-layer actions.

        The first-layer actions are the "helpful actions" of FF; the search tries them first.
        """
        goal = self.goal_pos
        if state & goal == goal:
            return (1.0 if state & self.goal_neg else 0.0), ()
        reached = state
        level: dict[int, int] = {}  # action -> layer at which it first fired
        layers = [state]
        pending = list(range(len(self.actions)))
        pre, add = self.pre, self.add
        depth = 0
        while reached & goal != goal:
            new = reached
            rest = []
            for i in pending:
                p = pre[i]
                if p & reached == p:
                    level[i] = depth
                    new |= add[i]
                else:
                    rest.append(i)
            if new == reached:
                return _INF, ()
            reached = new
            pending = rest
            layers.append(reached)
            depth += 1
        # Extract a relaxed plan backwards, layer by layer.
        chosen: set[int] = set()
        helpful: list[int] = []
        todo: list[set[int]] = [set() for _ in range(len(layers))]
        for bit in _bits(goal & ~state):
            todo[_first_layer(layers, bit)].add(bit)
        for layer in range(len(layers) - 1, 0, -1):
            for bit in sorted(todo[layer]):
                best = -1
                best_cost = 1 << 30
                for i in self.achievers.get(bit, ()):
                    lv = level.get(i)
                    if lv is not None and lv == layer - 1:
                        cost = (pre[i] & ~state).bit_count()
                        if cost < best_cost:
                            best, best_cost = i, cost
                if best < 0:  # cannot happen: the bit appeared at this layer
                    return _INF, ()
                if best in chosen:
                    continue
                chosen.add(best)
                if layer == 1:
                    helpful.append(best)
                for p in _bits(pre[best] & ~state):
                    lp = _first_layer(layers, p)
                    todo[lp].add(p)
        return float(len(chosen)), tuple(sorted(helpful))


def _first_layer(layers: list[int], bit: int) -> int:
    for i, layer in enumerate(layers):
        if layer >> bit & 1:
            return i
    raise ValueError(bit)


def _bits(mask: int) -> list[int]:
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


class WeightedAStar:
    """Weighted A* (``f = g + w * h_FF``), in-process, goal test at generation.

    Expands in f order with ties broken by lower h, then first-in; duplicate states are
    reopened only when reached more cheaply. ``max_states`` caps stored states (reported as
    ``OUT_OF_MEMORY``), which is how tests give a sub-problem a budget too small for it
    without depending on the machine's speed.
    """

    def __init__(
        self,
        *,
        weight: float = 1.0,
        max_states: int | None = 200_000,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if not weight >= 1.0:
            raise ConfigError(f"search weight must be >= 1, got {weight}")
        # weight = inf selects greedy best-first search with FF's helpful actions.
        if max_states is not None and max_states < 1:
            raise ConfigError(f"max_states must be positive, got {max_states}")
        self._weight = weight
        self._max_states = max_states
        self._clock = clock

    @property
    def name(self) -> str:
        """Return the planner's record name."""
        return "wastar"

    def solve(self, task: Task, budget: Budget) -> PlanResult:
        """Search ``task`` within ``budget``'s time (and this planner's state limit)."""
        start = self._clock()
        deadline = _INF if budget.time_s is None else start + budget.time_s
        bt = BitsetTask(task)
        stats: dict[str, int | float] = {"ground_actions": len(bt.actions)}
        config = (
            "gbfs(h=ff,preferred=helpful)"
            if self._weight == _INF
            else f"wastar(w={self._weight:g},h=ff)"
        )
        if bt.conditional:
            return PlanResult(
                Status.UNSUPPORTED,
                wall_time_s=self._clock() - start,
                planner=self.name,
                config=config,
                message="conditional effects are not supported by the in-process search",
            )
        search = self._gbfs if self._weight == _INF else self._search
        status, plan, message = search(bt, deadline, stats)
        wall = self._clock() - start
        return PlanResult(
            status,
            plan=plan,
            cost=float(len(plan)) if plan is not None else None,
            wall_time_s=wall,
            planner_time_s=wall,
            stats=stats,
            planner=self.name,
            config=config,
            message=message,
        )

    def _search(
        self, bt: BitsetTask, deadline: float, stats: dict[str, int | float]
    ) -> tuple[Status, Plan | None, str]:
        init = bt.init
        if bt.is_goal(init):
            return Status.SOLVED_SATISFICING, Plan(), ""
        h0, _ = bt.h_ff(init)
        if h0 == _INF:
            return Status.UNSOLVABLE, None, "the goal is unreachable even ignoring deletes"
        w = self._weight
        pre, pre_neg, add, keep = bt.pre, bt.pre_neg, bt.add, bt.keep
        n_actions = len(bt.actions)
        best_g: dict[int, int] = {init: 0}
        parent: dict[int, tuple[int, int]] = {}
        tie = itertools.count()
        open_list: list[tuple[float, float, int, int]] = [(w * h0, h0, next(tie), init)]
        evaluated = 1
        closed: set[int] = set()
        expanded = 0
        try:
            while open_list:
                if expanded & 63 == 0 and self._clock() >= deadline:
                    return Status.TIMEOUT, None, "time limit reached"
                if self._max_states is not None and len(best_g) > self._max_states:
                    return (
                        Status.OUT_OF_MEMORY,
                        None,
                        f"state limit of {self._max_states} reached",
                    )
                _, _, _, state = heapq.heappop(open_list)
                if state in closed:
                    continue
                closed.add(state)
                expanded += 1
                g = best_g[state] + 1
                for i in range(n_actions):
                    p = pre[i]
                    if p & state != p or state & pre_neg[i]:
                        continue
                    child = (state & keep[i]) | add[i]
                    old = best_g.get(child)
                    if old is not None and old <= g:
                        continue
                    best_g[child] = g
                    parent[child] = (state, i)
                    if bt.is_goal(child):
                        return Status.SOLVED_SATISFICING, _extract(bt, parent, child), ""
                    closed.discard(child)
                    h, _ = bt.h_ff(child)
                    evaluated += 1
                    if h == _INF:
                        continue
                    heapq.heappush(open_list, (g + w * h, h, next(tie), child))
            return Status.UNSOLVABLE, None, "the reachable state space holds no goal state"
        finally:
            stats.update(expanded=expanded, evaluated=evaluated, states=len(best_g))

    def _gbfs(
        self, bt: BitsetTask, deadline: float, stats: dict[str, int | float]
    ) -> tuple[Status, Plan | None, str]:
        """Eager GBFS with two open lists (all / helpful successors), alternating.

        As in FF and LAMA: successors reached by a helpful action also enter a preferred
        list, which is popped as often as the main list, so plateaus are crossed along the
        relaxed plan instead of breadth-first.
        """
        init = bt.init
        if bt.is_goal(init):
            return Status.SOLVED_SATISFICING, Plan(), ""
        h0, helpful0 = bt.h_ff(init)
        if h0 == _INF:
            return Status.UNSOLVABLE, None, "the goal is unreachable even ignoring deletes"
        pre, pre_neg, add, keep = bt.pre, bt.pre_neg, bt.add, bt.keep
        n_actions = len(bt.actions)
        parent: dict[int, tuple[int, int] | None] = {init: None}
        helpful: dict[int, frozenset[int]] = {init: frozenset(helpful0)}
        tie = itertools.count()
        queues: list[list[tuple[float, int, int]]] = [[(h0, 0, init)], [(h0, 0, init)]]
        expanded = evaluated = 0
        closed: set[int] = set()
        turn = 0
        try:
            while queues[0] or queues[1]:
                if expanded & 63 == 0 and self._clock() >= deadline:
                    return Status.TIMEOUT, None, "time limit reached"
                if self._max_states is not None and len(parent) > self._max_states:
                    return Status.OUT_OF_MEMORY, None, f"state limit of {self._max_states} reached"
                turn ^= 1
                queue = queues[turn] if queues[turn] else queues[turn ^ 1]
                _, _, state = heapq.heappop(queue)
                if state in closed:
                    continue
                closed.add(state)
                expanded += 1
                good = helpful.pop(state, frozenset())
                for i in range(n_actions):
                    p = pre[i]
                    if p & state != p or state & pre_neg[i]:
                        continue
                    child = (state & keep[i]) | add[i]
                    if child in parent:
                        continue
                    parent[child] = (state, i)
                    if bt.is_goal(child):
                        return Status.SOLVED_SATISFICING, _extract_linked(bt, parent, child), ""
                    h, hl = bt.h_ff(child)
                    evaluated += 1
                    if h == _INF:
                        continue
                    helpful[child] = frozenset(hl)
                    entry = (h, next(tie), child)
                    heapq.heappush(queues[0], entry)
                    if i in good:
                        heapq.heappush(queues[1], entry)
            return Status.UNSOLVABLE, None, "the reachable state space holds no goal state"
        finally:
            stats.update(expanded=expanded, evaluated=evaluated, states=len(parent))


def _extract_linked(bt: BitsetTask, parent: dict[int, tuple[int, int] | None], state: int) -> Plan:
    steps: list[PlanStep] = []
    link = parent[state]
    while link is not None:
        state, i = link
        act = bt.actions[i]
        steps.append(PlanStep(act.name, act.args))
        link = parent[state]
    return Plan(tuple(reversed(steps)))


def _extract(bt: BitsetTask, parent: dict[int, tuple[int, int]], state: int) -> Plan:
    steps: list[PlanStep] = []
    while state in parent:
        state, i = parent[state]
        act = bt.actions[i]
        steps.append(PlanStep(act.name, act.args))
    return Plan(tuple(reversed(steps)))
