"""Lift a domain's s-expression into a checked ``Domain``, in file order.

Every declaration is checked as it is read: a duplicate (action, predicate, type, constant,
function) is an error naming both; an undeclared predicate, variable, constant or type, or a
wrong arity, is an error naming the action. Sections are read in file order and actions after
the declarations, so the first error reported is the first in the file (with the
declarations first). Nothing here iterates over a set, so no message depends on the hash seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from nsplan.model.axioms import DerivedRule, stratify
from nsplan.model.domain import Domain
from nsplan.model.formula import Formula, Parameter
from nsplan.model.schema import ActionSchema
from nsplan.pddl.common import (
    KNOWN_REQUIREMENTS,
    Checker,
    FormulaReader,
    node_text,
    split_conjunction,
)
from nsplan.pddl.lift_effects import EffectReader, Effects
from nsplan.pddl.sexpr import Node, SList, Source

_SECTIONS = (
    "':action'",
    "':constants'",
    "':derived'",
    "':functions'",
    "':predicates'",
    "':requirements'",
    "':types'",
)
_ACTION_KEYS = ("':effect'", "':parameters'", "':precondition'")
_UNSUPPORTED_SECTIONS = {
    ":durative-action": "durative actions (:durative-action)",
    ":constraints": "constraints (:constraints)",
    ":process": "processes (:process)",
    ":event": "events (:event)",
}


def lift_domain(root: SList, src: Source, strict: bool = False) -> Domain:
    """Build a checked ``Domain`` from the parsed text of a domain file."""
    check = Checker(src, frozenset(), strict)
    if len(root) < 2 or root[0] != "define":
        raise check.syntax(root, 0, repr(root[0]) if root else "')'", ("'define'",))
    head = check.expect_list(root[1], root, 1, "(domain NAME)")
    if len(head) != 2 or head[0] != "domain":
        raise check.syntax(head, 0, repr(head[0]) if head else "')'", ("'domain'",))
    name = check.expect_name(head, 1, "a domain name")
    sections: list[tuple[int, SList]] = []
    for i in range(2, len(root)):
        sec = check.expect_list(root[i], root, i, "a domain section")
        key = sec[0] if sec else ")"
        if key not in _UNSUPPORTED_SECTIONS and key not in (
            ":requirements",
            ":types",
            ":constants",
            ":predicates",
            ":functions",
            ":action",
            ":derived",
        ):
            raise check.syntax(sec, 0, repr(key), _SECTIONS)
        sections.append((i, sec))
    builder = _Builder(check)
    for _, sec in sections:
        if sec[0] == ":requirements":
            builder.requirements(sec)
    check.requirements = frozenset(builder.reqs)
    for _, sec in sections:
        if sec[0] == ":types":
            builder.types(sec)
    for _, sec in sections:
        key = sec[0]
        if key == ":constants":
            builder.constants(sec)
        elif key == ":predicates":
            builder.predicates(sec)
        elif key == ":functions":
            builder.functions(sec)
    for _, sec in sections:  # which predicates are derived: no action may change them
        if sec[0] == ":derived":
            builder.derived_head(sec)
    for _, sec in sections:  # actions, rules and refused sections in file order
        if sec[0] == ":action":
            builder.action(sec)
        elif sec[0] == ":derived":
            builder.derived(sec)
        elif sec[0] in _UNSUPPORTED_SECTIONS:
            raise check.unsupported(f"{_UNSUPPORTED_SECTIONS[str(sec[0])]} is not supported")
    order = stratify(builder.rules)
    if isinstance(order, str):
        raise check.semantic(order)
    parents = {t: tuple(p) for t, p in builder.parents.items()}
    return Domain(
        name=name,
        requirements=frozenset(builder.reqs),
        types={t: (p[0] if p else None) for t, p in parents.items()},
        predicates=builder.preds,
        constants=builder.consts,
        schemas=builder.schemas,
        functions=builder.funcs,
        domain_pddl=src.original if src.original is not None else src.text,
        type_parents={t: p for t, p in parents.items() if p},
        warnings=tuple(check.warnings),
        axioms=tuple(builder.rules),
        source=src.name,
    )


@dataclass
class _Builder:
    check: Checker
    reqs: list[str] = field(default_factory=list)
    parents: dict[str, list[str]] = field(default_factory=dict)
    consts: dict[str, str] = field(default_factory=dict)
    preds: dict[str, tuple[tuple[str, ...], ...]] = field(default_factory=dict)
    pred_line: dict[str, int] = field(default_factory=dict)
    funcs: dict[str, tuple[tuple[str, ...], ...]] = field(default_factory=dict)
    schemas: dict[str, ActionSchema] = field(default_factory=dict)
    action_line: dict[str, int] = field(default_factory=dict)
    derived_preds: dict[str, tuple[str, ...]] = field(default_factory=dict)
    rules: list[DerivedRule] = field(default_factory=list)

    @property
    def reader(self) -> FormulaReader:
        return FormulaReader(self.check, self.preds, self.consts, self.parents)

    def _line(self, node: SList) -> int:
        src = self.check.src
        return src.position(src.token_of(node))[0]

    def requirements(self, sec: SList) -> None:
        for i in range(1, len(sec)):
            req = sec[i]
            if not isinstance(req, str) or not req.startswith(":"):
                raise self.check.syntax(sec, i, repr(node_text(req)), ("a requirement (:strips)",))
            if req not in KNOWN_REQUIREMENTS:
                raise self.check.semantic(f"unknown requirement {req!r}")
            if req not in self.reqs:
                self.reqs.append(req)

    def types(self, sec: SList) -> None:
        self.check.require(":typing", ":types")
        declared: dict[str, str] = {}
        for name, tags, _ in self.check.typed_list(sec, 1, "type name", variables=False):
            if len(tags) > 1:
                raise self.check.unsupported(f"type {name!r} has an (either ...) parent")
            parent = tags[0]
            if name == "object":  # VAL accepts `object` listed in :types
                continue
            if declared.get(name) == parent:
                raise self.check.semantic(f"type {name!r} is declared twice in :types")
            declared[name] = parent
            plist = self.parents.setdefault(name, [])
            if parent != "object" and parent not in plist:
                plist.append(parent)  # a second parent (IPC storage): VAL accepts it
            if parent != "object":
                self.parents.setdefault(parent, [])

    def constants(self, sec: SList) -> None:
        for name, tags, _ in self.check.typed_list(sec, 1, "constant name", variables=False):
            if len(tags) > 1:
                raise self.check.unsupported(
                    f"constant {name!r} has several types (either), only one is allowed"
                )
            self.reader.check_types(tags, f"constant {name!r} has")
            if name in self.consts:
                raise self.check.semantic(f"constant {name!r} is declared twice")
            self.consts[name] = tags[0]

    def _signature(self, decl: SList, what: str) -> tuple[str, tuple[tuple[str, ...], ...]]:
        pname = self.check.expect_name(decl, 0, f"a {what} name")
        params = self.reader.parameters(decl, f"{what} {pname!r}", start=1, distinct=False)
        return pname, tuple(p.types for p in params)

    def predicates(self, sec: SList) -> None:
        for i in range(1, len(sec)):
            decl = self.check.expect_list(sec[i], sec, i, "a predicate (name ?x ...)")
            pname, sig = self._signature(decl, "predicate")
            if pname in self.preds:
                raise self.check.semantic(
                    f"predicate {pname!r} is declared twice (line {self.pred_line[pname]} "
                    f"and line {self._line(decl)})"
                )
            self.preds[pname] = sig
            self.pred_line[pname] = self._line(decl)

    def functions(self, sec: SList) -> None:
        i = 1
        while i < len(sec):
            item = sec[i]
            if item == "-":
                if sec[i + 1 : i + 2] != ["number"]:
                    raise self.check.unsupported(
                        f"object fluents (functions of type {node_text(sec[i + 1])}) "
                        "are not supported"
                    )
                i += 2
                continue
            decl = self.check.expect_list(item, sec, i, "a function (name ?x ...)")
            fname, sig = self._signature(decl, "function")
            if fname in self.funcs:
                raise self.check.semantic(f"function {fname!r} is declared twice")
            self.funcs[fname] = sig
            i += 1

    def derived_head(self, sec: SList) -> None:
        """Read a rule's head: ``(:derived (p ?x - t ...) condition)``, p declared."""
        self.check.require(":derived-predicates", "(:derived ...)")
        if len(sec) != 3:
            raise self.check.semantic("(:derived (predicate ?x ...) condition) expected")
        head = self.check.expect_list(sec[1], sec, 1, "(predicate ?x ...)")
        pname = self.check.expect_name(head, 0, "a derived predicate name")
        if pname not in self.preds:
            raise self.check.semantic(f"derived predicate {pname!r} is not declared in :predicates")
        params = self.reader.parameters(head, f"derived predicate {pname!r}", start=1)
        sig = self.preds[pname]
        if len(params) != len(sig):
            raise self.check.semantic(
                f"derived predicate {pname!r} takes {len(sig)} argument(s), "
                f"its rule's head has {len(params)}"
            )
        self.derived_preds[pname] = tuple(p.name for p in params)

    def derived(self, sec: SList) -> None:
        """Lift one rule; an untyped head variable takes the predicate's declared type."""
        head = sec[1]
        pname = str(head[0])
        params = self.reader.parameters(head, f"derived predicate {pname!r}", start=1)
        sig = self.preds[pname]
        params = tuple(
            Parameter(p.name, sig[i]) if p.types == ("object",) else p for i, p in enumerate(params)
        )
        scope = frozenset(p.name for p in params)
        body = self.reader.formula(sec[2], scope, f"rule of derived predicate {pname!r}")
        self.rules.append(DerivedRule(pname, params, body))

    def action(self, sec: SList) -> None:
        aname = self.check.expect_name(sec, 1, "an action name")
        if aname in self.schemas:
            raise self.check.semantic(
                f"action {aname!r} is declared twice (line {self.action_line[aname]} "
                f"and line {self._line(sec)})"
            )
        parts: dict[str, Node] = {}
        i = 2
        while i < len(sec):
            key = sec[i]
            if key not in (":parameters", ":precondition", ":effect") or key in parts:
                raise self.check.syntax(sec, i, repr(node_text(key)), _ACTION_KEYS)
            if i + 1 >= len(sec):
                raise self.check.syntax(sec, i + 1, "')'", ("'('",))
            parts[str(key)] = sec[i + 1]
            i += 2
        params: tuple[Parameter, ...] = ()
        if ":parameters" in parts:
            plist = self.check.expect_list(parts[":parameters"], sec, 3, "parameters")
            params = self.reader.parameters(plist, f"action {aname!r}: parameter")
        scope = frozenset(p.name for p in params)
        pre = Formula("and")
        if ":precondition" in parts:
            pre = self.reader.formula(parts[":precondition"], scope, f"precondition of {aname!r}")
        pos, neg, equal, distinct, rest = split_conjunction(pre)
        effects = Effects()
        if ":effect" in parts:
            lifter = EffectReader(
                self.check, self.reader, self.funcs, frozenset(self.derived_preds)
            )
            effects = lifter.read(parts[":effect"], scope, aname)
        self.schemas[aname] = ActionSchema(
            name=aname,
            params=params,
            pre_pos=tuple(pos),
            pre_neg=tuple(neg),
            equal=tuple(equal),
            distinct=tuple(distinct),
            add=tuple(effects.add),
            delete=tuple(effects.delete),
            effects=tuple(effects.nested),
            cost=effects.cost,
            condition=(rest[0] if len(rest) == 1 else Formula("and", parts=tuple(rest)))
            if rest
            else None,
            cost_terms=tuple(effects.cost_terms),
        )
        self.action_line[aname] = self._line(sec)
