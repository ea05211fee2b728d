"""Anytime plan improvement: re-plan windows of a valid plan optimally, within a time budget.

A decomposed plan is made one subgoal at a time, so it holds detours no single sub-plan
shows (a gripper robot that walks back for each ball, a shaker cleaned between cocktails).
Plan-neighbourhood re-optimisation (as in Nakhost and Mueller's Aras, and LAMA's anytime
search) re-plans a window of ``k`` consecutive steps, from the state ``s_i`` before it,
by breadth-first search (the one best-first loop of ``nsplan.planners.search``, with a
state cap), and replaces the window when a shorter path exists.

The window's target. The rest of the plan must stay applicable and still reach the goal,
so the target is not the state ``s_j`` after the window but the *regression* of the goal
through the rest of the plan: the literals a state needs so that the remaining steps apply
and end in a goal state (for STRIPS actions: ``R = (R' - add) | pre`` on the positive side,
``(R' - (del - add)) | pre_neg`` on the negative one). ``s_j`` satisfies it, so the search
always finds a path of at most ``k`` steps; any shorter one is a correct replacement, and it
may end in a state other than ``s_j`` (which is why the target is weaker, and so finds more,
than the exact state ``s_j``). After every replacement the states and targets are computed
again. Between rounds greedy action elimination (``nsplan.pipeline.aggregate``) runs again.

Windows grow from 2 to ``max_window`` steps, and beyond while time remains and some window
of the last size could still be searched within the cap; rounds repeat while something
improved. Searches already made are remembered by (start, target), so a round after a
change re-searches only what the change touched. With action costs breadth-first search
finds the shortest path, and a window is replaced only if that path is also cheaper, or as
cheap and shorter (the loop's g is the depth, so no search here is cost-optimal).

The result is never longer than the input and is validated (``nsplan.model.validate``) on
the original task; if that ever failed the input plan is kept and the record says so. Only
tasks the bitset search expresses exactly (``BitsetTask.unsupported()`` is None) are
improved; others are returned unchanged with the reason.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from nsplan.errors import ConfigError
from nsplan.model import Plan, PlanStep, validate
from nsplan.pipeline.aggregate import eliminate_actions
from nsplan.planners.base import Status
from nsplan.planners.bitset import BitsetTask
from nsplan.planners.search import BREADTH_FIRST, best_first

if TYPE_CHECKING:
    from nsplan.model import Task

__all__ = ["Improvement", "PlanImprover", "Rewrite", "improvement_time"]

#: Time kept free of the run's remaining time (validation and the result follow).
_RESERVE_S = 0.05


def improvement_time(
    cap_s: float, share: float, limit_s: float | None, left_s: float | None
) -> float:
    """Return the seconds an improvement may spend: the cap, a share of the limit, what is left.

    ``limit_s`` is the run's time limit and ``left_s`` what remains of it (None: no limit);
    a little of what remains is kept for the final validation and result.
    """
    allowed = cap_s
    if limit_s is not None:
        allowed = min(allowed, share * limit_s)
    if left_s is not None:
        allowed = min(allowed, left_s - _RESERVE_S)
    return max(0.0, allowed)


@dataclass(frozen=True, slots=True)
class Rewrite:
    """One improvement: steps ``start .. start + old_length`` became ``new_length`` steps.

    ``kind`` is ``window`` (a re-planned window) or ``elimination`` (greedy action
    elimination over the whole plan; ``start`` is then 0); ``time_s`` is when it was made,
    from the start of the improvement.
    """

    kind: str
    start: int
    old_length: int
    new_length: int
    plan_length: int
    time_s: float

    def to_record(self) -> dict[str, Any]:
        """Return the trace's entry."""
        return {
            "kind": self.kind,
            "start": self.start,
            "old_length": self.old_length,
            "new_length": self.new_length,
            "plan_length": self.plan_length,
            "time_s": self.time_s,
        }


@dataclass(frozen=True, slots=True)
class Improvement:
    """What an improvement did: the plan (the input object when nothing changed) and why.

    ``stopped`` says why it ended: ``off`` (no time), ``unsupported: ...``, ``converged``
    (no window of any size tried improves), ``time``, ``invalid`` (the improved plan did
    not validate, so the input was kept: must never happen), ``empty`` (nothing to improve),
    ``invalid input`` (the plan given does not solve the task).
    """

    plan: Plan
    input_length: int
    stopped: str
    rewrites: tuple[Rewrite, ...] = ()
    searches: int = 0
    max_window: int = 0
    time_s: float = 0.0

    @property
    def improved_steps(self) -> int:
        """Return how many steps shorter the plan became."""
        return self.input_length - len(self.plan)

    def to_record(self) -> dict[str, Any]:
        """Return the trace's ``improvement`` entry."""
        return {
            "input_length": self.input_length,
            "plan_length": len(self.plan),
            "improved_steps": self.improved_steps,
            "stopped": self.stopped,
            "searches": self.searches,
            "max_window": self.max_window,
            "time_s": self.time_s,
            "rewrites": [r.to_record() for r in self.rewrites],
        }


class PlanImprover:
    """Shorten a valid plan by re-planning windows of it, within ``time_s`` seconds.

    ``time_s`` caps the time (0: off), ``share`` bounds it to that share of a run's time
    limit (``improvement_time``); ``min_window`` .. ``max_window`` are the window sizes of
    the first rounds, grown while time remains up to ``window_limit``; ``max_states`` caps
    each window's search; ``eliminate`` runs greedy action elimination between rounds.
    """

    def __init__(
        self,
        time_s: float,
        *,
        share: float = 0.1,
        min_window: int = 2,
        max_window: int = 8,
        window_limit: int = 24,
        max_states: int = 500,
        eliminate: bool = True,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if time_s < 0:
            raise ConfigError(f"improvement time must be >= 0, got {time_s}")
        if not 2 <= min_window <= max_window <= window_limit:
            raise ConfigError("window sizes must satisfy 2 <= min <= max <= limit")
        self.time_s = time_s
        self.share = share
        self._sizes = (min_window, max_window, window_limit)
        self._max_states = max_states
        self._eliminate = eliminate
        self._clock = clock

    def allowance(self, limit_s: float | None, left_s: float | None) -> float:
        """Return the seconds to spend in a run with this limit and this much left."""
        return improvement_time(self.time_s, self.share, limit_s, left_s)

    def improve(self, task: Task, plan: Plan, time_s: float | None = None) -> Improvement:
        """Return ``plan`` improved within ``time_s`` (default: the improver's own cap)."""
        start = self._clock()
        budget = self.time_s if time_s is None else min(time_s, self.time_s)
        if budget <= 0:
            return Improvement(plan, len(plan), "off")
        if len(plan) < 2:
            return Improvement(plan, len(plan), "empty")
        if not validate(task, plan).valid:  # the targets are read off a valid plan
            return Improvement(plan, len(plan), "invalid input")
        bt = BitsetTask(task)
        refused = bt.unsupported()
        if refused is not None:
            return Improvement(plan, len(plan), f"unsupported: {refused}")
        work = _Windows(bt, plan, self._clock, start, start + budget, self._max_states)
        if work.indices is None:
            return Improvement(plan, len(plan), "unsupported: a step is not a reachable action")
        stopped = self._rounds(task, work)
        out = work.plan()
        elapsed = self._clock() - start
        if out == plan:
            out = plan
        elif len(out) > len(plan) or not validate(task, out).valid:
            return Improvement(plan, len(plan), "invalid", time_s=elapsed)
        return Improvement(
            out, len(plan), stopped, tuple(work.rewrites), work.searches, work.reached, elapsed
        )

    def _rounds(self, task: Task, work: _Windows) -> str:
        """Sweep windows of growing size, eliminate, repeat while something improves."""
        low, high, limit = self._sizes
        while True:
            changed = False
            searchable = False
            for k in range(low, min(high, len(work.indices or ())) + 1):
                outcome = work.sweep(k)
                if outcome is None:
                    return "time"
                changed |= outcome[0]
                searchable = outcome[1]
            if self._eliminate and work.eliminate(task):
                changed = True
            if work.out_of_time():
                return "time"
            if changed:
                continue
            length = len(work.indices or ())
            if high >= min(limit, length) or not searchable:
                return "converged"
            high += 1


@dataclass
class _Windows:
    """The plan being improved, as action indices, with its states and regressed targets."""

    bt: BitsetTask
    source: Plan
    clock: Callable[[], float]
    start: float
    deadline: float
    max_states: int
    indices: list[int] | None = None
    rewrites: list[Rewrite] = field(default_factory=list)
    searches: int = 0
    reached: int = 0
    #: (start state, target pos, target neg) -> shortest distance found (None: over the cap).
    memo: dict[tuple[int, int, int], int | None] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._index = {(a.name, a.args): i for i, a in enumerate(self.bt.actions)}
        found = [
            self._index.get((s.name.lower(), tuple(a.lower() for a in s.args))) for s in self.source
        ]
        self.indices = (
            None if any(i is None for i in found) else [i for i in found if i is not None]
        )
        self._unit = len({a.cost for a in self.bt.actions}) <= 1

    def plan(self) -> Plan:
        acts = self.bt.actions
        return Plan(tuple(PlanStep(acts[i].name, acts[i].args) for i in self.indices or ()))

    def out_of_time(self) -> bool:
        return self.clock() >= self.deadline

    def _states_targets(self) -> tuple[list[int], list[tuple[int, int]]]:
        bt, idx = self.bt, self.indices or []
        states = [bt.init]
        for a in idx:
            states.append((states[-1] & bt.keep[a]) | bt.add[a])
        pos, neg = bt.goal_pos, bt.goal_neg
        targets = [(pos, neg)]
        for a in reversed(idx):
            deleted = ~bt.keep[a] & ~bt.add[a]
            pos = (pos & ~bt.add[a]) | bt.pre[a]
            neg = (neg & ~deleted) | bt.pre_neg[a]
            targets.append((pos, neg))
        targets.reverse()
        return states, targets

    def sweep(self, k: int) -> tuple[bool, bool] | None:
        """Search every window of ``k`` steps; return (changed, some search fit the cap).

        None: the time ran out.
        """
        changed = searchable = False
        i = 0
        states, targets = self._states_targets()
        while i + k <= len(self.indices or ()):
            if self.out_of_time():
                return None
            self.reached = max(self.reached, k)
            found = self._search(states[i], targets[i + k], k)
            if found is not None:
                searchable = True
            if found is not None and self._better(found, i, k):
                self._replace(i, k, found)
                changed = True
                states, targets = self._states_targets()
            i += 1
        return changed, searchable

    def _search(self, state: int, target: tuple[int, int], k: int) -> list[int] | None:
        """Return a shortest path from ``state`` to ``target`` if it has fewer than ``k`` steps.

        An empty list is a shortest path of 0 steps; a known distance of at least ``k``, a
        search over the cap or out of time give None. What a search learnt is kept by start
        and target: the distance, a lower bound on it, or None for a search over the cap,
        which is not repeated.
        """
        key = (state, *target)
        if key in self.memo:
            known = self.memo[key]
            if known is None or known >= k:
                return None
        # Shorter paths only (with costs, as long ones too: they may be cheaper).
        view = _Window(self.bt, state, target, k - 1 if self._unit else k)
        stats: dict[str, int | float] = {}
        self.searches += 1
        status, plan, _ = best_first(
            view,
            BREADTH_FIRST,
            deadline=self.deadline,
            clock=self.clock,
            max_states=self.max_states,
            stats=stats,
        )
        if plan is None:
            if status is Status.OUT_OF_MEMORY:
                self.memo[key] = None
            elif status is Status.UNSOLVABLE:  # none within the depth bound
                self.memo[key] = view.depth_limit + 1
            return None
        self.memo[key] = len(plan)
        if len(plan) >= k and self._unit:
            return None
        return [self._index[(s.name, s.args)] for s in plan]

    def _better(self, path: list[int], i: int, k: int) -> bool:
        old = (self.indices or [])[i : i + k]
        if self._unit:
            return len(path) < k
        acts = self.bt.actions
        new_cost = sum(acts[a].cost for a in path)
        old_cost = sum(acts[a].cost for a in old)
        return (new_cost, len(path)) < (old_cost, len(old))

    def _replace(self, i: int, k: int, path: list[int]) -> None:
        idx = self.indices or []
        self.indices = idx[:i] + path + idx[i + k :]
        self.rewrites.append(
            Rewrite("window", i, k, len(path), len(self.indices), self.clock() - self.start)
        )

    def eliminate(self, task: Task) -> bool:
        """Run greedy action elimination on the current plan; tell whether it shortened it."""
        current = self.plan()
        shorter = eliminate_actions(task, current, should_stop=self.out_of_time)
        if len(shorter) >= len(current):
            return False
        self.indices = [self._index[(s.name, s.args)] for s in shorter]
        self.rewrites.append(
            Rewrite(
                "elimination",
                0,
                len(current),
                len(shorter),
                len(shorter),
                self.clock() - self.start,
            )
        )
        return True


class _Window(BitsetTask):
    """The task's actions and numbering from a new start to a new goal, paths of bounded length.

    A view, not a copy of the masks: it shares the ``BitsetTask``'s fields and stops
    generating successors below ``depth_limit``. Breadth-first search reaches each state
    first at its shortest depth, so running out of states proves that no path of at most
    ``depth_limit`` steps reaches the goal.
    """

    def __init__(self, bt: BitsetTask, init: int, goal: tuple[int, int], depth_limit: int) -> None:
        # No BitsetTask.__init__: the view shares the grounded task's masks as they are.
        self.__dict__.update(bt.__dict__)
        self.init, self.goal_pos, self.goal_neg = init, goal[0], goal[1]
        self.depth_limit = depth_limit
        self._depth = {init: 0}

    def successors(self, state: int) -> list[tuple[int, int]]:
        """Return the task's successors of ``state``, none at the depth limit."""
        depth = self._depth[state]
        if depth >= self.depth_limit:
            return []
        out = super().successors(state)
        for _, child in out:
            self._depth.setdefault(child, depth + 1)
        return out
