"""Turn the ``pddl`` library's domain and problem into an nsplan ``Task``, checking them.

The library parses but checks little: an undeclared predicate, a wrong arity, an unknown
object or a negative precondition without its requirement would pass silently and make a
planner fail later with a worse message. Every such problem is reported here, naming the
action or fact where it occurs.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from pddl.action import Action
from pddl.core import Domain, Problem
from pddl.logic.base import And, ExistsCondition, ForallCondition, Imply, Not, OneOf, Or
from pddl.logic.effects import Forall, When
from pddl.logic.functions import EqualTo as NumericEqualTo
from pddl.logic.functions import Increase, NumericFunction, NumericValue
from pddl.logic.predicates import EqualTo, Predicate
from pddl.logic.terms import Term, Variable

from nsplan.errors import PDDLSemanticError, UnsupportedPDDLError
from nsplan.model.atoms import Atom, Literal
from nsplan.model.schema import ActionSchema, AtomTemplate, EffectTemplate, Parameter
from nsplan.model.task import Task, type_ancestors

_NEGATIVE_OK = {":negative-preconditions", ":adl"}
_EQUALITY_OK = {":equality", ":adl"}


def lift_task(
    domain: Domain,
    problem: Problem,
    domain_text: str,
    domain_source: str | Path | None = None,
    problem_source: str | Path | None = None,
) -> Task:
    """Build a checked ``Task`` from a parsed domain and problem."""
    ctx = _DomainContext.of(domain, domain_source)
    schemas = {a.name: a for a in (ctx.lift_action(act) for act in domain.actions)}
    if domain.derived_predicates:
        raise UnsupportedPDDLError("derived predicates (:derived) are not supported", domain_source)
    pname = str(problem.name).lower()
    if str(problem.domain_name).lower() != ctx.name:
        raise PDDLSemanticError(
            f"problem {pname!r} is for domain {str(problem.domain_name).lower()!r}, "
            f"but the domain is {ctx.name!r}",
            problem_source,
        )
    objects = dict(ctx.constants)
    for obj in sorted(problem.objects, key=lambda c: str(c.name)):
        name = str(obj.name).lower()
        typ = _single_type(obj, problem_source, f"object {name!r}")
        if typ not in ctx.types and typ != "object":
            raise PDDLSemanticError(f"object {name!r} has undeclared type {typ!r}", problem_source)
        if name in ctx.constants and ctx.constants[name] != typ:
            raise PDDLSemanticError(
                f"object {name!r} is also a domain constant of another type", problem_source
            )
        objects[name] = typ
    checker = _FactChecker(ctx, objects, problem_source)
    init = frozenset(checker.init_fact(f) for f in problem.init)
    init = frozenset(a for a in init if a is not None)
    goal = tuple(checker.goal_literals(problem.goal))
    if any(not lit.positive for lit in goal) and not (ctx.requirements & _NEGATIVE_OK):
        raise PDDLSemanticError(
            "negative goal needs requirement :negative-preconditions", problem_source
        )
    return Task(
        name=pname,
        domain_name=ctx.name,
        requirements=ctx.requirements,
        types=ctx.types,
        predicates=ctx.predicates,
        schemas=schemas,
        objects=objects,
        constants=frozenset(ctx.constants),
        init=init,  # type: ignore[arg-type]
        goal=goal,
        domain_pddl=domain_text,
    )


def _name(term: Term) -> str:
    name = str(term.name).lower()
    return f"?{name}" if isinstance(term, Variable) else name


def _type_tags(term: Term) -> tuple[str, ...]:
    """Return a term's declared types (``either``), sorted; ``("object",)`` if untyped."""
    return tuple(sorted(str(t).lower() for t in term.type_tags)) or ("object",)


def _check_declared(
    tags: tuple[str, ...], types: Mapping[str, str | None], where: str, source: str | Path | None
) -> None:
    for tag in tags:
        if tag != "object" and tag not in types:
            raise PDDLSemanticError(f"{where} undeclared type {tag!r}", source)


def _single_type(term: Term, source: str | Path | None, what: str) -> str:
    tags = sorted(str(t).lower() for t in term.type_tags)
    if len(tags) > 1:
        raise UnsupportedPDDLError(
            f"{what} has several types (either), only one is allowed", source
        )
    return tags[0] if tags else "object"


@dataclass
class _DomainContext:
    name: str
    source: str | Path | None
    requirements: frozenset[str]
    types: dict[str, str | None]
    predicates: dict[str, tuple[tuple[str, ...], ...]]
    constants: dict[str, str]
    has_costs: bool = False

    @classmethod
    def of(cls, domain: Domain, source: str | Path | None) -> _DomainContext:
        reqs = frozenset(
            r if r.startswith(":") else f":{r}"
            for r in (str(x).strip().lower() for x in domain.requirements)
        )
        types: dict[str, str | None] = {
            str(t).lower(): (str(p).lower() if p is not None else None)
            for t, p in domain.types.items()
        }
        types.pop("object", None)
        preds: dict[str, tuple[tuple[str, ...], ...]] = {}
        for p in domain.predicates:
            pname = str(p.name).lower()
            arg_types = []
            for term in p.terms:
                tags = _type_tags(term)
                _check_declared(tags, types, f"predicate {pname!r} uses", source)
                arg_types.append(tags)
            preds[pname] = tuple(arg_types)
        consts: dict[str, str] = {}
        for c in domain.constants:
            cname = str(c.name).lower()
            consts[cname] = _single_type(c, source, f"constant {cname!r}")
        ctx = cls(str(domain.name).lower(), source, reqs, types, preds, consts)
        ctx.has_costs = bool(domain.functions)
        return ctx

    # -- actions -----------------------------------------------------------------------
    def lift_action(self, action: Action) -> ActionSchema:
        aname = str(action.name).lower()
        params: list[Parameter] = []
        for var in action.parameters:
            tags = _type_tags(var)
            where = f"action {aname!r}: parameter ?{var.name} has"
            _check_declared(tags, self.types, where, self.source)
            params.append(Parameter(_name(var), tags))
        scope = {p.name for p in params}
        if len(scope) != len(params):
            raise PDDLSemanticError(f"action {aname!r}: duplicate parameter names", self.source)
        pre = _Conjunction()
        if action.precondition is not None:
            self._condition(action.precondition, pre, scope, f"precondition of {aname!r}")
        eff = _Effects()
        if action.effect is not None:
            self._effect(action.effect, eff, scope, (), _Conjunction(), aname)
        return ActionSchema(
            name=aname,
            params=tuple(params),
            pre_pos=tuple(pre.pos),
            pre_neg=tuple(pre.neg),
            equal=tuple(pre.equal),
            distinct=tuple(pre.distinct),
            add=tuple(eff.add),
            delete=tuple(eff.delete),
            effects=tuple(eff.nested),
            cost=eff.cost,
        )

    def _template(self, pred: Predicate, scope: set[str], where: str) -> AtomTemplate:
        pname = str(pred.name).lower()
        if pname not in self.predicates:
            raise PDDLSemanticError(f"{where}: undeclared predicate {pname!r}", self.source)
        terms = tuple(_name(t) for t in pred.terms)
        if len(terms) != len(self.predicates[pname]):
            raise PDDLSemanticError(
                f"{where}: predicate {pname!r} takes {len(self.predicates[pname])} "
                f"argument(s), got {len(terms)}",
                self.source,
            )
        for t in terms:
            if t.startswith("?") and t not in scope:
                raise PDDLSemanticError(f"{where}: undeclared variable {t}", self.source)
            if not t.startswith("?") and t not in self.constants:
                raise PDDLSemanticError(f"{where}: undeclared constant {t!r}", self.source)
        return AtomTemplate(pname, terms)

    def _condition(self, f: object, out: _Conjunction, scope: set[str], where: str) -> None:
        if isinstance(f, And):
            for op in f.operands:
                self._condition(op, out, scope, where)
        elif isinstance(f, Predicate):
            out.pos.append(self._template(f, scope, where))
        elif isinstance(f, EqualTo):
            out.equal.append(self._eq_terms(f, scope, where))
        elif isinstance(f, Not) and isinstance(f.argument, Predicate):
            if not self.requirements & _NEGATIVE_OK:
                raise PDDLSemanticError(
                    f"{where}: negative precondition {f} needs requirement :negative-preconditions",
                    self.source,
                )
            out.neg.append(self._template(f.argument, scope, where))
        elif isinstance(f, Not) and isinstance(f.argument, EqualTo):
            out.distinct.append(self._eq_terms(f.argument, scope, where))
        elif isinstance(f, Or | Imply | OneOf):
            raise UnsupportedPDDLError(
                f"{where}: disjunctive conditions (or/imply) are not supported", self.source
            )
        elif isinstance(f, ExistsCondition | ForallCondition):
            raise UnsupportedPDDLError(
                f"{where}: quantified conditions (exists/forall) are not supported", self.source
            )
        elif isinstance(f, Not):
            raise UnsupportedPDDLError(
                f"{where}: negation of a compound condition is not supported", self.source
            )
        else:
            raise UnsupportedPDDLError(
                f"{where}: condition {f} ({type(f).__name__}) is not supported", self.source
            )

    def _eq_terms(self, f: EqualTo, scope: set[str], where: str) -> tuple[str, str]:
        if not self.requirements & _EQUALITY_OK:
            raise PDDLSemanticError(f"{where}: (= ...) needs requirement :equality", self.source)
        pair = (_name(f.left), _name(f.right))
        for t in pair:
            if t.startswith("?") and t not in scope:
                raise PDDLSemanticError(f"{where}: undeclared variable {t}", self.source)
        return pair

    def _effect(
        self,
        f: object,
        out: _Effects,
        scope: set[str],
        params: tuple[Parameter, ...],
        cond: _Conjunction,
        aname: str,
    ) -> None:
        where = f"effect of {aname!r}"
        nested = bool(params) or bool(cond.pos or cond.neg)
        if isinstance(f, And):
            for op in f.operands:
                self._effect(op, out, scope, params, cond, aname)
        elif isinstance(f, Predicate | Not):
            negative = isinstance(f, Not)
            inner = f.argument if isinstance(f, Not) else f
            if not isinstance(inner, Predicate):
                raise UnsupportedPDDLError(f"{where}: effect {f} is not supported", self.source)
            tpl = self._template(inner, scope, where)
            if not nested:
                (out.delete if negative else out.add).append(tpl)
            else:
                out.nested.append(
                    EffectTemplate(
                        params,
                        tuple(cond.pos),
                        tuple(cond.neg),
                        () if negative else (tpl,),
                        (tpl,) if negative else (),
                    )
                )
        elif isinstance(f, When):
            inner_cond = _Conjunction(list(cond.pos), list(cond.neg))
            self._condition(f.condition, inner_cond, scope, f"condition in {where}")
            if inner_cond.equal or inner_cond.distinct:
                raise UnsupportedPDDLError(
                    f"{where}: (in)equality inside (when ...) is not supported", self.source
                )
            self._effect(f.effect, out, scope, params, inner_cond, aname)
        elif isinstance(f, Forall):
            new = []
            for var in f.variables:
                new.append(Parameter(_name(var), _type_tags(var)))
            self._effect(
                f.effect, out, scope | {p.name for p in new}, params + tuple(new), cond, aname
            )
        elif isinstance(f, Increase):
            if nested:
                raise UnsupportedPDDLError(
                    f"{where}: conditional action costs are not supported", self.source
                )
            out.cost = self._cost(f, where)
        else:
            raise UnsupportedPDDLError(
                f"{where}: effect {f} ({type(f).__name__}) is not supported", self.source
            )

    def _cost(self, f: Increase, where: str) -> int:
        target, amount = f.operands
        if not (isinstance(target, NumericFunction) and str(target.name).lower() == "total-cost"):
            raise UnsupportedPDDLError(
                f"{where}: numeric effects other than (increase (total-cost) N) are not supported",
                self.source,
            )
        if not isinstance(amount, NumericValue) or float(amount.value) != int(amount.value):
            raise UnsupportedPDDLError(
                f"{where}: only constant integer action costs are supported", self.source
            )
        return int(amount.value)


@dataclass
class _Conjunction:
    pos: list[AtomTemplate] = field(default_factory=list)
    neg: list[AtomTemplate] = field(default_factory=list)
    equal: list[tuple[str, str]] = field(default_factory=list)
    distinct: list[tuple[str, str]] = field(default_factory=list)


@dataclass
class _Effects:
    add: list[AtomTemplate] = field(default_factory=list)
    delete: list[AtomTemplate] = field(default_factory=list)
    nested: list[EffectTemplate] = field(default_factory=list)
    cost: int = 1


class _FactChecker:
    """Check ground facts of a problem against the domain's predicates and the objects."""

    def __init__(
        self, ctx: _DomainContext, objects: Mapping[str, str], source: str | Path | None
    ) -> None:
        self.ctx = ctx
        self.objects = objects
        self.source = source
        self._ancestors: dict[str, frozenset[str]] = {}

    def _supertypes(self, typ: str) -> frozenset[str]:
        if typ not in self._ancestors:
            self._ancestors[typ] = type_ancestors(self.ctx.types, typ)
        return self._ancestors[typ]

    def atom(self, pred: Predicate, where: str) -> Atom:
        pname = str(pred.name).lower()
        sig = self.ctx.predicates.get(pname)
        if sig is None:
            raise PDDLSemanticError(f"{where}: undeclared predicate {pname!r}", self.source)
        args = tuple(str(t.name).lower() for t in pred.terms)
        if any(isinstance(t, Variable) for t in pred.terms):
            raise PDDLSemanticError(f"{where}: variable in ground fact {pred}", self.source)
        if len(args) != len(sig):
            raise PDDLSemanticError(
                f"{where}: predicate {pname!r} takes {len(sig)} argument(s), got {len(args)} "
                f"in ({pname} {' '.join(args)})",
                self.source,
            )
        for arg, allowed in zip(args, sig, strict=True):
            typ = self.objects.get(arg)
            if typ is None:
                raise PDDLSemanticError(
                    f"{where}: undeclared object {arg!r} in ({pname} {' '.join(args)})",
                    self.source,
                )
            if not self._supertypes(typ) & set(allowed):
                raise PDDLSemanticError(
                    f"{where}: object {arg!r} of type {typ!r} does not fit predicate "
                    f"{pname!r} (expects {' or '.join(allowed)})",
                    self.source,
                )
        return (pname, args)

    def init_fact(self, f: object) -> Atom | None:
        if isinstance(f, Predicate):
            return self.atom(f, "init")
        if isinstance(f, NumericEqualTo):
            target = f.operands[0]
            if isinstance(target, NumericFunction) and str(target.name).lower() == "total-cost":
                return None  # the cost counter's start value: costs are summed by the validator
        raise UnsupportedPDDLError(f"init: fact {f} is not supported", self.source)

    def goal_literals(self, f: object) -> Iterable[Literal]:
        if isinstance(f, And):
            for op in f.operands:
                yield from self.goal_literals(op)
        elif isinstance(f, Predicate):
            yield Literal(self.atom(f, "goal"), True)
        elif isinstance(f, Not) and isinstance(f.argument, Predicate):
            yield Literal(self.atom(f.argument, "goal"), False)
        elif isinstance(f, Or | Imply | OneOf | ExistsCondition | ForallCondition | Not):
            raise UnsupportedPDDLError(
                f"goal: only conjunctions of literals are supported, not {f}", self.source
            )
        else:
            raise UnsupportedPDDLError(f"goal: {f} is not supported", self.source)
