"""Fast in-process search for small sub-problems: weighted A* with h_FF over bitset states.

A sub-problem of a decomposed task is small (a few literals from a nearby state), so the
130 ms a Fast Downward process needs just to start dominates its cost. This search works on
the task's own grounding with states as Python ints (one bit per atom): applicability is two
mask tests and a transition two bit operations, and the FF heuristic counts over a relaxed
planning graph on the same numbering. ``weight = inf`` (what the pipeline uses) is lazy
greedy best-first search with helpful actions, as in LAMA; a finite ``weight`` is eager
weighted A* (``f = g + weight * h``), slower but with shorter plans on small sub-problems.

Conditional effects are not supported (the bitset transition has none), nor are
preconditions and goals that are not conjunctions of literals (the masks cannot test an
``or``): such a task gets ``Status.UNSUPPORTED`` at once, so a caller can fall back to
Fast Downward. Derived
predicates are not either (a bitset state would need the axioms' fixpoint per state, and
the masks would test derived atoms that no transition sets): a domain with ``(:derived
...)`` rules gets ``Status.UNSUPPORTED`` before anything is ground.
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
        self._pre_bits = [tuple(_bits(p)) for p in self.pre]
        self._add_bits = [tuple(_bits(a)) for a in self.add]
        self._pre_count = [len(b) for b in self._pre_bits]
        self._no_pre = [i for i, b in enumerate(self._pre_bits) if not b]
        self._users: dict[int, list[int]] = {}
        for i, bits in enumerate(self._pre_bits):
            for b in bits:
                self._users.setdefault(b, []).append(i)
        # Atom bit -> the actions that add it, for relaxed plan extraction.
        self.achievers: dict[int, list[int]] = {}
        for i, act in enumerate(actions):
            for a in act.add:
                self.achievers.setdefault(ids[a], []).append(i)

    def by_trigger(self) -> dict[int, tuple[int, ...]]:
        """File each action under its rarest precondition bit (successors wake only these)."""
        cached = getattr(self, "_by_trigger", None)
        if cached is not None:
            return cached  # type: ignore[no-any-return]
        freq: dict[int, int] = {}
        for p in self.pre:
            for bit in _bits(p):
                freq[bit] = freq.get(bit, 0) + 1
        index: dict[int, list[int]] = {}
        for i, p in enumerate(self.pre):
            bits = _bits(p)
            if bits:
                trigger = min(bits, key=lambda b: (freq[b], b))
                index.setdefault(trigger, []).append(i)
        out = {k: tuple(v) for k, v in index.items()}
        self._by_trigger = out
        return out

    def always(self) -> tuple[int, ...]:
        """Return the actions without positive preconditions."""
        return tuple(i for i, p in enumerate(self.pre) if not p)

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

        The relaxed planning graph is built by counting: each atom, when first reached,
        decrements the open-precondition counter of the actions it appears in, and an
        action fires at the layer its last precondition was reached. That touches each
        (atom, action) pair once instead of scanning every action at every layer. The
        first-layer actions are FF's "helpful actions".
        """
        goal = self.goal_pos
        if state & goal == goal:
            return (1.0 if state & self.goal_neg else 0.0), ()
        counts = self._pre_count.copy()
        users = self._users
        adds = self._add_bits
        level: dict[int, int] = {}
        fired: dict[int, int] = {}
        current = _bits(state)
        for b in current:
            level[b] = 0
        goals_left = {b for b in _bits(goal) if b not in level}
        depth = 0
        for i in self._no_pre:
            fired[i] = 0
        pending_fire = list(self._no_pre)
        while goals_left:
            nxt: list[int] = []
            for b in current:
                for i in users.get(b, ()):
                    c = counts[i] - 1
                    counts[i] = c
                    if c == 0:
                        fired[i] = depth
                        pending_fire.append(i)
            for i in pending_fire:
                for a in adds[i]:
                    if a not in level:
                        level[a] = depth + 1
                        nxt.append(a)
                        goals_left.discard(a)
            pending_fire = []
            if not nxt:
                return _INF, ()
            current = nxt
            depth += 1
        # Extract a relaxed plan backwards, layer by layer.
        chosen: set[int] = set()
        helpful: list[int] = []
        todo: dict[int, set[int]] = {}
        for b in _bits(goal & ~state):
            todo.setdefault(level[b], set()).add(b)
        pre_bits = self._pre_bits
        for layer in range(depth, 0, -1):
            for bit in sorted(todo.get(layer, ())):
                best, best_cost = -1, 1 << 30
                for i in self.achievers.get(bit, ()):
                    if fired.get(i) == layer - 1:
                        cost = sum(level[p] for p in pre_bits[i])
                        if cost < best_cost:
                            best, best_cost = i, cost
                if best < 0:
                    return _INF, ()
                if best in chosen:
                    continue
                chosen.add(best)
                if layer == 1:
                    helpful.append(best)
                for p in pre_bits[best]:
                    lp = level[p]
                    if lp > 0:
                        todo.setdefault(lp, set()).add(p)
        return float(len(chosen)), tuple(sorted(helpful))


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
        config = (
            "gbfs(h=ff,preferred=helpful)"
            if self._weight == _INF
            else f"wastar(w={self._weight:g},h=ff)"
        )
        if task.domain.axioms:
            return PlanResult(
                Status.UNSUPPORTED,
                wall_time_s=self._clock() - start,
                planner=self.name,
                config=config,
                message="derived predicates are not supported by the in-process search",
            )
        bt = BitsetTask(task)
        stats: dict[str, int | float] = {"ground_actions": len(bt.actions)}
        # The masks test conjunctions of literals only: a disjunctive or quantified
        # precondition or goal would be ignored, and the plan invalid.
        refused = (
            "conditional effects"
            if bt.conditional
            else "non-conjunctive preconditions (or, imply, forall, exists)"
            if any(act.condition is not None for act in bt.actions)
            else "non-conjunctive goals (or, imply, forall, exists)"
            if task.goal_condition is not None
            else None
        )
        if refused is not None:
            return PlanResult(
                Status.UNSUPPORTED,
                wall_time_s=self._clock() - start,
                planner=self.name,
                config=config,
                message=f"{refused} are not supported by the in-process search",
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
        """Lazy GBFS with FF's helpful actions in a second, alternating open list (as LAMA).

        A successor enters the open lists with its *parent's* heuristic value and is only
        evaluated when popped, so h_FF runs once per expanded state rather than once per
        generated one (successors outnumber expansions ten to one here). Successors reached
        by a helpful action also enter the preferred list, popped as often as the main
        list, so plateaus are crossed along the relaxed plan.
        """
        init = bt.init
        if bt.is_goal(init):
            return Status.SOLVED_SATISFICING, Plan(), ""
        pre, pre_neg, add, keep = bt.pre, bt.pre_neg, bt.add, bt.keep
        by_trigger = bt.by_trigger()
        always = bt.always()
        parent: dict[int, tuple[int, int] | None] = {init: None}
        tie = itertools.count()
        # Entries: (h of the parent, preferred first, tie, parent state, action index).
        main: list[tuple[float, int, int, int, int]] = []
        preferred: list[tuple[float, int, int, int, int]] = []
        expanded = evaluated = 0
        turn = 0
        state = init
        link: tuple[int, int] | None = None
        try:
            while True:
                if expanded & 31 == 0 and self._clock() >= deadline:
                    return Status.TIMEOUT, None, "time limit reached"
                if self._max_states is not None and len(parent) > self._max_states:
                    return Status.OUT_OF_MEMORY, None, f"state limit of {self._max_states} reached"
                if link is not None:
                    par, i = link
                    state = (par & keep[i]) | add[i]
                    if state in parent:
                        link = None
                    else:
                        parent[state] = link
                        if bt.is_goal(state):
                            return Status.SOLVED_SATISFICING, _extract_linked(bt, parent, state), ""
                if link is not None or state == init and expanded == 0:
                    h, helpful = bt.h_ff(state)
                    evaluated += 1
                    expanded += 1
                    if h < _INF:
                        good = set(helpful)
                        candidates = set(always)
                        for bit in _bits(state):
                            candidates.update(by_trigger.get(bit, ()))
                        for i in sorted(candidates):
                            p = pre[i]
                            if p & state != p or state & pre_neg[i]:
                                continue
                            entry = (h, 0 if i in good else 1, next(tie), state, i)
                            heapq.heappush(main, entry)
                            if i in good:
                                heapq.heappush(preferred, entry)
                if not main and not preferred:
                    return Status.UNSOLVABLE, None, "the reachable state space holds no goal state"
                turn ^= 1
                queue = preferred if (turn and preferred) or not main else main
                _, _, _, par, i = heapq.heappop(queue)
                link = (par, i)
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
