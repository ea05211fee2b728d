"""Lift an action's effect into adds, deletes, nested effects and a cost.

Split from ``nsplan.pddl.lift_domain`` because effects are a grammar of their own (``and``,
``when``, ``forall``, ``not``, ``increase (total-cost)``) with their own checks: an effect
may not change a derived predicate, and only integer ``total-cost`` increases are numeric
effects nsplan supports. The checks run in the order of the text, so the first error
reported is the first in the file.
"""

from __future__ import annotations

from collections.abc import Container, Mapping
from dataclasses import dataclass, field

from nsplan.model.formula import AtomTemplate, Formula, Parameter
from nsplan.model.schema import EffectTemplate
from nsplan.pddl.common import Checker, FormulaReader, node_text, split_conjunction
from nsplan.pddl.sexpr import Node, SList

__all__ = ["EffectReader", "Effects"]


@dataclass(frozen=True)
class EffectReader:
    """Read effects of one domain's actions; ``derived`` are the derived predicates."""

    check: Checker
    reader: FormulaReader
    functions: Mapping[str, tuple[tuple[str, ...], ...]]
    derived: Container[str]

    def read(self, node: Node, scope: frozenset[str], aname: str) -> Effects:
        """Lift action ``aname``'s effect; ``scope`` holds its parameters."""
        out = Effects()
        self._effect(node, out, scope, (), _Cond(), aname)
        return out

    def _effect(
        self,
        node: Node,
        out: Effects,
        scope: frozenset[str],
        params: tuple[Parameter, ...],
        cond: _Cond,
        aname: str,
    ) -> None:
        where = f"effect of {aname!r}"
        if not isinstance(node, list):
            raise self.check.semantic(f"{where}: expected an effect, got {node!r}")
        if not node:
            return
        head = node[0]
        nested = bool(params) or not cond.empty
        if head == "and":
            for part in node[1:]:
                self._effect(part, out, scope, params, cond, aname)
        elif head == "when":
            self.check.require(":conditional-effects", f"{where}: (when ...)")
            if len(node) != 3:
                raise self.check.semantic(f"{where}: (when condition effect) expected")
            f = self.reader.formula(node[1], scope, f"condition in {where}")
            pos, neg, equal, distinct, rest = split_conjunction(f)
            extra = [Formula("eq", terms=p) for p in equal]
            extra += [Formula("not", parts=(Formula("eq", terms=p),)) for p in distinct]
            inner = _Cond(cond.pos + pos, cond.neg + neg, cond.rest + extra + rest)
            self._effect(node[2], out, scope, params, inner, aname)
        elif head == "forall":
            if len(node) != 3 or not isinstance(node[1], list):
                raise self.check.semantic(f"{where}: (forall (variables) effect) expected")
            new = self.reader.parameters(node[1], where)
            inner_scope = scope | {p.name for p in new}
            self._effect(node[2], out, inner_scope, params + new, cond, aname)
        elif head in ("increase", "decrease", "assign", "scale-up", "scale-down"):
            self._numeric(node, out, scope, nested, where)
        elif head == "not":
            if len(node) != 2 or not isinstance(node[1], list):
                raise self.check.semantic(f"{where}: (not (predicate ...)) expected")
            tpl = self._changed(self.reader.template(node[1], scope, where), where)
            self._literal(tpl, False, out, params, cond, nested)
        elif isinstance(head, str):
            tpl = self._changed(self.reader.template(node, scope, where), where)
            self._literal(tpl, True, out, params, cond, nested)
        else:
            raise self.check.semantic(f"{where}: expected an effect, got {node_text(node)}")

    def _changed(self, tpl: AtomTemplate, where: str) -> AtomTemplate:
        """Return ``tpl``, an atom an effect changes, unless its predicate is derived."""
        if tpl.predicate in self.derived:
            raise self.check.semantic(
                f"{where}: derived predicate {tpl.predicate!r} cannot be changed by an action "
                "(its atoms follow from the :derived rules)"
            )
        return tpl

    def _literal(
        self,
        tpl: AtomTemplate,
        positive: bool,
        out: Effects,
        params: tuple[Parameter, ...],
        cond: _Cond,
        nested: bool,
    ) -> None:
        if not nested:
            (out.add if positive else out.delete).append(tpl)
            return
        rest = cond.rest
        out.nested.append(
            EffectTemplate(
                params,
                tuple(cond.pos),
                tuple(cond.neg),
                (tpl,) if positive else (),
                () if positive else (tpl,),
                (rest[0] if len(rest) == 1 else Formula("and", parts=tuple(rest)))
                if rest
                else None,
            )
        )

    def _numeric(
        self, node: SList, out: Effects, scope: frozenset[str], nested: bool, where: str
    ) -> None:
        head = node[0]
        target = node[1] if len(node) == 3 else None
        if head != "increase" or target != ["total-cost"]:
            raise self.check.unsupported(
                f"{where}: numeric effects other than (increase (total-cost) ...) "
                f"are not supported: {node_text(node)}"
            )
        if nested:
            raise self.check.unsupported(f"{where}: conditional action costs are not supported")
        self.check.require(":action-costs", f"{where}: (increase (total-cost) ...)")
        amount = node[2]
        if isinstance(amount, str):
            value = _number(amount)
            if value is None or value != int(value):
                raise self.check.unsupported(
                    f"{where}: only integer action costs are supported, not {amount!r}"
                )
            if value < 0:
                raise self.check.unsupported(f"{where}: negative action cost {amount!r}")
            out.cost += int(value)
            return
        fname = amount[0] if amount else None
        if not isinstance(fname, str) or fname not in self.functions:
            raise self.check.semantic(f"{where}: undeclared function in {node_text(amount)}")
        terms = self.reader.terms(amount, scope, where)
        if len(terms) != len(self.functions[fname]):
            raise self.check.semantic(
                f"{where}: function {fname!r} takes {len(self.functions[fname])} argument(s), "
                f"got {len(terms)}"
            )
        out.cost_terms.append(AtomTemplate(fname, terms))


def _number(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


@dataclass
class _Cond:
    pos: list[AtomTemplate] = field(default_factory=list)
    neg: list[AtomTemplate] = field(default_factory=list)
    rest: list[Formula] = field(default_factory=list)

    @property
    def empty(self) -> bool:
        return not (self.pos or self.neg or self.rest)


@dataclass
class Effects:
    """Collect an action's effects as read, for its ``ActionSchema``.

    Plain adds and deletes apply always; ``nested`` are conditional or quantified effects;
    the cost is a constant plus function terms (their values come with the problem).
    """

    add: list[AtomTemplate] = field(default_factory=list)
    delete: list[AtomTemplate] = field(default_factory=list)
    nested: list[EffectTemplate] = field(default_factory=list)
    cost: int = 0
    cost_terms: list[AtomTemplate] = field(default_factory=list)
