"""The planning task: a domain's schemas with one problem's objects, initial state and goal."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import TYPE_CHECKING, Any

from nsplan.errors import GroundingError
from nsplan.model.actions import GroundAction
from nsplan.model.atoms import Atom, Literal, State
from nsplan.model.schema import ActionSchema

if TYPE_CHECKING:
    from nsplan.model.grounding import SuccessorGenerator


def type_ancestors(types: Mapping[str, str | None], typ: str) -> frozenset[str]:
    """Return ``typ``, its ancestors in the ``type -> parent`` map, and ``object``."""
    chain, cur = {typ, "object"}, types.get(typ)
    while cur is not None and cur not in chain:
        chain.add(cur)
        cur = types.get(cur)
    return frozenset(chain)


@dataclass(frozen=True)
class Task:
    """A grounded-on-demand planning task.

    ``types`` maps each type to its parent (``object`` has none). ``objects`` maps every
    object *and* domain constant to its type; ``constants`` says which of them the domain
    declares, so the problem writer leaves them out of ``:objects``. ``domain_pddl`` is the
    domain text, handed unchanged to external planners.
    """

    name: str
    domain_name: str
    requirements: frozenset[str]
    types: Mapping[str, str | None]
    predicates: Mapping[str, tuple[tuple[str, ...], ...]]
    schemas: Mapping[str, ActionSchema]
    objects: Mapping[str, str]
    constants: frozenset[str]
    init: State
    goal: tuple[Literal, ...]
    domain_pddl: str
    # Derived data computed on first use; not part of equality.
    _memo: dict[str, Any] = field(default_factory=dict, compare=False, hash=False, repr=False)

    # -- types and objects -------------------------------------------------------------
    @cached_property
    def supertypes(self) -> Mapping[str, frozenset[str]]:
        """Map each type to itself and all its ancestors."""
        return {t: type_ancestors(self.types, t) for t in set(self.types) | {"object"}}

    @cached_property
    def objects_of_type(self) -> Mapping[str, tuple[str, ...]]:
        """Map each type to the sorted objects of that type or a subtype."""
        result: dict[str, list[str]] = {t: [] for t in self.supertypes}
        for obj, typ in sorted(self.objects.items()):
            for sup in self.supertypes.get(typ, frozenset({typ, "object"})):
                result.setdefault(sup, []).append(obj)
        return {t: tuple(objs) for t, objs in result.items()}

    def is_of_type(self, obj: str, types: Iterable[str]) -> bool:
        """Tell whether ``obj`` belongs to one of ``types`` (``either`` semantics)."""
        sups = self.supertypes.get(self.objects[obj], frozenset())
        return any(t in sups for t in types)

    # -- predicates over states --------------------------------------------------------
    @cached_property
    def static_predicates(self) -> frozenset[str]:
        """Return the predicates no action changes: their facts are fixed by ``init``."""
        changed: set[str] = set()
        for schema in self.schemas.values():
            changed.update(t.predicate for t in schema.add)
            changed.update(t.predicate for t in schema.delete)
            for eff in schema.effects:
                changed.update(t.predicate for t in eff.add)
                changed.update(t.predicate for t in eff.delete)
        return frozenset(p for p in self.predicates if p not in changed)

    @cached_property
    def static_facts(self) -> frozenset[Atom]:
        """Return the initial facts of static predicates."""
        static = self.static_predicates
        return frozenset(a for a in self.init if a[0] in static)

    def is_goal(self, state: State) -> bool:
        """Tell whether ``state`` satisfies every goal literal."""
        return all((lit.atom in state) is lit.positive for lit in self.goal)

    def unmet_goals(self, state: State) -> tuple[Literal, ...]:
        """Return the goal literals that are false in ``state``, in goal order."""
        return tuple(lit for lit in self.goal if (lit.atom in state) is not lit.positive)

    # -- grounding ---------------------------------------------------------------------
    def ground(self, name: str, args: Sequence[str]) -> GroundAction:
        """Ground one action by name and arguments, checking arity, objects and types.

        This grounds only the requested action, so checking a plan step never needs the full
        grounding of the task. Results are memoised per task.
        """
        key = (name.lower(), tuple(a.lower() for a in args))
        memo: dict[tuple[str, tuple[str, ...]], GroundAction] = self._memo.setdefault("ground", {})
        hit = memo.get(key)
        if hit is not None:
            return hit
        schema = self.schemas.get(key[0])
        if schema is None:
            raise GroundingError(f"unknown action {key[0]!r}")
        if len(key[1]) != schema.arity:
            raise GroundingError(
                f"action {key[0]!r} takes {schema.arity} argument(s), got {len(key[1])}"
            )
        binding: dict[str, str] = {}
        for param, obj in zip(schema.params, key[1], strict=True):
            if obj not in self.objects:
                raise GroundingError(f"unknown object {obj!r} in ({key[0]} {' '.join(key[1])})")
            if not self.is_of_type(obj, param.types):
                raise GroundingError(
                    f"object {obj!r} of type {self.objects[obj]!r} does not fit parameter "
                    f"{param.name} - {' or '.join(param.types)} of {key[0]!r}"
                )
            binding[param.name] = obj
        if not schema.equalities_hold(binding):
            raise GroundingError(
                f"({key[0]} {' '.join(key[1])}) violates an (in)equality in its precondition"
            )
        action = schema.instantiate(binding, self.objects_of_type)
        memo[key] = action
        return action

    def ground_all(self) -> tuple[GroundAction, ...]:
        """Return every ground action reachable in the delete relaxation, sorted.

        Computed once per task (see ``nsplan.model.grounding``); the statically pruned
        candidates are shared with sub-problems that keep the same static facts.
        """
        cached = self._memo.get("all")
        if cached is None:
            from nsplan.model.grounding import ground_static, relaxed_reachable

            shared = self._memo.get("static")
            if shared is None or shared[0] != self.static_facts:
                shared = (self.static_facts, ground_static(self))
                self._memo["static"] = shared
            cached = relaxed_reachable(self.init, shared[1])
            self._memo["all"] = cached
        return cached

    def successor_generator(self) -> SuccessorGenerator:
        """Return the (cached) successor generator over ``ground_all()``."""
        gen = self._memo.get("succ")
        if gen is None:
            from nsplan.model.grounding import SuccessorGenerator

            gen = SuccessorGenerator(self.ground_all())
            self._memo["succ"] = gen
        return gen

    # -- derived tasks -----------------------------------------------------------------
    def with_problem(
        self,
        init: Iterable[Atom] | None = None,
        goal: Iterable[Literal] | None = None,
        name: str | None = None,
    ) -> Task:
        """Return the task with the same domain and objects but a new init and/or goal."""
        return replace(
            self,
            name=name if name is not None else self.name,
            init=frozenset(init) if init is not None else self.init,
            goal=tuple(goal) if goal is not None else self.goal,
            # Single ground actions depend only on schemas and objects, and the statically
            # pruned grounding only on the static facts too (checked on use): share them.
            _memo={"ground": self._memo.setdefault("ground", {})}
            | ({"static": self._memo["static"]} if "static" in self._memo else {}),
        )

    def problem_pddl(self) -> str:
        """Write this task's problem (objects, init, goal) as PDDL text."""
        from nsplan.pddl.writer import write_problem

        return write_problem(self)
