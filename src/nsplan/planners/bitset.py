"""The search's view of a task: atoms numbered once, states as Python ints, one bit per atom.

Applicability is two mask tests and a transition two bit operations, which is what makes
the in-process searches (``nsplan.planners.search``) fast enough for the small sub-problems
of a decomposed task, where the 130 ms a Fast Downward process needs just to start
dominates. A state holds basic atoms only, so equal basic states are one state.

Most tasks are *mask-exact*: conjunctions of literals in preconditions and goals, no
conditional effects, no derived predicates. The rest are still searched correctly, at a
price per state: with derived predicates each expanded state is decoded and closed under
the axioms (``Task.derive``), and applicability, ``when`` conditions and goals are judged
on that derived state; an ``or``, ``imply`` or quantified condition is evaluated on the
decoded atoms by the model itself. ``exact`` tells which kind a task is, and
``unsupported()`` names what makes it inexact, for planners that refuse such tasks.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from nsplan.model import Atom, GroundAction, State, Task
    from nsplan.model.formula import Condition

__all__ = ["BitsetTask", "bits", "closure", "relaxed_atoms"]

#: Per conditional effect: (positive, negative condition masks, formula, add, delete masks).
_Effect = tuple[int, int, "Condition | None", int, int]
#: A relaxed derived-predicate rule: (the atoms it needs, the atom it derives).
_Rule = tuple[frozenset["Atom"], "Atom"]


#: Per byte value, the offsets of its set bits.
_BYTE_BITS = [[j for j in range(8) if b >> j & 1] for b in range(256)]


def bits(mask: int) -> list[int]:
    """Return the set bits of ``mask``, lowest first.

    A sparse mask is peeled a bit at a time; a dense one (a quarter of its bits set or
    more) is read a byte at a time, which is faster there because each peel of a long
    int copies it.
    """
    out: list[int] = []
    if mask.bit_count() * 4 < mask.bit_length():
        while mask:
            low = mask & -mask
            out.append(low.bit_length() - 1)
            mask ^= low
        return out
    extend, table, base = out.extend, _BYTE_BITS, 0
    for byte in mask.to_bytes((mask.bit_length() + 7) // 8, "little"):
        if byte:
            extend([base + j for j in table[byte]])
        base += 8
    return out


class _Layout:
    """What a task's ground actions give the search, shared by its sub-problems.

    A sub-problem differs from its task only in init and goal. When its init lies inside
    the delete-relaxed closure of the task's init (``reach``; always so for a state reached
    by applying actions) and it keeps the task's static facts, every action reachable from
    it is among the task's ground actions, so it is searched over those: same atom numbers,
    and the action masks, the trigger index and what heuristics derive from them
    (``derived``) are built once. Its own ``ground_all()`` is a subsequence of the task's
    (both are sorted), so successors come in the same order either way. Atoms first named
    by a later init or goal are numbered after the others (``extend``).
    """

    def __init__(self, task: Task, actions: tuple[GroundAction, ...], rules: list[_Rule]):
        ids: dict[Atom, int] = {}
        for a in sorted(task.init):
            ids.setdefault(a, len(ids))
        for act in actions:
            for group in (act.pre_pos, act.pre_neg, act.add, act.delete):
                for a in sorted(group):
                    ids.setdefault(a, len(ids))
        for lit in task.goal:
            ids.setdefault(lit.atom, len(ids))
        for act in actions:  # numbered last, so that exact tasks keep the numbering above
            for eff in act.conditional:
                for group in (eff.pre_pos, eff.pre_neg, eff.add, eff.delete):
                    for a in sorted(group):
                        ids.setdefault(a, len(ids))
        for needed, head in rules:
            for a in (*sorted(needed), head):
                ids.setdefault(a, len(ids))
        self.actions = actions
        self.derives = task.axioms is not None
        self.static_facts = task.static_facts
        self.ids = ids
        self.atoms: tuple[Atom, ...] = tuple(ids)
        self.pre = [self.mask(act.pre_pos) for act in actions]
        self.pre_neg = [self.mask(act.pre_neg) for act in actions]
        self.add = [self.mask(act.add) for act in actions]
        self.keep = [~self.mask(act.delete) for act in actions]
        self.rules = [(self.mask(needed), ids[head]) for needed, head in rules]
        self.effects: list[tuple[_Effect, ...]] = [
            tuple(
                (
                    self.mask(e.pre_pos),
                    self.mask(e.pre_neg),
                    e.condition,
                    self.mask(e.add),
                    self.mask(e.delete),
                )
                for e in act.conditional
            )
            for act in actions
        ]
        self.pre_bits = [tuple(bits(p)) for p in self.pre]
        self.by_trigger, self.always = _trigger_index(self.pre_bits)
        self.conditions = [act.condition for act in actions]
        self.conditional = any(act.conditional for act in actions)
        self.general = any(c is not None for c in self.conditions)
        #: Structures a heuristic builds from the masks alone, by name (``FFHeuristic``).
        self.derived: dict[str, Any] = {}
        self.reach = closure(self.mask(task.init), self.pre, self.add)

    def covers(self, task: Task) -> bool:
        """Tell whether every action reachable from ``task``'s init is one of ``actions``."""
        if task.static_facts != self.static_facts:
            return False
        ids, reach = self.ids, self.reach
        for atom in task.init:
            bit = ids.get(atom)
            if bit is None or not reach >> bit & 1:
                return False
        return True

    def mask(self, atoms: Iterable[Atom]) -> int:
        return _mask(self.ids, atoms)

    def extend(self, atoms: Iterable[Atom]) -> _Layout:
        """Return this layout with ``atoms`` numbered too (itself if it knows them all)."""
        new = [a for a in atoms if a not in self.ids]
        if not new:
            return self
        out = copy.copy(self)
        out.ids = dict(self.ids)
        for a in sorted(set(new)):
            out.ids[a] = len(out.ids)
        out.atoms = tuple(out.ids)
        return out


#: Layouts kept per grounding memo (one per distinct grounding that covers no other).
_LAYOUTS = 4


def _layout(task: Task) -> _Layout:
    """Return a shared layout covering ``task`` (built on first use), knowing its atoms."""
    kept: list[_Layout] = task.grounding_memo.setdefault("bitset-layouts", [])
    derives = task.axioms is not None
    for layout in kept:
        if layout.derives == derives and layout.covers(task):
            return layout.extend([*task.init, *(lit.atom for lit in task.goal)])
    axioms = task.axioms
    rules = axioms.relaxed_rules() if axioms is not None else []
    layout = _Layout(task, task.ground_all(), rules)
    if len(kept) >= _LAYOUTS:
        kept.pop(0)
    kept.append(layout)
    return layout


class BitsetTask:
    """A task's ground actions, goal and derived-predicate rules as masks over numbered atoms.

    ``pre``/``pre_neg``/``add``/``keep`` (the complement of the delete mask) are indexed like
    ``actions`` (grounding order): ``task.ground_all()``, or for a sub-problem its task's
    ground actions, which hold every action it can reach; ``ids`` maps an atom to its bit.
    Everything but the init and goal masks is shared with the task's sub-problems
    (``_Layout``); ``derived`` is where heuristics keep what they build from the masks.
    """

    def __init__(self, task: Task) -> None:
        axioms = task.axioms
        layout = _layout(task)
        actions = layout.actions
        self.task = task
        self.ids = layout.ids
        self.atoms = layout.atoms
        self.actions = actions
        self.conditional = layout.conditional
        self.pre, self.pre_neg = layout.pre, layout.pre_neg
        self.add, self.keep = layout.add, layout.keep
        self.goal_pos = self.mask(lit.atom for lit in task.goal if lit.positive)
        self.goal_neg = self.mask(lit.atom for lit in task.goal if not lit.positive)
        self.init = self.mask(task.init)
        #: Derived-predicate rules relaxed (negation ignored): (needed mask, head bit).
        self.rules = layout.rules
        self.effects = layout.effects
        self.derived = layout.derived
        self._conditions = layout.conditions
        self._derives = axioms is not None
        self._general = layout.general
        self._goal_full = self._derives or task.goal_condition is not None
        self.exact = not (self._derives or self.conditional or self._general) and (
            task.goal_condition is None
        )
        #: Each action's positive precondition bits, lowest first.
        self.pre_bits = layout.pre_bits
        self._by_trigger, self._always = layout.by_trigger, layout.always

    def unsupported(self) -> str | None:
        """Name what the masks alone cannot express (None for a mask-exact task)."""
        if self._derives:
            return "derived predicates"
        if self.conditional:
            return "conditional effects"
        if self._general:
            return "non-conjunctive preconditions (or, imply, forall, exists)"
        if self.task.goal_condition is not None:
            return "non-conjunctive goals (or, imply, forall, exists)"
        return None

    def relaxed_closure(self, state: int, allowed: Iterable[int] | None = None) -> int:
        """Return the atoms reachable from ``state`` ignoring deletes (delete relaxation).

        ``allowed`` limits the actions (indices) that may be used; None allows them all.
        Negative preconditions and conditions beyond the masks are ignored, so the closure
        over-approximates what is reachable, as a relaxation should.
        """
        return closure(state, self.pre, self.add, allowed)

    def mask(self, atoms: Iterable[Atom]) -> int:
        """Return the bit mask of ``atoms`` (atoms known to this task)."""
        return _mask(self.ids, atoms)

    def decode(self, state: int) -> State:
        """Return the atoms of ``state`` as the model's frozenset state."""
        atoms = self.atoms
        return frozenset(atoms[b] for b in bits(state))

    def is_goal(self, state: int) -> bool:
        """Tell whether ``state`` satisfies the goal (judged on its derived state if needed)."""
        if self._goal_full:
            full, atoms = self._full(state)
            condition = self.task.goal_condition
            if condition is not None and not condition.holds(atoms):
                return False
            state = full
        return state & self.goal_pos == self.goal_pos and not state & self.goal_neg

    def successors(self, state: int) -> list[tuple[int, int]]:
        """Return (action index, successor) for each applicable action, in grounding order.

        Each action is filed under its rarest precondition bit, so a state wakes only the
        actions one of its atoms triggers, instead of testing every action.
        """
        if not self.exact:
            return self._general_successors(state)
        pre, pre_neg, add, keep = self.pre, self.pre_neg, self.add, self.keep
        candidates = set(self._always)
        index = self._by_trigger
        for bit in bits(state):
            candidates.update(index.get(bit, ()))
        out = []
        for i in sorted(candidates):
            p = pre[i]
            if p & state == p and not state & pre_neg[i]:
                out.append((i, (state & keep[i]) | add[i]))
        return out

    def _general_successors(self, state: int) -> list[tuple[int, int]]:
        full, atoms = self._full(state)
        pre, pre_neg, add, keep = self.pre, self.pre_neg, self.add, self.keep
        conditions, effects = self._conditions, self.effects
        candidates = set(self._always)
        for bit in bits(full):
            candidates.update(self._by_trigger.get(bit, ()))
        out = []
        for i in sorted(candidates):
            p = pre[i]
            if p & full != p or full & pre_neg[i]:
                continue
            condition = conditions[i]
            if condition is not None and not condition.holds(atoms):
                continue
            added, kept = add[i], keep[i]
            for pos, neg, formula, eff_add, eff_delete in effects[i]:
                # A ``when`` is judged on the state before the action, derived atoms included.
                if pos & full == pos and not full & neg:
                    if formula is None or formula.holds(atoms):
                        added |= eff_add
                        kept &= ~eff_delete
            out.append((i, (state & kept) | added))
        return out

    def _full(self, state: int) -> tuple[int, State]:
        """Return ``state`` with its derived atoms, as a mask and as the model's atoms."""
        atoms = self.decode(state)
        if not self._derives:
            return state, atoms
        atoms = self.task.derive(atoms)
        ids = self.ids
        full = state
        for a in atoms:
            bit = ids.get(a)  # a derived atom no action, goal or rule mentions stays unnumbered
            if bit is not None:
                full |= 1 << bit
        return full, atoms


def _mask(ids: dict[Atom, int], atoms: Iterable[Atom]) -> int:
    m = 0
    for a in atoms:
        m |= 1 << ids[a]
    return m


def closure(
    state: int, pre: list[int], add: list[int], allowed: Iterable[int] | None = None
) -> int:
    """Return the atoms reachable from ``state`` by the actions ``allowed``, ignoring deletes."""
    pending = list(range(len(pre)) if allowed is None else allowed)
    reached = state
    while True:
        new, rest = reached, []
        for i in pending:
            if pre[i] & new == pre[i]:
                new |= add[i]
            else:
                rest.append(i)
        if new == reached:
            return reached
        reached, pending = new, rest


def _trigger_index(
    pre_bits: list[tuple[int, ...]],
) -> tuple[dict[int, tuple[int, ...]], tuple[int, ...]]:
    """File each action under its rarest precondition bit; list those without any."""
    freq: dict[int, int] = {}
    for found in pre_bits:
        for bit in found:
            freq[bit] = freq.get(bit, 0) + 1
    index: dict[int, list[int]] = {}
    always = []
    for i, found in enumerate(pre_bits):
        if found:
            trigger = min(found, key=lambda b: (freq[b], b))
            index.setdefault(trigger, []).append(i)
        else:
            always.append(i)
    return {k: tuple(v) for k, v in index.items()}, tuple(always)


def relaxed_atoms(task: Task) -> frozenset[Atom]:
    """Return the atoms reachable from ``task``'s init ignoring deletes.

    The closure runs over the actions' unconditional effects (``BitsetTask.relaxed_closure``),
    so an atom only a conditional effect adds is not in it.
    """
    bt = BitsetTask(task)
    reached = bt.relaxed_closure(bt.init)
    return frozenset(a for a, bit in bt.ids.items() if reached >> bit & 1)
