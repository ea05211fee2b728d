"""Read a Fast Downward translation (``output.sas``) and write it with a new init and goal.

A sub-problem differs from its problem only in its initial state and goal, so the
translator's output for one of them serves the others once their init and goal are written
as values of its SAS variables. ``SASTask.read`` splits the file into the part before the
``begin_state`` section (header, variables, mutex groups), the state, the goal, and the rest
(operators, axioms), kept verbatim; ``SASTask.encode`` writes a sub-problem into it.

The encoding refuses (``SASEncodingError``) every state the translation cannot stand for,
so that a search never runs on a task that lacks the sub-problem's actions:

- each atom of the state is the ``Atom`` value of a variable, or a *constant* of the
  translation (an atom of the translated init with no SAS fact: a static fact, or a fluent
  no reachable action changes), and every constant holds in the state;
- at most one atom per variable holds, and a variable none of whose atoms holds has a
  ``<none of those>`` or ``NegatedAtom`` value to take;
- no mutex group of the translation has two of its facts true.

A state that passes lies within the translation's reach: its atoms are all reachable
(relaxed) from the translated init, so every action applicable after it was instantiated,
and the values the translator dropped as unreachable in their variable's transition graph
are not among its values, so the operators dropped with them cannot fire from it either.
A goal literal is a ``(var, value)`` pair: a positive atom's ``Atom`` value, a negative
one's ``NegatedAtom`` value (a negated atom in a multi-valued variable is a disjunction,
which a SAS goal cannot say); a literal on a constant or on an atom no state reaches is
decided at once (dropped when it holds, refused when it cannot).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from nsplan.errors import NsplanError

if TYPE_CHECKING:
    from nsplan.model import Atom, Literal

__all__ = ["SASEncodingError", "SASTask", "SASVariable"]

_NONE_OF_THOSE = "<none of those>"


class SASEncodingError(NsplanError, ValueError):
    """A sub-problem's state or goal cannot be written in a translated task's variables."""


@dataclass(frozen=True, slots=True)
class SASVariable:
    """One SAS variable: its axiom layer (-1: a state variable) and its value names."""

    name: str
    axiom_layer: int
    values: tuple[str, ...]

    @property
    def derived(self) -> bool:
        """Tell whether the search computes this variable from axioms."""
        return self.axiom_layer >= 0


@dataclass(frozen=True, slots=True)
class SASTask:
    """A translated task split around its init and goal, with its facts indexed by atom.

    ``facts`` maps an atom to the (variable, value) of its ``Atom`` value; ``negated`` to
    the (variable, value) of its ``NegatedAtom`` value; ``default`` holds, per variable, the
    value it takes when none of its atoms holds (``<none of those>`` or ``NegatedAtom``;
    None: one of its atoms always holds).
    """

    head: str
    tail: str
    variables: tuple[SASVariable, ...]
    mutexes: tuple[tuple[tuple[int, int], ...], ...]
    init: tuple[int, ...]
    facts: Mapping[Atom, tuple[int, int]]
    negated: Mapping[Atom, tuple[int, int]]
    default: tuple[int | None, ...]

    @classmethod
    def read(cls, text: str) -> SASTask:
        """Parse a translator output file (SAS format version 3)."""
        begin = text.find("\nbegin_state\n")
        end = text.find("\nend_goal\n", begin)
        if begin < 0 or end < 0:
            raise SASEncodingError("not a Fast Downward translation: no state or goal section")
        head, tail = text[: begin + 1], text[end + len("\nend_goal\n") :]
        lines = head.splitlines()
        variables, at = _read_variables(lines)
        mutexes = _read_mutexes(lines, at)
        state = text[begin + len("\nbegin_state\n") : text.find("\nend_state\n", begin)]
        init = tuple(int(v) for v in state.split())
        if len(init) != len(variables):
            raise SASEncodingError("the translation's state section does not match its variables")
        facts: dict[Atom, tuple[int, int]] = {}
        negated: dict[Atom, tuple[int, int]] = {}
        default: list[int | None] = []
        for var, variable in enumerate(variables):
            fallback: int | None = None
            for val, name in enumerate(variable.values):
                if name == _NONE_OF_THOSE:
                    fallback = val
                elif name.startswith("Atom "):
                    facts[_atom(name[5:])] = (var, val)
                elif name.startswith("NegatedAtom "):
                    negated[_atom(name[12:])] = (var, val)
                    fallback = val
            default.append(fallback)
        return cls(head, tail, variables, mutexes, init, facts, negated, tuple(default))

    def constants(self, init: Iterable[Atom]) -> frozenset[Atom]:
        """Return the atoms of the translated ``init`` with no SAS fact (fixed true)."""
        return frozenset(a for a in init if a not in self.facts)

    def encode(
        self, state: Iterable[Atom], goal: Iterable[Literal], constants: frozenset[Atom]
    ) -> str:
        """Return the task's text with ``state`` as its init and ``goal`` as its goal.

        ``constants`` are the translation's constants (``constants``). Raises
        ``SASEncodingError`` naming the first atom or literal that cannot be written.
        """
        values = self.encode_state(state, constants)
        pairs = self.encode_goal(goal, constants)
        state_text = "\n".join(str(v) for v in values)
        goal_text = "\n".join(f"{var} {val}" for var, val in pairs)
        return (
            f"{self.head}begin_state\n{state_text}\nend_state\n"
            f"begin_goal\n{len(pairs)}\n{goal_text}\nend_goal\n{self.tail}"
        )

    def encode_state(self, state: Iterable[Atom], constants: frozenset[Atom]) -> list[int]:
        """Return one value per variable for ``state`` (derived ones keep their default)."""
        values: list[int | None] = [None] * len(self.variables)
        atoms = frozenset(state)
        for a in sorted(atoms):
            fact = self.facts.get(a)
            if fact is None:
                if a in constants:
                    continue
                raise SASEncodingError(f"state atom {_show(a)} has no fact in the translation")
            var, val = fact
            if values[var] is not None:
                raise SASEncodingError(
                    f"state atom {_show(a)} shares variable {self.variables[var].name} with "
                    "another true atom"
                )
            values[var] = val
        missing = sorted(c for c in constants if c not in atoms)
        if missing:
            raise SASEncodingError(f"constant {_show(missing[0])} of the translation is false")
        out: list[int] = []
        for var, value in enumerate(values):
            if value is None:
                variable = self.variables[var]
                value = self.init[var] if variable.derived else self.default[var]
                if value is None:
                    raise SASEncodingError(
                        f"no atom of variable {variable.name} holds and it has no other value"
                    )
            out.append(value)
        for group in self.mutexes:
            if sum(1 for var, val in group if out[var] == val) > 1:
                raise SASEncodingError("the state violates a mutex group of the translation")
        return out

    def encode_goal(
        self, goal: Iterable[Literal], constants: frozenset[Atom]
    ) -> list[tuple[int, int]]:
        """Return the (variable, value) pairs of ``goal``, by variable."""
        pairs: dict[int, int] = {}
        for lit in goal:
            a = lit.atom
            if lit.positive:
                fact = self.facts.get(a)
                if fact is None:
                    if a in constants:
                        continue  # holds in every state the translation stands for
                    raise SASEncodingError(f"goal atom {_show(a)} has no fact in the translation")
            else:
                fact = self.negated.get(a)
                if fact is None:
                    if a in constants:
                        raise SASEncodingError(f"goal (not {_show(a)}) negates a constant")
                    if a in self.facts:
                        raise SASEncodingError(
                            f"goal (not {_show(a)}) is a disjunction of its variable's values"
                        )
                    continue  # an atom no state of the translation reaches
            var, val = fact
            if pairs.get(var, val) != val:
                raise SASEncodingError(f"goal literals on {_show(a)} ask two values of a variable")
            pairs[var] = val
        if not pairs:
            raise SASEncodingError("the goal has no literal left to search for")
        return sorted(pairs.items())


def _read_variables(lines: list[str]) -> tuple[tuple[SASVariable, ...], int]:
    """Read the variables section; return them and the index of the line after it."""
    try:
        at = lines.index("end_metric") + 1
        count = int(lines[at])
        at += 1
        variables: list[SASVariable] = []
        for _ in range(count):
            if lines[at] != "begin_variable":
                raise SASEncodingError(f"expected begin_variable, got {lines[at]!r}")
            name, layer, size = lines[at + 1], int(lines[at + 2]), int(lines[at + 3])
            values = tuple(lines[at + 4 : at + 4 + size])
            variables.append(SASVariable(name, layer, values))
            at += 5 + size  # the values and end_variable
    except (ValueError, IndexError) as exc:
        raise SASEncodingError(f"malformed variables section: {exc}") from None
    return tuple(variables), at


def _read_mutexes(lines: list[str], at: int) -> tuple[tuple[tuple[int, int], ...], ...]:
    try:
        groups: list[tuple[tuple[int, int], ...]] = []
        for _ in range(int(lines[at])):
            size = int(lines[at + 2])
            facts = lines[at + 3 : at + 3 + size]
            groups.append(tuple((int(v), int(x)) for v, x in (f.split() for f in facts)))
            at += 3 + size  # the next group begins after this one's end line
    except (ValueError, IndexError) as exc:
        raise SASEncodingError(f"malformed mutex section: {exc}") from None
    return tuple(groups)


def _atom(text: str) -> Atom:
    """Read a translator fact name, ``on(b1, b2)``, as an atom."""
    pred, _, rest = text.partition("(")
    inner = rest.rstrip()
    inner = inner[:-1] if inner.endswith(")") else inner
    args = tuple(a.strip() for a in inner.split(",")) if inner.strip() else ()
    return (pred.strip(), args)


def _show(a: Atom) -> str:
    pred, args = a
    return f"({' '.join((pred, *args))})"
