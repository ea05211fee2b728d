"""The goal-agenda decomposer: order goal literals by reasonable orderings, no model needed.

Koehler and Hoffmann (JAIR 2000) order goal ``B`` before ``A`` ("B is reasonably ordered
before A") when, from a state in which ``A`` has just been achieved, ``B`` cannot be
achieved without destroying ``A``; the goal agenda then solves the strongly connected
components of that relation in topological order. Their approximation derives the state
"after A" from false sets computed over the domain. We read it more concretely, which needs
no invariant synthesis and so works on any STRIPS domain: a short in-process search (the
*probe*) achieves ``A`` alone from the current state, and ``B`` is ordered before ``A`` when
``B`` is unreachable in the delete relaxation from the probe's end state using only actions
that do not delete ``A``. The probes also tell which goals others' plans tend to destroy
(for instance a robot's parking place is destroyed by every delivery); such goals go last
among goals the relation leaves unordered, then the goal's own order breaks ties.

Subgoals are cumulative (each keeps everything before it, plus the goal literals that hold
already), so no sub-plan can silently undo an earlier subgoal. ``merge_steps`` groups
consecutive agenda entries into one subgoal while their probe plans together stay within
that many steps, which lets a sub-plan share work between them (carry two balls at once).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from nsplan.decomposition.base import Decomposition, cumulative, finish_subgoals
from nsplan.errors import ConfigError
from nsplan.model.graph import strongly_connected_components
from nsplan.planners.base import Budget
from nsplan.planners.bitset import BitsetTask
from nsplan.planners.search import WeightedAStar

if TYPE_CHECKING:
    from nsplan.model import Literal, State, Task

__all__ = ["AgendaDecomposer"]


class AgendaDecomposer:
    """Decompose a goal by the goal agenda over reasonable orderings (see the module doc)."""

    def __init__(
        self,
        *,
        probe_time_s: float = 0.3,
        probe_weight: float = float("inf"),
        probe_states: int = 1000,
        merge_steps: int = 0,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if not probe_time_s > 0:
            raise ConfigError(f"probe_time_s must be positive, got {probe_time_s}")
        if merge_steps < 0:
            raise ConfigError(f"merge_steps must be >= 0, got {merge_steps}")
        self._probe_time_s = probe_time_s
        self._probe = WeightedAStar(weight=probe_weight, max_states=probe_states, clock=clock)
        self._merge_steps = merge_steps
        self._clock = clock

    @property
    def name(self) -> str:
        """Return the record name."""
        return "agenda"

    def decompose(
        self, task: Task, state: State, goal: Sequence[Literal], budget: Budget
    ) -> Decomposition:
        """Order the unmet goal literals and return cumulative subgoals ending in ``goal``."""
        start = self._clock()
        goal = tuple(goal)
        held = [g for g in goal if g.holds(state)]
        unmet = [g for g in goal if not g.holds(state)]
        notes: list[dict[str, Any]] = []
        record: dict[str, Any] = {"decomposer": self.name, "notes": notes}
        if len(unmet) <= 1:
            notes.append({"action": "kept", "reason": f"{len(unmet)} unmet literal(s): no split"})
            record["time_s"] = self._clock() - start
            return Decomposition((goal,), record)
        deadline = None if budget.time_s is None else start + budget.time_s
        bt = BitsetTask(task.with_problem(init=state, goal=goal))
        probes = self._run_probes(task, bt, state, unmet, deadline, notes)
        before: dict[int, set[int]] = {i: set() for i in range(len(unmet))}
        for a, end in probes.items():
            if end is None:
                continue
            reach = _relaxed_closure(bt, bt.mask(end[0]), unmet[a])
            for b, lit in enumerate(unmet):
                if b != a and lit.positive and not _has(bt, reach, lit):
                    before[a].add(b)  # b must come before a
        destroyed = [0] * len(unmet)
        for b, end in probes.items():
            if end is None:
                continue
            for a, lit in enumerate(unmet):
                if a != b and end[1] & _lit_bit_set(bt, lit):
                    destroyed[a] += 1
        entries = _agenda(len(unmet), before, destroyed)
        groups = [[unmet[i] for i in entry] for entry in entries]
        lengths = [sum(_probe_length(probes.get(i)) for i in e) for e in entries]
        groups = self._merge(groups, lengths)
        record["order"] = [[str(lit) for lit in g] for g in groups]
        record["orderings"] = sorted(
            [str(unmet[b]), str(unmet[a])] for a, bs in before.items() for b in bs
        )
        subgoals = finish_subgoals(cumulative(groups, base=held), goal, state, notes)
        record["time_s"] = self._clock() - start
        return Decomposition(subgoals, record)

    def _run_probes(
        self,
        task: Task,
        bt: BitsetTask,
        state: State,
        unmet: Sequence[Literal],
        deadline: float | None,
        notes: list[dict[str, Any]],
    ) -> dict[int, tuple[State, int, int] | None]:
        """Achieve each unmet literal alone; return (end state, deleted-atom mask, length)."""
        out: dict[int, tuple[State, int, int] | None] = {}
        for i, lit in enumerate(unmet):
            left = self._probe_time_s
            if deadline is not None:
                left = min(left, deadline - self._clock())
            if left <= 0:
                out[i] = None
                notes.append({"literal": str(lit), "action": "unordered", "reason": "no time"})
                continue
            sub = task.with_problem(init=state, goal=(lit,))
            result = self._probe.solve(sub, Budget(time_s=left))
            if result.plan is None:
                out[i] = None
                reason = result.message or result.status.value
                if result.status.value == "unsolvable-proven":
                    reason = "unreachable from this state"
                notes.append({"literal": str(lit), "action": "unordered", "reason": reason})
                continue
            current, deleted = state, 0
            for step in result.plan:
                act = task.ground(step.name, step.args)
                for atom in act.delete:
                    bit = bt.ids.get(atom)
                    if bit is not None:
                        deleted |= 1 << bit
                current = act.apply(current)
            out[i] = (current, deleted, len(result.plan))
        return out

    def _merge(self, groups: list[list[Literal]], lengths: list[int]) -> list[list[Literal]]:
        if self._merge_steps <= 0:
            return groups
        merged: list[list[Literal]] = []
        size = 0
        for group, length in zip(groups, lengths, strict=True):
            if merged and size + length <= self._merge_steps:
                merged[-1] = merged[-1] + group
                size += length
            else:
                merged.append(list(group))
                size = length
        return merged


def _probe_length(probe: tuple[State, int, int] | None) -> int:
    return 0 if probe is None else probe[2]


def _lit_bit_set(bt: BitsetTask, lit: Literal) -> int:
    """Return the bit of a positive literal's atom (0 if unknown or negative)."""
    if not lit.positive:
        return 0
    bit = bt.ids.get(lit.atom)
    return 0 if bit is None else 1 << bit


def _has(bt: BitsetTask, reach: int, lit: Literal) -> bool:
    bit = bt.ids.get(lit.atom)
    return bit is not None and bool(reach >> bit & 1)


def _relaxed_closure(bt: BitsetTask, state: int, keep: Literal) -> int:
    """Return the atoms reachable ignoring deletes, using no action that destroys ``keep``."""
    bit = bt.ids.get(keep.atom)
    target = 0 if bit is None else 1 << bit
    allowed = [
        i
        for i in range(len(bt.actions))
        if not (keep.positive and target & ~bt.keep[i])
        and not (not keep.positive and target & bt.add[i])
    ]
    return bt.relaxed_closure(state, allowed)


def _agenda(n: int, before: dict[int, set[int]], destroyed: list[int]) -> list[list[int]]:
    """Order goals: strongly connected components of ``before`` in topological order.

    Among components ready at the same time, the one whose goals other probes destroy least
    comes first, then the one holding the earliest goal; all deterministic.
    """
    comps = [
        sorted(comp)
        for comp in strongly_connected_components(range(n), lambda v: sorted(before.get(v, ())))
    ]
    comp_of = {v: c for c, comp in enumerate(comps) for v in comp}
    preds: dict[int, set[int]] = {c: set() for c in range(len(comps))}
    for a, bs in before.items():
        for b in bs:
            if comp_of[a] != comp_of[b]:
                preds[comp_of[a]].add(comp_of[b])
    done: set[int] = set()
    order: list[list[int]] = []
    while len(done) < len(comps):
        ready = [c for c in range(len(comps)) if c not in done and preds[c] <= done]
        best = min(ready, key=lambda c: (max(destroyed[v] for v in comps[c]), min(comps[c])))
        done.add(best)
        order.append(sorted(comps[best]))
    return order
