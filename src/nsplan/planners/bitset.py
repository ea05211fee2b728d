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

from collections.abc import Iterable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from nsplan.model import Atom, GroundAction, State, Task
    from nsplan.model.formula import Condition

__all__ = ["BitsetTask", "bits", "relaxed_atoms"]

#: Per conditional effect: (positive, negative condition masks, formula, add, delete masks).
_Effect = tuple[int, int, "Condition | None", int, int]


def bits(mask: int) -> list[int]:
    """Return the set bits of ``mask``, lowest first."""
    out = []
    while mask:
        low = mask & -mask
        out.append(low.bit_length() - 1)
        mask ^= low
    return out


class BitsetTask:
    """A task's ground actions, goal and derived-predicate rules as masks over numbered atoms.

    ``pre``/``pre_neg``/``add``/``keep`` (the complement of the delete mask) are indexed like
    ``actions`` (``task.ground_all()``, grounding order); ``ids`` maps an atom to its bit.
    """

    def __init__(self, task: Task) -> None:
        actions = task.ground_all()
        axioms = task.axioms
        rules = axioms.relaxed_rules() if axioms is not None else []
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
        self.task = task
        self.ids = ids
        self.atoms: tuple[Atom, ...] = tuple(ids)
        self.actions: tuple[GroundAction, ...] = actions
        self.conditional = any(act.conditional for act in actions)
        self.pre = [self.mask(act.pre_pos) for act in actions]
        self.pre_neg = [self.mask(act.pre_neg) for act in actions]
        self.add = [self.mask(act.add) for act in actions]
        self.keep = [~self.mask(act.delete) for act in actions]
        self.goal_pos = self.mask(lit.atom for lit in task.goal if lit.positive)
        self.goal_neg = self.mask(lit.atom for lit in task.goal if not lit.positive)
        self.init = self.mask(task.init)
        #: Derived-predicate rules relaxed (negation ignored): (needed mask, head bit).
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
        self._conditions = [act.condition for act in actions]
        self._derives = axioms is not None
        self._general = any(c is not None for c in self._conditions)
        self._goal_full = self._derives or task.goal_condition is not None
        self.exact = not (self._derives or self.conditional or self._general) and (
            task.goal_condition is None
        )
        #: Each action's positive precondition bits, lowest first.
        self.pre_bits = [tuple(bits(p)) for p in self.pre]
        self._by_trigger, self._always = _trigger_index(self.pre_bits)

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
        pending = list(range(len(self.actions)) if allowed is None else allowed)
        pre, add = self.pre, self.add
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

    def mask(self, atoms: Iterable[Atom]) -> int:
        """Return the bit mask of ``atoms`` (atoms known to this task)."""
        ids = self.ids
        m = 0
        for a in atoms:
            m |= 1 << ids[a]
        return m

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
