"""Lifted action schemas and their instantiation into ground actions.

A schema is nsplan's own compact form of a PDDL action (built by ``nsplan.pddl.lift``):
atom templates whose terms are variables (``?x``) or object names, kept as tuples so that
grounding one action is a tuple substitution, not a walk over a formula tree.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from nsplan.model.actions import ConditionalEffect, GroundAction
from nsplan.model.atoms import Atom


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
    """An action (or forall) parameter: a variable name and its allowed types (``either``)."""

    name: str
    types: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class EffectTemplate:
    """A conditional and/or universally quantified effect: ``forall params (when cond eff)``."""

    params: tuple[Parameter, ...]
    cond_pos: tuple[AtomTemplate, ...]
    cond_neg: tuple[AtomTemplate, ...]
    add: tuple[AtomTemplate, ...]
    delete: tuple[AtomTemplate, ...]


@dataclass(frozen=True, slots=True)
class ActionSchema:
    """A lifted action: parameters, conjunctive precondition, and effects.

    ``equal``/``distinct`` hold the ``(= t1 t2)`` and ``(not (= t1 t2))`` constraints.
    ``effects`` holds the effects that are conditional or quantified; plain ones are in
    ``add``/``delete``.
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
        self, binding: Mapping[str, str], objects_of_type: Mapping[str, tuple[str, ...]]
    ) -> GroundAction:
        """Ground this schema under a complete binding of its parameters.

        The caller has checked types and (in)equalities. ``objects_of_type`` is needed only
        to expand ``forall`` effects.
        """
        args = tuple(binding[p.name] for p in self.params)
        add = {t.ground(binding) for t in self.add}
        delete = {t.ground(binding) for t in self.delete}
        conditional: list[ConditionalEffect] = []
        for eff in self.effects:
            for sub in _forall_bindings(eff.params, binding, objects_of_type):
                c_pos = frozenset(t.ground(sub) for t in eff.cond_pos)
                c_neg = frozenset(t.ground(sub) for t in eff.cond_neg)
                e_add = frozenset(t.ground(sub) for t in eff.add)
                e_del = frozenset(t.ground(sub) for t in eff.delete)
                if not c_pos and not c_neg:
                    add |= e_add
                    delete |= e_del
                else:
                    conditional.append(ConditionalEffect(c_pos, c_neg, e_add, e_del))
        return GroundAction(
            name=self.name,
            args=args,
            pre_pos=frozenset(t.ground(binding) for t in self.pre_pos),
            pre_neg=frozenset(t.ground(binding) for t in self.pre_neg),
            add=frozenset(add),
            delete=frozenset(delete),
            cost=self.cost,
            conditional=tuple(conditional),
        )


def _term(term: str, binding: Mapping[str, str]) -> str:
    return binding[term] if term[0] == "?" else term


def _forall_bindings(
    params: tuple[Parameter, ...],
    binding: Mapping[str, str],
    objects_of_type: Mapping[str, tuple[str, ...]],
) -> list[dict[str, str]]:
    """Expand the bindings of a ``forall`` effect's variables, extending ``binding``."""
    result = [dict(binding)]
    for param in params:
        domain = sorted({o for t in param.types for o in objects_of_type.get(t, ())})
        result = [{**b, param.name: obj} for b in result for obj in domain]
    return result
