"""The FF heuristic (Hoffmann and Nebel, JAIR 2001) on the bitset numbering of a task.

h_FF is the length of a relaxed plan (deletes and negative conditions ignored) read off a
relaxed planning graph; the relaxed plan's first-layer actions are FF's *helpful actions*,
which the greedy search prefers. The relaxed operators are the actions, then one per
conditional effect (needing the action's and the effect's positive conditions), then one per
clause of a derived-predicate rule (``BitsetTask.rules``), which is free: a derived goal
costs what its basic support costs. A disjunctive or quantified condition is relaxed to its
top-level positive atoms, so the estimate stays optimistic and an infinite value still
proves a dead end.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from nsplan.planners.bitset import bits

if TYPE_CHECKING:
    from nsplan.planners.bitset import BitsetTask

__all__ = ["FFHeuristic"]

_INF = float("inf")


class FFHeuristic:
    """h_FF with helpful actions over a ``BitsetTask``'s int states."""

    def __init__(self, bt: BitsetTask) -> None:
        pres: list[tuple[int, ...]] = list(bt.pre_bits)
        adds: list[tuple[int, ...]] = [tuple(bits(a)) for a in bt.add]
        action_of = list(range(len(bt.actions)))
        for i, effects in enumerate(bt.effects):
            for pos, _neg, _formula, add, _delete in effects:
                pres.append(tuple(bits(bt.pre[i] | pos)))
                adds.append(tuple(bits(add)))
                action_of.append(i)
        self._steps = len(pres)  # operators from here on are derived-predicate rules
        for needed, head in bt.rules:
            pres.append(tuple(bits(needed)))
            adds.append((head,))
        self._pres = pres
        self._adds = adds
        self._action_of = action_of
        self._count = [len(p) for p in pres]
        self._no_pre = [op for op, p in enumerate(pres) if not p]
        self._users: dict[int, list[int]] = {}
        for op, pre in enumerate(pres):
            for b in pre:
                self._users.setdefault(b, []).append(op)
        self._achievers: dict[int, list[int]] = {}
        for op, added in enumerate(adds):
            for b in added:
                self._achievers.setdefault(b, []).append(op)
        self._goal = bt.goal_pos
        self._goal_neg = bt.goal_neg

    def __call__(self, state: int) -> float:
        """Return the relaxed plan length from ``state``, or infinity if the goal is unreachable."""
        return self.evaluate(state)[0]

    def evaluate(self, state: int) -> tuple[float, tuple[int, ...]]:
        """Return h_FF and the helpful actions (indices into ``BitsetTask.actions``).

        The graph is built by counting: each atom, when first reached, decrements the
        open-precondition counter of the operators it appears in, and an operator fires at
        the layer its last precondition was reached. That touches each (atom, operator)
        pair once instead of scanning every operator at every layer.
        """
        goal = self._goal
        if state & goal == goal:
            # Only negative goals can be unmet here: then at least one step is needed.
            return (1.0 if state & self._goal_neg else 0.0), ()
        graph = self._graph(state)
        if graph is None:
            return _INF, ()
        return self._extract(state, *graph)

    def _graph(self, state: int) -> tuple[dict[int, int], dict[int, int], int] | None:
        """Return (atom layer, operator layer, depth), or None if a goal is never reached."""
        counts = self._count.copy()
        users, adds = self._users, self._adds
        level: dict[int, int] = {}
        fired: dict[int, int] = {}
        current = bits(state)
        for b in current:
            level[b] = 0
        goals_left = {b for b in bits(self._goal) if b not in level}
        depth = 0
        for op in self._no_pre:
            fired[op] = 0
        pending = list(self._no_pre)
        while goals_left:
            nxt: list[int] = []
            for b in current:
                for op in users.get(b, ()):
                    c = counts[op] - 1
                    counts[op] = c
                    if c == 0:
                        fired[op] = depth
                        pending.append(op)
            for op in pending:
                for a in adds[op]:
                    if a not in level:
                        level[a] = depth + 1
                        nxt.append(a)
                        goals_left.discard(a)
            pending = []
            if not nxt:
                return None
            current = nxt
            depth += 1
        return level, fired, depth

    def _extract(
        self, state: int, level: dict[int, int], fired: dict[int, int], depth: int
    ) -> tuple[float, tuple[int, ...]]:
        """Extract a relaxed plan backwards, layer by layer, cheapest achiever first."""
        chosen: set[int] = set()
        helpful: set[int] = set()
        todo: dict[int, set[int]] = {}
        for b in bits(self._goal & ~state):
            todo.setdefault(level[b], set()).add(b)
        pres, achievers = self._pres, self._achievers
        for layer in range(depth, 0, -1):
            for bit in sorted(todo.get(layer, ())):
                best, best_cost = -1, 1 << 30
                for op in achievers.get(bit, ()):
                    if fired.get(op) == layer - 1:
                        cost = sum(level[p] for p in pres[op])
                        if cost < best_cost:
                            best, best_cost = op, cost
                if best < 0:
                    return _INF, ()
                if best in chosen:
                    continue
                chosen.add(best)
                if layer == 1 and best < self._steps:
                    helpful.add(self._action_of[best])
                for p in pres[best]:
                    lp = level[p]
                    if lp > 0:
                        todo.setdefault(lp, set()).add(p)
        h = sum(1 for op in chosen if op < self._steps)  # a rule is free, not a step
        return float(h), tuple(sorted(helpful))
