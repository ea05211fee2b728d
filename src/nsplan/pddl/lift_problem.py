"""Lift a problem's s-expression against an already parsed ``Domain`` into a checked ``Task``.

This is the hot path of the formulation stage (many model-written candidate problems checked
against one domain) and of the sweep harness (hundreds of problems), so the initial state is
read by a tight loop: per fact one dictionary look-up for the predicate and one set test per
argument, with the allowed object types of each predicate argument computed once.
"""

from __future__ import annotations

from dataclasses import replace

from nsplan.model.atoms import Atom, Literal, atom_str
from nsplan.model.domain import Domain
from nsplan.model.formula import TRUE, Formula, conjoin
from nsplan.model.task import Task
from nsplan.pddl.common import Checker, FormulaReader, node_text, split_conjunction
from nsplan.pddl.sexpr import Node, SList, Source

_SECTIONS = ("':goal'", "':init'", "':metric'", "':objects'", "':requirements'")


def lift_problem(domain: Domain, root: SList, src: Source, strict: bool = False) -> Task:
    """Build a checked ``Task`` from ``domain`` and the parsed text of a problem file."""
    check = Checker(src, domain.requirements, strict)
    if len(root) < 2 or root[0] != "define":
        raise check.syntax(root, 0, repr(root[0]) if root else "')'", ("'define'",))
    head = check.expect_list(root[1], root, 1, "(problem NAME)")
    if len(head) != 2 or head[0] != "problem":
        raise check.syntax(head, 0, repr(head[0]) if head else "')'", ("'problem'",))
    pname = check.expect_name(head, 1, "a problem name")
    sections: dict[str, SList] = {}
    for i in range(2, len(root)):
        sec = check.expect_list(root[i], root, i, "a problem section")
        key = sec[0] if sec else ")"
        if key == ":domain":
            dname = check.expect_name(sec, 1, "a domain name")
            if dname != domain.name:
                raise check.semantic(
                    f"problem {pname!r} is for domain {dname!r}, but the domain is {domain.name!r}"
                )
            continue
        if key == ":constraints":
            raise check.unsupported("constraints (:constraints) are not supported")
        if key not in (":requirements", ":objects", ":init", ":goal", ":metric") or key in sections:
            raise check.syntax(sec, 0, repr(node_text(key)), _SECTIONS)
        sections[str(key)] = sec
    objects = dict(domain.constants)
    if ":objects" in sections:
        _objects(check, domain, sections[":objects"], objects)
        src.consume(sections[":objects"], 1)
    facts = _Facts(check, domain, objects)
    init: list[Atom] = []  # a list, frozen once: a set here would be a second copy
    numeric: dict[Atom, int] = {}
    if ":init" in sections:
        facts.init(sections[":init"], init, numeric)
        src.consume(sections[":init"], 1)  # frees the facts' tree: large problems stay small
        derived = domain.derived_predicates
        if derived:
            for fact in init:
                if fact[0] in derived:
                    raise check.semantic(
                        f"init: {atom_str(fact)} sets derived predicate {fact[0]!r} "
                        "(its atoms follow from the domain's :derived rules)"
                    )
    if ":goal" not in sections:
        raise check.syntax(root, len(root), "')'", ("'(:goal ...)'",))
    goal_sec = sections[":goal"]
    if len(goal_sec) != 2:
        raise check.semantic("the goal must be one condition: (:goal (and ...))")
    goal, others = facts.goal_literals(goal_sec[1])
    reader = FormulaReader(check, domain.predicates, objects, domain.types)
    formula = Formula("and", parts=tuple(reader.formula(g, frozenset(), "goal") for g in others))
    pos, neg, equal, distinct, rest = split_conjunction(formula)
    goal += [Literal(facts.atom_of(t.predicate, t.terms, "goal"), True) for t in pos]
    goal += [Literal(facts.atom_of(t.predicate, t.terms, "goal"), False) for t in neg]
    rest += [Formula("eq", terms=p) for p in equal]
    rest += [Formula("not", parts=(Formula("eq", terms=p),)) for p in distinct]
    metric = _metric(check, sections.get(":metric"))
    task = Task(
        domain=domain,
        name=pname,
        objects=objects,
        init=frozenset(init),
        goal=tuple(goal),
        numeric=numeric,
        metric=metric,
        problem_warnings=tuple(w for w in check.warnings if w not in domain.warnings),
    )
    if rest:
        condition = conjoin([f.ground({}, task.objects_of_type) for f in rest])
        task = replace(task, goal_condition=None if condition == TRUE else condition)
    return task


def _objects(check: Checker, domain: Domain, sec: SList, objects: dict[str, str]) -> None:
    seen: set[str] = set()
    for name, tags, _ in check.typed_list(sec, 1, "object name", variables=False):
        if len(tags) > 1:
            raise check.unsupported(
                f"object {name!r} has several types (either), only one is allowed"
            )
        typ = tags[0]
        if typ != "object" and typ not in domain.types:
            raise check.semantic(f"object {name!r} has undeclared type {typ!r}")
        if name in seen:
            raise check.semantic(f"object {name!r} is declared twice in :objects")
        seen.add(name)
        if name in domain.constants and domain.constants[name] != typ:
            raise check.semantic(f"object {name!r} is also a domain constant of another type")
        objects[name] = typ


def _metric(check: Checker, sec: SList | None) -> bool:
    if sec is None:
        return False
    if len(sec) == 3 and sec[1] == "minimize" and sec[2] == ["total-cost"]:
        return True
    raise check.unsupported(
        f"only (:metric minimize (total-cost)) is supported, not {node_text(sec)}"
    )


class _Facts:
    """Check ground facts against the domain's predicates and the problem's objects."""

    def __init__(self, check: Checker, domain: Domain, objects: dict[str, str]) -> None:
        self.check = check
        self.domain = domain
        self.objects = objects
        # For each predicate and argument: the object types that fit, or None for any.
        sups = domain.supertypes
        fits: dict[tuple[str, ...], frozenset[str] | None] = {}
        for typ in set(objects.values()) - set(sups):
            sups = {**sups, typ: frozenset({typ, "object"})}
        self._supertypes = sups
        self.allowed: dict[str, tuple[frozenset[str] | None, ...]] = {}
        for pred, sig in domain.predicates.items():
            row = []
            for tags in sig:
                if tags not in fits:
                    fits[tags] = (
                        None
                        if "object" in tags
                        else frozenset(t for t, s in sups.items() if s & set(tags))
                    )
                row.append(fits[tags])
            self.allowed[pred] = tuple(row)
        self._names = {n: n for n in objects}
        self._preds = {p: (p, a, all(ok is None for ok in a)) for p, a in self.allowed.items()}

    def atom_of(self, pname: str, args: tuple[str, ...], where: str) -> Atom:
        """Check one ground atom and return it."""
        allowed = self.allowed.get(pname)
        if allowed is None:
            raise self.check.semantic(f"{where}: undeclared predicate {pname!r}")
        text = f"({pname} {' '.join(args)})"
        if len(args) != len(allowed):
            raise self.check.semantic(
                f"{where}: predicate {pname!r} takes {len(allowed)} argument(s), "
                f"got {len(args)} in {text}"
            )
        objects = self.objects
        for pos, (arg, ok) in enumerate(zip(args, allowed, strict=True)):
            typ = objects.get(arg)
            if typ is None:
                if arg[0] == "?":
                    raise self.check.semantic(f"{where}: variable in ground fact {text}")
                raise self.check.semantic(f"{where}: undeclared object {arg!r} in {text}")
            if ok is not None and typ not in ok:
                expects = " or ".join(self.domain.predicates[pname][pos])
                raise self.check.semantic(
                    f"{where}: object {arg!r} of type {typ!r} does not fit predicate "
                    f"{pname!r} (expects {expects})"
                )
        return (pname, args)

    def fast_atom(self, fact: SList) -> Atom | None:
        """Return ``fact`` as a checked atom, or None to take the careful path (which names
        what is wrong). Canonical strings: ``json.loads`` makes a new string per token and
        atoms keep the objects' own, so the parse tree's strings can be freed."""
        entry = self._preds.get(fact[0]) if isinstance(fact[0], str) else None
        if entry is None or len(fact) != len(entry[1]) + 1:
            return None
        try:
            args = tuple([self._names[a] for a in fact[1:]])
        except (KeyError, TypeError):
            return None
        if entry[2]:
            return (entry[0], args)
        objects = self.objects
        for a, ok in zip(args, entry[1], strict=True):
            if ok is not None and objects[a] not in ok:
                return None
        return (entry[0], args)

    def goal_literals(self, node: Node) -> tuple[list[Literal], list[Node]]:
        """Split a goal into its plain literals (checked here, fast) and the other parts.

        Only a top-level ``and`` is split; ``(not (p ...))`` needs :negative-preconditions.
        """
        parts: list[Node] = (
            list(node[1:]) if isinstance(node, list) and node[:1] == ["and"] else [node]
        )
        literals: list[Literal] = []
        others: list[Node] = []
        fast = self.fast_atom
        for part in parts:
            if not isinstance(part, list) or not part:
                others.append(part)
                continue
            positive = part[0] != "not" or len(part) != 2 or not isinstance(part[1], list)
            atom_node = part if positive else part[1]
            if not atom_node:
                others.append(part)
                continue
            found = fast(atom_node)
            if found is None:
                if atom_node[0] not in self._preds or any(
                    not isinstance(a, str) or a[0] == "?" for a in atom_node
                ):
                    others.append(part)
                    continue
                found = self.atom_of(atom_node[0], tuple(atom_node[1:]), "goal")
            if not positive:
                self.check.require(
                    ":negative-preconditions", f"goal: negative condition {node_text(part)}"
                )
            literals.append(Literal(found, positive))
        return literals, others

    def init(self, sec: SList, init: list[Atom], numeric: dict[Atom, int]) -> None:
        """Read ``(:init ...)``: atoms, and ``(= (f args) value)`` function values."""
        allowed_of = self.allowed
        fast = self.fast_atom
        add = init.append
        for i in range(1, len(sec)):
            fact = sec[i]
            if not isinstance(fact, list) or not fact:
                raise self.check.syntax(sec, i, repr(node_text(fact)), ("a fact (predicate ...)",))
            found = fast(fact)
            if found is not None:
                add(found)
                continue
            pname = fact[0]
            args = tuple(fact[1:])
            if pname == "=":
                self._value(fact, numeric)
            elif pname == "not":
                raise self.check.unsupported(f"init: negative fact {node_text(fact)}")
            elif pname == "at" and "at" not in allowed_of:
                raise self.check.unsupported(f"init: timed initial literal {node_text(fact)}")
            else:
                if not isinstance(pname, str) or any(not isinstance(a, str) for a in args):
                    raise self.check.unsupported(f"init: fact {node_text(fact)} is not supported")
                add(self.atom_of(pname, args, "init"))

    def _value(self, fact: SList, numeric: dict[Atom, int]) -> None:
        if len(fact) != 3 or not isinstance(fact[1], list) or not isinstance(fact[2], str):
            raise self.check.unsupported(f"init: fact {node_text(fact)} is not supported")
        target: Node = fact[1]
        fname = target[0] if isinstance(target, list) and target else None
        if fname == "total-cost":
            return  # the cost counter's start value: the validator sums costs itself
        if not isinstance(fname, str) or fname not in self.domain.functions:
            raise self.check.semantic(f"init: undeclared function in {node_text(fact)}")
        args = tuple(str(a) for a in fact[1][1:])
        for arg in args:
            if arg not in self.objects:
                raise self.check.semantic(f"init: undeclared object {arg!r} in {node_text(fact)}")
        try:
            value = float(fact[2])
        except ValueError:
            raise self.check.semantic(f"init: {fact[2]!r} is not a number") from None
        if value != int(value):
            raise self.check.unsupported(
                f"init: only integer function values are supported, not {node_text(fact)}"
            )
        numeric[(fname, args)] = int(value)
