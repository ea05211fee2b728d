"""Group a problem's objects by type and pick out its static facts, from plain values.

These helpers take the pieces (objects, type closure, init, static predicates), not a
``Task``, so that grounding and the problem writer can use them without importing
``nsplan.model.task``: the task calls grounding and writing, never the reverse.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from collections.abc import Set as AbstractSet

from nsplan.model.atoms import Atom

__all__ = ["objects_of_type", "static_facts"]


def objects_of_type(
    objects: Mapping[str, str], supertypes: Mapping[str, frozenset[str]]
) -> dict[str, tuple[str, ...]]:
    """Map each type to the sorted objects of that type or a subtype.

    An object of an undeclared type counts as that type and ``object``, so a lenient
    problem still grounds.
    """
    result: dict[str, list[str]] = {t: [] for t in supertypes}
    for obj, typ in sorted(objects.items()):
        for sup in supertypes.get(typ, frozenset({typ, "object"})):
            result.setdefault(sup, []).append(obj)
    return {t: tuple(objs) for t, objs in result.items()}


def static_facts(init: Iterable[Atom], static_predicates: AbstractSet[str]) -> frozenset[Atom]:
    """Return the facts of ``init`` whose predicate no action changes."""
    return frozenset(a for a in init if a[0] in static_predicates)
