"""Lifted action schemas and their instantiation into ground actions.

A schema is nsplan's own compact form of a PDDL action (built by ``nsplan.pddl.lift``):
atom templates whose terms are variables (``?x``) or object names, kept as tuples so that
grounding one action is a tuple substitution, not a walk over a formula tree.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from nsplan.errors import GroundingError
from nsplan.model.actions import ConditionalEffect, GroundAction
from nsplan.model.atoms import Atom
from nsplan.model.formula import (
    TRUE,
    AtomTemplate,
    Condition,
    Formula,
    Parameter,
    conjoin,
    quantified_bindings,
)

__all__ = ["ActionSchema", "AtomTemplate", "EffectTemplate", "Parameter"]


@dataclass(frozen=True, slots=True)
class EffectTemplate:
    """A conditional and/or universally quantified effect: ``forall params (when cond eff)``."""

    params: tuple[Parameter, ...]
    cond_pos: tuple[AtomTemplate, ...]
    cond_neg: tuple[AtomTemplate, ...]
    add: tuple[AtomTemplate, ...]
    delete: tuple[AtomTemplate, ...]
    cond: Formula | None = None  # the non-conjunctive rest of the condition, if any


@dataclass(frozen=True, slots=True)
class ActionSchema:
    """A lifted action: parameters, conjunctive precondition, and effects.

    ``equal``/``distinct`` hold the ``(= t1 t2)`` and ``(not (= t1 t2))`` constraints.
    ``effects`` holds the effects that are conditional or quantified; plain ones are in
    ``add``/``delete``. ``condition`` is the non-conjunctive rest of the precondition.

    ``cost`` is the constant part of the action's ``(increase (total-cost) ...)`` effects and
    ``cost_terms`` the numeric functions it adds (static, valued in the problem's init); an
    action without an increase costs 0 when the problem minimises total-cost, as VAL and Fast
    Downward count it. Without that metric every action costs 1 (VAL's plan length).
    """

    name: str
    params: tuple[Parameter, ...]
    pre_pos: tuple[AtomTemplate, ...]
    pre_neg: tuple[AtomTemplate, ...]
    equal: tuple[tuple[str, str], ...]
    distinct: tuple[tuple[str, str], ...]
    add: tuple[AtomTemplate, ...]
    delete: tuple[AtomTemplate, ...]
    effects: tuple[EffectTemplate, ...] = ()
    cost: int = 1
    condition: Formula | None = None
    cost_terms: tuple[AtomTemplate, ...] = ()

    @property
    def arity(self) -> int:
        """Return the number of parameters."""
        return len(self.params)

    def equalities_hold(self, binding: Mapping[str, str]) -> bool:
        """Tell whether the (in)equality constraints hold under ``binding``."""
        for left, right in self.equal:
            if _term(left, binding) != _term(right, binding):
                return False
        for left, right in self.distinct:
            if _term(left, binding) == _term(right, binding):
                return False
        return True

    def instantiate(
        self,
        binding: Mapping[str, str],
        objects_of_type: Mapping[str, tuple[str, ...]],
        numeric: Mapping[Atom, int] | None = None,
    ) -> GroundAction:
        """Ground this schema under a complete binding of its parameters.

        The caller has checked types and (in)equalities. ``objects_of_type`` is needed only
        to expand quantifiers. ``numeric`` holds the problem's function values when costs
        count (metric ``minimize (total-cost)``); ``None`` means unit costs. A cost function
        without a value raises ``GroundingError`` (VAL cannot apply such an action either).
        """
        args = tuple(binding[p.name] for p in self.params)
        cost = 1
        if numeric is not None:
            cost = self.cost
            for term in self.cost_terms:
                key = term.ground(binding)
                value = numeric.get(key)
                if value is None:
                    raise GroundingError(
                        f"({self.name} {' '.join(args)}): its cost "
                        f"({key[0]} {' '.join(key[1])}) has no value in the problem"
                    )
                cost += value
        condition: Condition | None = None
        if self.condition is not None:
            condition = self.condition.ground(binding, objects_of_type)
            if condition == TRUE:
                condition = None
        add = {t.ground(binding) for t in self.add}
        delete = {t.ground(binding) for t in self.delete}
        conditional: list[ConditionalEffect] = []
        for eff in self.effects:
            for sub in quantified_bindings(eff.params, binding, objects_of_type):
                general: Condition | None = None
                if eff.cond is not None:
                    general = conjoin([eff.cond.ground(sub, objects_of_type)])
                    if general == TRUE:
                        general = None
                    elif general.op == "or" and not general.parts:
                        continue  # the condition is false whatever the state
                c_pos = frozenset(t.ground(sub) for t in eff.cond_pos)
                c_neg = frozenset(t.ground(sub) for t in eff.cond_neg)
                e_add = frozenset(t.ground(sub) for t in eff.add)
                e_del = frozenset(t.ground(sub) for t in eff.delete)
                if not c_pos and not c_neg and general is None:
                    add |= e_add
                    delete |= e_del
                else:
                    conditional.append(ConditionalEffect(c_pos, c_neg, e_add, e_del, general))
        return GroundAction(
            name=self.name,
            args=args,
            pre_pos=frozenset(t.ground(binding) for t in self.pre_pos),
            pre_neg=frozenset(t.ground(binding) for t in self.pre_neg),
            add=frozenset(add),
            delete=frozenset(delete),
            cost=cost,
            conditional=tuple(conditional),
            condition=condition,
        )


def _term(term: str, binding: Mapping[str, str]) -> str:
    return binding[term] if term[0] == "?" else term
