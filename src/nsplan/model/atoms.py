"""Ground atoms, literals and states: the values every other module passes around.

An atom is a plain tuple ``(predicate, (arg, ...))`` of lower-case strings. Tuples hash and
compare fast, need no class machinery, and are immutable, so a state can be a ``frozenset``
of them and ``apply`` is two set operations. Atoms are interned per task (see
``nsplan.model.task``) so equal atoms are usually the same object, which makes set look-ups
short-circuit on identity.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TypeAlias

Atom: TypeAlias = tuple[str, tuple[str, ...]]
State: TypeAlias = frozenset[Atom]


@dataclass(frozen=True, slots=True)
class Literal:
    """A ground atom or its negation, as found in goals and subgoals."""

    atom: Atom
    positive: bool = True

    def holds(self, state: State) -> bool:
        """Tell whether this literal is true in ``state`` (closed-world assumption)."""
        return (self.atom in state) is self.positive

    def __str__(self) -> str:
        text = atom_str(self.atom)
        return text if self.positive else f"(not {text})"


def atom(predicate: str, *args: str) -> Atom:
    """Build an atom from a predicate name and arguments, normalising case."""
    return (predicate.lower(), tuple(a.lower() for a in args))


def atom_str(a: Atom) -> str:
    """Write an atom as PDDL text: ``(on a b)``."""
    pred, args = a
    return f"({pred} {' '.join(args)})" if args else f"({pred})"


def state_of(atoms: Iterable[Atom]) -> State:
    """Freeze an iterable of atoms into a state."""
    return frozenset(atoms)


def holds_all(literals: Iterable[Literal], state: State) -> bool:
    """Tell whether every literal of a conjunction holds in ``state``."""
    return all((lit.atom in state) is lit.positive for lit in literals)
