"""A parsed, checked planning domain: the value that problems are read and checked against.

A domain is parsed once (``nsplan.pddl.load_domain``) and shared: the formulation stage
checks many model-written candidate problems against one domain, and sub-problems of a task
keep it. Grounding results depend on the domain *and* the objects (and, for costs, the
function values), so the domain keeps a small memo of groundings keyed by those; tasks with
the same objects (every sub-problem from ``Task.with_problem``) find theirs there.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, TypeVar

from nsplan.errors import PDDLSemanticError
from nsplan.model.axioms import DerivedRule, stratify
from nsplan.model.schema import ActionSchema

_T = TypeVar("_T")

#: How many groundings (distinct object sets) a domain remembers; the oldest goes first.
_MEMO_SIZE = 16


def type_ancestors(types: Mapping[str, str | None], typ: str) -> frozenset[str]:
    """Return ``typ``, its ancestors in the ``type -> parent`` map, and ``object``."""
    chain, cur = {typ, "object"}, types.get(typ)
    while cur is not None and cur not in chain:
        chain.add(cur)
        cur = types.get(cur)
    return frozenset(chain)


def ancestors_of(parents: Mapping[str, tuple[str, ...]], typ: str) -> frozenset[str]:
    """Return ``typ``, all its ancestors (a type may have several parents) and ``object``."""
    seen, todo = {typ, "object"}, [typ]
    while todo:
        for parent in parents.get(todo.pop(), ()):
            if parent not in seen:
                seen.add(parent)
                todo.append(parent)
    return frozenset(seen)


@dataclass(frozen=True)
class Domain:
    """A domain: its name, requirements, types, predicates, constants, functions and actions.

    ``types`` maps each declared type to its first parent (``None`` for a root) and
    ``type_parents`` to all of them: IPC storage declares a type under two parents, which
    VAL accepts. ``predicates`` and ``functions`` map names to their argument types (each a
    tuple, for ``either``). ``constants`` maps constant names to types. ``domain_pddl`` is the
    text, handed unchanged to external planners; ``source`` names the file (not part of
    equality). ``warnings`` lists what was accepted leniently (a requirement not declared).
    ``axioms`` holds the ``(:derived ...)`` rules in file order; their predicates are in
    ``predicates`` too (PDDL declares them there) and listed in ``derived_predicates``.
    """

    name: str
    requirements: frozenset[str]
    types: Mapping[str, str | None]
    predicates: Mapping[str, tuple[tuple[str, ...], ...]]
    constants: Mapping[str, str]
    schemas: Mapping[str, ActionSchema]
    functions: Mapping[str, tuple[tuple[str, ...], ...]]
    domain_pddl: str
    type_parents: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    axioms: tuple[DerivedRule, ...] = ()
    source: str | None = field(default=None, compare=False)
    _memo: dict[Any, Any] = field(default_factory=dict, compare=False, hash=False, repr=False)

    @cached_property
    def supertypes(self) -> Mapping[str, frozenset[str]]:
        """Map each type to itself and all its ancestors."""
        parents = self.type_parents or {t: (p,) for t, p in self.types.items() if p is not None}
        return {t: ancestors_of(parents, t) for t in sorted(set(self.types) | {"object"})}

    @cached_property
    def derived_predicates(self) -> frozenset[str]:
        """Return the predicates defined by ``(:derived ...)`` rules."""
        return frozenset(rule.predicate for rule in self.axioms)

    @cached_property
    def axiom_order(self) -> tuple[tuple[str, ...], ...]:
        """Return the derived predicates by dependency component, in evaluation order.

        The reader refuses a domain that cannot be stratified; a ``Domain`` built by hand
        with such rules raises ``PDDLSemanticError`` here.
        """
        order = stratify(self.axioms)
        if isinstance(order, str):
            raise PDDLSemanticError(order, self.source)
        return order

    @cached_property
    def static_predicates(self) -> frozenset[str]:
        """Return the basic predicates no action changes: their facts are fixed by init.

        Derived predicates are never static, though no action changes them: their atoms
        follow the state.
        """
        changed: set[str] = set(self.derived_predicates)
        for schema in self.schemas.values():
            changed.update(t.predicate for t in schema.add)
            changed.update(t.predicate for t in schema.delete)
            for eff in schema.effects:
                changed.update(t.predicate for t in eff.add)
                changed.update(t.predicate for t in eff.delete)
        return frozenset(p for p in self.predicates if p not in changed)

    @property
    def has_costs(self) -> bool:
        """Tell whether the domain declares ``total-cost`` (so problems may minimise it)."""
        return "total-cost" in self.functions

    def remember(self, key: str, make: Callable[[], _T]) -> _T:
        """Return the value memoised under ``key``, computing it with ``make`` the first time.

        For facts about the domain that a higher layer derives once and every stage reads
        (which benchmark domain this is); the domain itself never looks at them.
        """
        values: dict[str, Any] = self._memo.setdefault("remembered", {})
        if key not in values:
            values[key] = make()
        return values[key]  # type: ignore[no-any-return]

    def grounding_memo(self, key: Any) -> dict[str, Any]:
        """Return the grounding memo for ``key`` (objects, function values, metric).

        Bounded: a formulation loop that checks hundreds of candidate problems must not keep
        every grounding alive.
        """
        memo: dict[Any, dict[str, Any]] = self._memo.setdefault("groundings", {})
        hit = memo.get(key)
        if hit is None:
            if len(memo) >= _MEMO_SIZE:
                memo.pop(next(iter(memo)))
            hit = memo[key] = {}
        return hit
