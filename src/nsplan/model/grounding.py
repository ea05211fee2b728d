"""Full grounding with static pruning and relaxed reachability, and a successor generator.

Planners that enumerate successors need every ground action; checking a given plan does not
(``Task.ground`` grounds one action). Grounding enumerates parameter bindings depth-first and
tests each static precondition as soon as its variables are bound, then keeps only actions
whose positive preconditions are reachable in the delete relaxation from the initial state.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from collections.abc import Set as AbstractSet

from nsplan.errors import GroundingError
from nsplan.model.actions import GroundAction
from nsplan.model.atoms import Atom, State
from nsplan.model.schema import ActionSchema, AtomTemplate

__all__ = ["SuccessorGenerator", "ground_static", "relaxed_reachable"]


def ground_static(
    schemas: Mapping[str, ActionSchema],
    objects_of_type: Mapping[str, tuple[str, ...]],
    static_predicates: AbstractSet[str],
    static_facts: AbstractSet[Atom],
    numeric: Mapping[Atom, int] | None = None,
) -> tuple[GroundAction, ...]:
    """Ground every action whose static preconditions and (in)equalities hold.

    This depends only on the schemas, the objects and the static facts, so sub-problems of
    one task (same objects, other fluents in init) can share it. ``numeric`` holds the
    function values when the problem minimises ``total-cost`` (None: every action costs 1).
    """
    candidates: list[GroundAction] = []
    for name in sorted(schemas):
        candidates.extend(
            _ground_schema(schemas[name], objects_of_type, static_predicates, static_facts, numeric)
        )
    return tuple(candidates)


def _ground_schema(
    schema: ActionSchema,
    objects_of_type: Mapping[str, tuple[str, ...]],
    static: AbstractSet[str],
    facts: AbstractSet[Atom],
    numeric: Mapping[Atom, int] | None,
) -> Iterator[GroundAction]:
    params = schema.params
    names = [p.name for p in params]
    depth_of = {n: i for i, n in enumerate(names)}

    def ready_at(terms: tuple[str, ...]) -> int:
        return max((depth_of[t] for t in terms if t[0] == "?"), default=-1)

    # Each check is scheduled at the depth where its last variable gets bound.
    levels = range(len(params) + 1)
    must_hold: list[list[AtomTemplate]] = [[] for _ in levels]
    must_fail: list[list[AtomTemplate]] = [[] for _ in levels]
    same: list[list[tuple[str, str]]] = [[] for _ in levels]
    differ: list[list[tuple[str, str]]] = [[] for _ in levels]
    for tpl in schema.pre_pos:
        if tpl.predicate in static:
            must_hold[ready_at(tpl.terms) + 1].append(tpl)
    for tpl in schema.pre_neg:
        if tpl.predicate in static:
            must_fail[ready_at(tpl.terms) + 1].append(tpl)
    for pair in schema.equal:
        same[ready_at(pair) + 1].append(pair)
    for pair in schema.distinct:
        differ[ready_at(pair) + 1].append(pair)
    domains = [sorted({o for t in p.types for o in objects_of_type.get(t, ())}) for p in params]
    binding: dict[str, str] = {}

    def value(term: str) -> str:
        return binding[term] if term[0] == "?" else term

    def passes(level: int) -> bool:
        return (
            all(t.ground(binding) in facts for t in must_hold[level])
            and not any(t.ground(binding) in facts for t in must_fail[level])
            and all(value(a) == value(b) for a, b in same[level])
            and all(value(a) != value(b) for a, b in differ[level])
        )

    def extend(i: int) -> Iterator[GroundAction]:
        if i == len(params):
            try:
                yield schema.instantiate(binding, objects_of_type, numeric)
            except GroundingError:
                pass  # its cost function has no value: VAL cannot apply it either
            return
        for obj in domains[i]:
            binding[names[i]] = obj
            if passes(i + 1):
                yield from extend(i + 1)
        binding.pop(names[i], None)

    if passes(0):
        yield from extend(0)


def relaxed_reachable(
    init: State,
    actions: Sequence[GroundAction],
    rules: Sequence[tuple[frozenset[Atom], Atom]] = (),
) -> tuple[GroundAction, ...]:
    """Keep the actions whose positive preconditions become true ignoring deletes.

    ``rules`` are ground derived-predicate rules as (atoms needed, head): they fire like
    actions, so an action that needs a derived atom is kept once its rule can fire.
    """
    needs: list[frozenset[Atom]] = [a.pre_pos for a in actions] + [r[0] for r in rules]
    gives: list[frozenset[Atom]] = []
    for a in actions:
        new = a.add
        for eff in a.conditional:  # over-approximate: any conditional add may happen
            new = new | eff.add
        gives.append(new)
    gives.extend(frozenset((r[1],)) for r in rules)
    waiting: dict[Atom, list[int]] = {}
    missing = [0] * len(needs)
    ready: list[int] = []
    for i, pre in enumerate(needs):
        need = [p for p in pre if p not in init]
        missing[i] = len(need)
        if not need:
            ready.append(i)
        for p in need:
            waiting.setdefault(p, []).append(i)
    reached: set[Atom] = set(init)
    keep = [False] * len(needs)
    while ready:
        i = ready.pop()
        if keep[i]:
            continue
        keep[i] = True
        for atom in gives[i] - reached:
            reached.add(atom)
            for j in waiting.pop(atom, ()):
                missing[j] -= 1
                if missing[j] == 0:
                    ready.append(j)
    return tuple(a for i, a in enumerate(actions) if keep[i])


class SuccessorGenerator:
    """Find the applicable actions of a state quickly, in a fixed (grounding) order.

    Each action is filed under one of its positive preconditions, chosen as the one fewest
    actions share, so a state only wakes the actions one of its atoms triggers. Results are
    sorted by grounding index so that search is reproducible whatever the hash seed.
    """

    __slots__ = ("actions", "_by_trigger", "_always")

    def __init__(self, actions: tuple[GroundAction, ...]) -> None:
        self.actions = actions
        freq = Counter(p for a in actions for p in a.pre_pos)
        by_trigger: dict[Atom, list[tuple[int, GroundAction]]] = {}
        always: list[tuple[int, GroundAction]] = []
        for i, a in enumerate(actions):
            if a.pre_pos:
                trigger = min(a.pre_pos, key=lambda p: (freq[p], p))
                by_trigger.setdefault(trigger, []).append((i, a))
            else:
                always.append((i, a))
        self._by_trigger = {k: tuple(v) for k, v in by_trigger.items()}
        self._always = tuple(always)

    def applicable(self, state: State) -> list[GroundAction]:
        """Return the actions applicable in ``state``, in grounding order."""
        found = [(i, a) for i, a in self._always if a.applicable(state)]
        index = self._by_trigger
        for atom in state:
            bucket = index.get(atom)
            if bucket:
                found.extend((i, a) for i, a in bucket if a.applicable(state))
        found.sort(key=_first)
        return [a for _, a in found]


def _first(pair: tuple[int, GroundAction]) -> int:
    return pair[0]
