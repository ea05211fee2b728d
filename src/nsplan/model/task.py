"""The planning task: a parsed domain with one problem's objects, initial state and goal."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

from nsplan.errors import GroundingError
from nsplan.model.actions import GroundAction
from nsplan.model.atoms import Atom, Literal, State
from nsplan.model.axioms import AxiomEvaluator
from nsplan.model.domain import Domain, type_ancestors
from nsplan.model.formula import Condition
from nsplan.model.grounding import SuccessorGenerator, ground_static, relaxed_reachable
from nsplan.model.objects import objects_of_type, static_facts
from nsplan.model.schema import ActionSchema
from nsplan.model.text import problem_text

__all__ = ["Task", "type_ancestors"]


@dataclass(frozen=True)
class Task:
    """A planning task: a parsed ``Domain`` plus one problem (objects, init, goal).

    ``objects`` maps every object *and* domain constant to its type. ``goal`` is the goal's
    conjunction of literals; a goal that is not a conjunction of literals (``or``,
    quantifiers) keeps the rest, ground, in ``goal_condition``. ``numeric`` holds the
    problem's function values (``(= (road-length a b) 10)``) and ``metric`` tells whether
    the problem minimises ``total-cost`` (otherwise every action costs 1, as VAL counts).
    The domain's fields are reachable from the task too (``task.schemas``, ``task.types``...).
    """

    domain: Domain
    name: str
    objects: Mapping[str, str]
    init: State
    goal: tuple[Literal, ...]
    goal_condition: Condition | None = None
    numeric: Mapping[Atom, int] = field(default_factory=dict)
    metric: bool = False
    problem_warnings: tuple[str, ...] = ()
    # Derived data computed on first use; not part of equality.
    _memo: dict[str, Any] = field(default_factory=dict, compare=False, hash=False, repr=False)

    # -- the domain's fields -----------------------------------------------------------
    @property
    def domain_name(self) -> str:
        """Return the domain's name."""
        return self.domain.name

    @property
    def requirements(self) -> frozenset[str]:
        """Return the domain's requirements."""
        return self.domain.requirements

    @property
    def types(self) -> Mapping[str, str | None]:
        """Map each type to its (first) parent."""
        return self.domain.types

    @property
    def predicates(self) -> Mapping[str, tuple[tuple[str, ...], ...]]:
        """Map each predicate to its argument types."""
        return self.domain.predicates

    @property
    def schemas(self) -> Mapping[str, ActionSchema]:
        """Map each action name to its schema."""
        return self.domain.schemas

    @property
    def constants(self) -> frozenset[str]:
        """Return the names of the domain's constants (left out of the problem's :objects)."""
        return frozenset(self.domain.constants)

    @property
    def domain_pddl(self) -> str:
        """Return the domain's PDDL text."""
        return self.domain.domain_pddl

    @property
    def warnings(self) -> tuple[str, ...]:
        """Return what the domain and problem were accepted with leniently."""
        return self.domain.warnings + self.problem_warnings

    # -- types and objects -------------------------------------------------------------
    @property
    def supertypes(self) -> Mapping[str, frozenset[str]]:
        """Map each type to itself and all its ancestors."""
        return self.domain.supertypes

    @cached_property
    def objects_of_type(self) -> Mapping[str, tuple[str, ...]]:
        """Map each type to the sorted objects of that type or a subtype."""
        return objects_of_type(self.objects, self.supertypes)

    def is_of_type(self, obj: str, types: Iterable[str]) -> bool:
        """Tell whether ``obj`` belongs to one of ``types`` (``either`` semantics)."""
        sups = self.supertypes.get(self.objects[obj], frozenset())
        return any(t in sups for t in types)

    # -- predicates over states --------------------------------------------------------
    @property
    def static_predicates(self) -> frozenset[str]:
        """Return the predicates no action changes: their facts are fixed by ``init``."""
        return self.domain.static_predicates

    @cached_property
    def static_facts(self) -> frozenset[Atom]:
        """Return the initial facts of static predicates."""
        return static_facts(self.init, self.static_predicates)

    def is_goal(self, state: State) -> bool:
        """Tell whether ``state`` satisfies every goal literal (and the goal condition).

        With derived predicates the goal is judged on ``derive(state)``.
        """
        if self.domain.axioms:
            state = self.derive(state)
        return all((lit.atom in state) is lit.positive for lit in self.goal) and (
            self.goal_condition is None or self.goal_condition.holds(state)
        )

    def unmet_goals(self, state: State) -> tuple[Literal, ...]:
        """Return the goal literals that are false in ``state``, in goal order.

        A false ``goal_condition`` is not a literal: ``is_goal`` tells it, and
        ``nsplan.model.validate`` reports it.
        """
        if self.domain.axioms:
            state = self.derive(state)
        return tuple(lit for lit in self.goal if (lit.atom in state) is not lit.positive)

    # -- derived predicates ------------------------------------------------------------
    @property
    def axioms(self) -> AxiomEvaluator | None:
        """Return the ground derived-predicate rules, or None if the domain has none.

        Shared by the sub-problems that keep this task's objects and static facts (the
        ground bodies have their static atoms decided).
        """
        if not self.domain.axioms:
            return None
        memo = self._grounding
        shared = memo.get("axioms")
        facts = self.static_facts
        if shared is None or (shared[0] is not facts and shared[0] != facts):
            evaluator = AxiomEvaluator(
                self.domain.axioms,
                self.domain.axiom_order,
                self.objects_of_type,
                self.static_predicates,
                self.static_facts,
            )
            shared = (self.static_facts, evaluator)
            memo["axioms"] = shared
        return shared[1]

    def derive(self, state: State) -> State:
        """Return ``state``'s basic atoms and every derived atom they imply (to a fixpoint).

        Preconditions, ``when`` conditions and goals that mention derived predicates are
        evaluated on this state; without derived predicates it is ``state`` itself.
        """
        axioms = self.axioms
        return state if axioms is None else axioms.derive(state)

    def basic(self, state: State) -> State:
        """Return ``state`` without derived atoms (what actions change and plans carry)."""
        axioms = self.axioms
        return state if axioms is None else axioms.basic(state)

    # -- memo shared through the domain -----------------------------------------------
    @property
    def grounding_memo(self) -> dict[str, Any]:
        """Return the grounding memo shared by every task of this domain with these objects.

        Sub-problems (``with_problem``) share it with their task, so a layer above may keep
        there what it derives from ``ground_all()`` (the search's bit numbering), keyed so
        that a sub-problem with another grounding never reads it.
        """
        return self._grounding

    @property
    def _grounding(self) -> dict[str, Any]:
        """Return the grounding memo shared by every task of this domain with these objects."""
        hit: dict[str, Any] | None = self._memo.get("grounding")
        if hit is None:
            key = (
                tuple(sorted(self.objects.items())),
                tuple(sorted(self.numeric.items())) if self.metric else None,
            )
            hit = self.domain.grounding_memo(key)
            self._memo["grounding"] = hit
        return hit

    # -- grounding ---------------------------------------------------------------------
    def ground(self, name: str, args: Sequence[str]) -> GroundAction:
        """Ground one action by name and arguments, checking arity, objects and types.

        This grounds only the requested action, so checking a plan step never needs the full
        grounding of the task. Results are memoised per task.
        """
        key = (name.lower(), tuple(a.lower() for a in args))
        memo: dict[tuple[str, tuple[str, ...]], GroundAction] = self._grounding.setdefault(
            "ground", {}
        )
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
        action = schema.instantiate(
            binding, self.objects_of_type, self.numeric if self.metric else None
        )
        memo[key] = action
        return action

    def ground_all(self) -> tuple[GroundAction, ...]:
        """Return every ground action reachable in the delete relaxation, sorted.

        Computed once per task (see ``nsplan.model.grounding``); the statically pruned
        candidates are shared with sub-problems that keep the same static facts.
        """
        cached = self._memo.get("all")
        if cached is None:
            memo = self._grounding
            shared = memo.get("static")
            if shared is None or shared[0] != self.static_facts:
                candidates = ground_static(
                    self.schemas,
                    self.objects_of_type,
                    self.static_predicates,
                    self.static_facts,
                    self.numeric if self.metric else None,
                )
                shared = (self.static_facts, candidates)
                memo["static"] = shared
            axioms = self.axioms
            rules = axioms.relaxed_rules() if axioms is not None else ()
            cached = relaxed_reachable(self.init, shared[1], rules)
            self._memo["all"] = cached
        return cached

    def successor_generator(self) -> SuccessorGenerator:
        """Return the (cached) successor generator over ``ground_all()``."""
        gen = self._memo.get("succ")
        if gen is None:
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
        """Return the task with the same domain and objects but a new init and/or goal.

        A new ``goal`` replaces the whole goal, ``goal_condition`` included. The grounding
        memo is shared through the domain (same objects, same memo), not copied here. Derived
        atoms in ``init`` (a state from ``derive``) are dropped: an init holds basic atoms,
        and its problem text must read back.
        """
        new_init = self.init
        if init is not None:
            derived = self.domain.derived_predicates
            new_init = (
                frozenset(a for a in init if a[0] not in derived) if derived else frozenset(init)
            )
        return replace(
            self,
            name=name if name is not None else self.name,
            init=new_init,
            goal=tuple(goal) if goal is not None else self.goal,
            goal_condition=self.goal_condition if goal is None else None,
            _memo={"grounding": self._grounding},
        )

    def problem_pddl(self) -> str:
        """Write this task's problem (objects, init, goal) as PDDL text."""
        return problem_text(
            self.domain,
            self.name,
            self.objects,
            self.init,
            self.goal,
            self.goal_condition,
            self.numeric,
            self.metric,
        )
