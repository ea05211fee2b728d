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

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING

from nsplan.errors import ConfigError
from nsplan.planners.bitset import bits, closure

if TYPE_CHECKING:
    from nsplan.planners.bitset import BitsetTask

__all__ = ["EXPLORATIONS", "FFHeuristic"]

#: How the relaxed graph is explored: picked by size, bit-parallel over operators, counting.
EXPLORATIONS = ("auto", "parallel", "counting")

_INF = float("inf")


class FFHeuristic:
    """h_FF with helpful actions over a ``BitsetTask``'s int states."""

    def __init__(self, bt: BitsetTask, exploration: str = "auto") -> None:
        if exploration not in EXPLORATIONS:
            raise ConfigError(
                f"exploration must be one of {', '.join(EXPLORATIONS)}, not {exploration!r}"
            )
        tables = bt.derived.get("ff")
        if tables is None:  # built once per layout: sub-problems share it
            tables = bt.derived["ff"] = _Operators(bt)
        self._ops = tables
        atoms = len(bt.atoms)  # a sub-problem's layout may number atoms no operator uses
        self._parallel = tables.parallel if exploration == "auto" else exploration == "parallel"
        self._user_masks: list[int] = []
        self._achiever_masks: list[int] = []
        if self._parallel:
            tables.build_masks()
            pad = [0] * (atoms - len(tables.user_masks))
            self._user_masks = tables.user_masks + pad
            self._achiever_masks = tables.achiever_masks + pad
        self._users = tables.users + [()] * (atoms - len(tables.users))
        self._achievers = tables.achievers + [()] * (atoms - len(tables.achievers))
        self._unreached = [-1] * atoms
        self._unfired = [-1] * len(tables.pres)
        self._goal = bt.goal_pos
        self._goal_neg = bt.goal_neg
        self._is_goal = [False] * atoms
        for bit in bits(bt.goal_pos):
            self._is_goal[bit] = True
        # The atoms whose layer matters: preconditions and goals (the rest block nothing).
        # One the init cannot reach even ignoring deletes is never reached from any state of
        # the search: its users stay blocked, once for all (a sub-problem searched over its
        # task's actions has many such atoms).
        reach = tables.reach(bt.init) if self._parallel else (1 << atoms) - 1
        self._relevant = [
            b for b in range(atoms) if (self._users[b] or self._is_goal[b]) and reach >> b & 1
        ]
        self._blocked = 0
        for b in range(len(self._user_masks)):
            if not reach >> b & 1:
                self._blocked |= self._user_masks[b]

    def __call__(self, state: int) -> float:
        """Return the relaxed plan length from ``state``, or infinity if the goal is unreachable."""
        return self.evaluate(state)[0]

    def evaluate(self, state: int) -> tuple[float, tuple[int, ...]]:
        """Return h_FF and the helpful actions (indices into ``BitsetTask.actions``).

        Both explorations give the same graph, so the same value and helpful actions; which
        one runs is a matter of speed only (``exploration``: ``auto`` picks by the task's
        size, ``_Operators.parallel``).
        """
        goal = self._goal
        if state & goal == goal:
            # Only negative goals can be unmet here: then at least one step is needed.
            return (1.0 if state & self._goal_neg else 0.0), ()
        if self._parallel:
            layers = self._layers_parallel(state)
            if layers is None:
                return _INF, ()
            level, fresh = layers
            masks = self._achiever_masks

            def fired(bit: int, layer: int) -> list[int]:
                return bits(masks[bit] & fresh[layer])

        else:
            graph = self._layers_counting(state)
            if graph is None:
                return _INF, ()
            level, at = graph
            achievers = self._achievers

            def fired(bit: int, layer: int) -> list[int]:
                return [op for op in achievers[bit] if at[op] == layer]

        return self._extract(state, level, fired)

    def _layers_counting(self, state: int) -> tuple[list[int], list[int]] | None:
        """Return (atom layer, operator layer), or None if a goal is never reached.

        By counting: each atom, when first reached, decrements the open-precondition
        counter of the operators it appears in, and an operator fires at the layer its last
        precondition was reached. That touches each (atom, operator) pair once. Layers are
        lists indexed by atom and by operator, -1 for never reached or fired.
        """
        ops = self._ops
        counts = ops.count.copy()
        users, adds, is_goal = self._users, ops.adds, self._is_goal
        level = self._unreached.copy()
        fired = self._unfired.copy()
        current = bits(state)
        for b in current:
            level[b] = 0
        goals_left = len(bits(self._goal & ~state))
        depth = 0
        pending = list(ops.no_pre)
        for op in pending:
            fired[op] = 0
        while goals_left:
            nxt: list[int] = []
            for b in current:
                for op in users[b]:
                    c = counts[op] - 1
                    counts[op] = c
                    if not c:
                        fired[op] = depth
                        pending.append(op)
            depth += 1
            for op in pending:
                for a in adds[op]:
                    if level[a] < 0:
                        level[a] = depth
                        nxt.append(a)
                        if is_goal[a]:
                            goals_left -= 1
            if not nxt:
                return None
            pending = []
            current = nxt
        return level, fired

    def _layers_parallel(self, state: int) -> tuple[list[int], list[int]] | None:
        """Return (atom layer, operators first fired per layer as masks), or None.

        Bit-parallel over operators: an operator is enabled unless one of its preconditions
        is unreached, so a layer's enabled set is the complement of the union of the
        unreached atoms' user masks, and an atom is reached when one of its achievers is
        newly enabled. Per layer that is two big-int operations per unreached atom.
        """
        user_masks, achiever_masks = self._user_masks, self._achiever_masks
        every = self._ops.every
        goal = self._goal
        level = self._unreached.copy()
        for b in bits(state):
            level[b] = 0
        unreached = [b for b in self._relevant if level[b] < 0]
        reached, enabled, depth = state, 0, 0
        fresh: list[int] = []
        while reached & goal != goal:
            blocked = self._blocked
            for b in unreached:
                blocked |= user_masks[b]
            now = every & ~blocked
            new = now & ~enabled
            fresh.append(new)
            depth += 1
            rest = []
            for b in unreached:
                if achiever_masks[b] & new:
                    level[b] = depth
                    reached |= 1 << b
                else:
                    rest.append(b)
            if len(rest) == len(unreached):
                return None
            unreached, enabled = rest, now
        return level, fresh

    def _extract(
        self, state: int, level: list[int], fired: Callable[[int, int], list[int]]
    ) -> tuple[float, tuple[int, ...]]:
        """Extract a relaxed plan backwards, layer by layer, cheapest achiever first.

        ``fired(bit, k)`` lists, lowest first, the achievers of ``bit`` first fired at
        layer ``k``; of those the one whose preconditions were reached earliest is chosen.
        """
        ops = self._ops
        chosen: set[int] = set()
        helpful: set[int] = set()
        unmet = bits(self._goal & ~state)
        todo: list[set[int]] = [set() for _ in range(max(level[b] for b in unmet) + 1)]
        for b in unmet:
            todo[level[b]].add(b)
        pres, at = ops.pres, level.__getitem__
        for layer in range(len(todo) - 1, 0, -1):
            for bit in sorted(todo[layer]):
                best, best_cost = -1, 1 << 30
                for op in fired(bit, layer - 1):
                    cost = sum(map(at, pres[op]))
                    if cost < best_cost:
                        best, best_cost = op, cost
                if best < 0:
                    return _INF, ()
                if best in chosen:
                    continue
                chosen.add(best)
                if layer == 1 and best < ops.steps:
                    helpful.add(ops.action_of[best])
                for p in pres[best]:
                    lp = level[p]
                    if lp > 0:
                        todo[lp].add(p)
        h = sum(1 for op in chosen if op < ops.steps)  # a rule is free, not a step
        return float(h), tuple(sorted(helpful))


class _Operators:
    """The relaxed operators of a ``BitsetTask``: goal-free, so sub-problems share them."""

    def __init__(self, bt: BitsetTask) -> None:
        pres: list[tuple[int, ...]] = list(bt.pre_bits)
        adds: list[tuple[int, ...]] = [tuple(bits(a)) for a in bt.add]
        action_of = list(range(len(bt.actions)))
        for i, effects in enumerate(bt.effects):
            for pos, _neg, _formula, add, _delete in effects:
                pres.append(tuple(bits(bt.pre[i] | pos)))
                adds.append(tuple(bits(add)))
                action_of.append(i)
        self.steps = len(pres)  # operators from here on are derived-predicate rules
        for needed, head in bt.rules:
            pres.append(tuple(bits(needed)))
            adds.append((head,))
        self.pres = pres
        self.adds = adds
        self.action_of = action_of
        self.count = [len(p) for p in pres]
        self.no_pre = [op for op, p in enumerate(pres) if not p]
        atoms = len(bt.atoms)
        users: list[list[int]] = [[] for _ in range(atoms)]
        for op, pre in enumerate(pres):
            for b in pre:
                users[b].append(op)
        achievers: list[list[int]] = [[] for _ in range(atoms)]
        for op, added in enumerate(adds):
            for b in added:
                achievers[b].append(op)
        #: Per atom bit, the operators needing it and those adding it.
        self.users: list[tuple[int, ...]] = [tuple(u) for u in users]
        self.achievers: list[tuple[int, ...]] = [tuple(a) for a in achievers]
        # The bit-parallel exploration costs about two big-int operations of len(pres) bits
        # per unreached atom and layer, the counting one a step per (atom, operator) pair;
        # measured on Barman-new (282 atoms, 1,670 operators) the first is 3x faster, and it
        # loses where operators are many (each operation reads len(pres) / 64 words).
        pairs = sum(self.count)
        words = len(pres) // 64 + 1
        self.parallel = _PARALLEL_LAYERS * 2 * atoms * (40 + words) < 100 * pairs
        self.user_masks: list[int] = []
        self.achiever_masks: list[int] = []
        self._pre_masks: list[int] = []
        self._add_masks: list[int] = []
        self.every = (1 << len(pres)) - 1

    def build_masks(self) -> None:
        """Give each atom its user and achiever masks over operators (once)."""
        if len(self.user_masks) < len(self.users):
            self.user_masks = [_mask(u) for u in self.users]
            self.achiever_masks = [_mask(a) for a in self.achievers]
            self._pre_masks = [_mask(p) for p in self.pres]
            self._add_masks = [_mask(a) for a in self.adds]

    def reach(self, state: int) -> int:
        """Return the atoms the operators reach from ``state`` (after ``build_masks``)."""
        return closure(state, self._pre_masks, self._add_masks)


#: The layers the choice between explorations assumes a relaxed graph has.
_PARALLEL_LAYERS = 8


def _mask(ops: Iterable[int]) -> int:
    m = 0
    for op in ops:
        m |= 1 << op
    return m
