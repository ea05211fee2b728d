"""Lifted formulas (quantified, disjunctive) and the ground conditions they expand into.

Most preconditions are conjunctions of literals, kept as tuples in ``ActionSchema`` because
grounding them is a tuple substitution. What is left (``or``, ``imply``, ``forall``,
``exists``, negated compounds, and equalities under a quantifier) is a ``Formula``, grounded
into a ``Condition``: quantifiers are expanded over the objects of their types and
(in)equalities are decided at grounding time, so a condition mentions only atoms and is
evaluated on a state by ``holds``. ``imply`` is read as ``(or (not a) b)``, as VAL does.
"""

from __future__ import annotations

from collections.abc import Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass

from nsplan.model.atoms import Atom, atom_str


@dataclass(frozen=True, slots=True)
class AtomTemplate:
    """An atom whose terms may be variables (strings starting with ``?``)."""

    predicate: str
    terms: tuple[str, ...]

    def ground(self, binding: Mapping[str, str]) -> Atom:
        """Substitute variables by objects; constants stay as they are."""
        return (self.predicate, tuple(binding[t] if t[0] == "?" else t for t in self.terms))


@dataclass(frozen=True, slots=True)
class Parameter:
    """An action (or quantifier) parameter: a variable name and its allowed types (``either``)."""

    name: str
    types: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Condition:
    """A ground condition: ``atom``, ``not``, ``and``, ``or``; ``and()`` is true, ``or()`` false."""

    op: str
    atom: Atom | None = None
    parts: tuple[Condition, ...] = ()

    def holds(self, state: AbstractSet[Atom]) -> bool:
        """Tell whether the condition is true in ``state`` (closed world; any set of atoms,
        so that axiom evaluation can test a state it is still building)."""
        op = self.op
        if op == "atom":
            return self.atom in state
        if op == "not":
            return not self.parts[0].holds(state)
        if op == "and":
            return all(p.holds(state) for p in self.parts)
        return any(p.holds(state) for p in self.parts)

    def atoms(self) -> frozenset[Atom]:
        """Return every atom the condition mentions."""
        if self.atom is not None:
            return frozenset((self.atom,))
        return frozenset().union(*(p.atoms() for p in self.parts))

    def __str__(self) -> str:
        if self.atom is not None:
            return atom_str(self.atom)
        if self.op == "not":
            return f"(not {self.parts[0]})"
        return f"({self.op}{''.join(' ' + str(p) for p in self.parts)})"


TRUE = Condition("and")
FALSE = Condition("or")


def conjoin(parts: list[Condition]) -> Condition:
    """Return the simplified conjunction of ``parts``."""
    kept: list[Condition] = []
    for p in parts:
        if p == FALSE:
            return FALSE
        if p != TRUE:
            kept.extend(p.parts if p.op == "and" else (p,))
    return kept[0] if len(kept) == 1 else Condition("and", None, tuple(kept))


def disjoin(parts: list[Condition]) -> Condition:
    """Return the simplified disjunction of ``parts``."""
    kept: list[Condition] = []
    for p in parts:
        if p == TRUE:
            return TRUE
        if p != FALSE:
            kept.extend(p.parts if p.op == "or" else (p,))
    return kept[0] if len(kept) == 1 else Condition("or", None, tuple(kept))


def negate(part: Condition) -> Condition:
    """Return the simplified negation of ``part``."""
    if part == TRUE:
        return FALSE
    if part == FALSE:
        return TRUE
    if part.op == "not":
        return part.parts[0]
    return Condition("not", None, (part,))


@dataclass(frozen=True, slots=True)
class Formula:
    """A lifted formula: ``atom``, ``eq`` (two terms), ``not``, ``and``, ``or``, ``forall``,
    ``exists``; quantifiers bind ``params`` over ``parts[0]``."""

    op: str
    atom: AtomTemplate | None = None
    terms: tuple[str, ...] = ()
    parts: tuple[Formula, ...] = ()
    params: tuple[Parameter, ...] = ()

    def ground(
        self, binding: Mapping[str, str], objects_of_type: Mapping[str, tuple[str, ...]]
    ) -> Condition:
        """Expand quantifiers, decide (in)equalities and substitute ``binding``."""
        op = self.op
        if op == "atom":
            if self.atom is None:
                raise ValueError("an 'atom' formula needs its atom")
            return Condition("atom", self.atom.ground(binding))
        if op == "eq":
            left, right = (binding[t] if t[0] == "?" else t for t in self.terms)
            return TRUE if left == right else FALSE
        if op == "not":
            return negate(self.parts[0].ground(binding, objects_of_type))
        if op in ("and", "or"):
            subs = [p.ground(binding, objects_of_type) for p in self.parts]
            return conjoin(subs) if op == "and" else disjoin(subs)
        subs = [
            self.parts[0].ground(b, objects_of_type)
            for b in quantified_bindings(self.params, binding, objects_of_type)
        ]
        return conjoin(subs) if op == "forall" else disjoin(subs)


def quantified_bindings(
    params: tuple[Parameter, ...],
    binding: Mapping[str, str],
    objects_of_type: Mapping[str, tuple[str, ...]],
) -> list[dict[str, str]]:
    """Expand the bindings of quantified variables, extending ``binding``, in sorted order."""
    result = [dict(binding)]
    for param in params:
        domain = sorted({o for t in param.types for o in objects_of_type.get(t, ())})
        result = [{**b, param.name: obj} for b in result for obj in domain]
    return result
