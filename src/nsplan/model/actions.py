"""Ground actions and the transition function: the one place where states change."""

from __future__ import annotations

from dataclasses import dataclass, field

from nsplan.errors import InapplicableActionError
from nsplan.model.atoms import Atom, State, atom_str
from nsplan.model.formula import Condition


@dataclass(frozen=True, slots=True)
class ConditionalEffect:
    """A ``(when COND EFFECT)`` effect, ground: applies only where its condition holds."""

    pre_pos: frozenset[Atom]
    pre_neg: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]
    condition: Condition | None = None

    def fires(self, state: State) -> bool:
        """Tell whether the effect's condition holds in ``state``."""
        return (
            self.pre_pos <= state
            and self.pre_neg.isdisjoint(state)
            and (self.condition is None or self.condition.holds(state))
        )


@dataclass(frozen=True, slots=True)
class GroundAction:
    """A fully instantiated action.

    ``pre_pos``/``pre_neg`` are the positive and negative precondition atoms; static facts are
    kept in them too, so that a single action can be checked against any state without the task.
    ``condition`` is the rest of a non-conjunctive precondition (``or``, quantifiers), ground.
    """

    name: str
    args: tuple[str, ...]
    pre_pos: frozenset[Atom]
    pre_neg: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]
    cost: int = 1
    conditional: tuple[ConditionalEffect, ...] = field(default=())
    condition: Condition | None = None

    def applicable(self, state: State) -> bool:
        """Tell whether every precondition holds in ``state``."""
        return (
            self.pre_pos <= state
            and self.pre_neg.isdisjoint(state)
            and (self.condition is None or self.condition.holds(state))
        )

    def apply(self, state: State) -> State:
        """Return the successor of ``state``; raise if a precondition is false.

        Deletes come before adds (PDDL semantics: an atom both deleted and added stays true).
        Conditional effects are evaluated in the state *before* the action.
        """
        if not self.applicable(state):
            raise InapplicableActionError(
                f"{self} is not applicable: false preconditions "
                + ", ".join(self.false_preconditions(state))
            )
        return self.apply_unchecked(state)

    def apply_unchecked(self, state: State) -> State:
        """Return the successor of ``state`` without checking preconditions.

        For search code that already knows the action is applicable (it came from a successor
        generator), where the check would be paid twice.
        """
        if not self.conditional:
            return (state - self.delete) | self.add
        add, delete = set(self.add), set(self.delete)
        for eff in self.conditional:
            if eff.fires(state):
                add |= eff.add
                delete |= eff.delete
        return (state - delete) | add

    def false_preconditions(self, state: State) -> tuple[str, ...]:
        """List the preconditions that are false in ``state``, as PDDL text, sorted."""
        missing = [atom_str(a) for a in self.pre_pos if a not in state]
        present = [f"(not {atom_str(a)})" for a in self.pre_neg if a in state]
        general = (
            [str(self.condition)]
            if self.condition is not None and not self.condition.holds(state)
            else []
        )
        return tuple(sorted(missing) + sorted(present) + general)

    def __str__(self) -> str:
        return f"({self.name} {' '.join(self.args)})" if self.args else f"({self.name})"
